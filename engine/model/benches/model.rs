//! Speed of the model's hot paths (issue targets: inverse dynamics <= 2 us, IK of six legs <= 0.2 us).
//! Run with `cargo bench -p sim-model`; medians are in target/criterion/*/new/estimates.json.

use criterion::{Criterion, criterion_main};
use sim_model::dynamics::{inverse_dynamics, task_space_terms};
use sim_model::kinematics::{forward_kinematics, inverse_kinematics};
use sim_model::{Axis, Motion, Platform};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let p = Platform::default_platform().expect("default platform");
    let mut m = Motion::sine(p.home(), Axis::Z, 0.03, 0.5, 0.0);
    m.sines.push(sim_model::motion::Sine {
        axis: Axis::Beta,
        amplitude: 0.05,
        freq_hz: 0.7,
        phase_rad: 0.3,
    });
    let s = m.sample(0.37);
    c.bench_function("inverse_kinematics_six_legs", |b| {
        b.iter(|| inverse_kinematics(black_box(&p), black_box(&s.pose)))
    });
    c.bench_function("inverse_dynamics", |b| {
        b.iter(|| {
            inverse_dynamics(
                black_box(&p),
                black_box(&s.pose),
                black_box(&s.twist),
                black_box(&s.accel),
            )
        })
    });
    c.bench_function("task_space_terms", |b| {
        b.iter(|| task_space_terms(black_box(&p), black_box(&s.pose), black_box(&s.twist)))
    });
    let q = inverse_kinematics(&p, &s.pose).expect("pose").q_m();
    c.bench_function("forward_kinematics_from_home", |b| {
        b.iter(|| forward_kinematics(black_box(&p), black_box(&q), black_box(&p.home())))
    });
}

/// This file's benchmarks, under the command line's options (what `criterion_group!` writes,
/// written out so that it has a doc).
fn benches() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
}

criterion_main!(benches);
