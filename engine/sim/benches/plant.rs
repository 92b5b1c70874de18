//! Speed of one servo period of each plant (issue targets: rapier >= 20,000 steps/s, reduced >=
//! 200,000 steps/s on one core). Each iteration runs 0.2 s of the paper's motion (500 steps at 0.4 ms)
//! with the model's forces and the weak PD loop, so the unstable mechanism stays on its path; the
//! per-step time is the reported time / 500. `sim bench` prints the same as steps per second.

use criterion::{Criterion, criterion_main};
use sim_model::Platform;
use sim_plant::validate::{WeakPd, paper_motion, track};
use sim_plant::{PlantKind, PlantSettings};

fn bench(c: &mut Criterion) {
    let p = Platform::default_platform().expect("default platform");
    let s = PlantSettings::default();
    let m = paper_motion(&p, 0.01);
    let mut group = c.benchmark_group("plant_500_steps");
    group.sample_size(20);
    for kind in [PlantKind::Rapier, PlantKind::Reduced] {
        group.bench_function(kind.name(), |b| {
            b.iter(|| track(&p, kind, &s, &m, 0.2, Some(WeakPd::default())))
        });
    }
    group.finish();
}

/// This file's benchmarks, under the command line's options (what `criterion_group!` writes,
/// written out so that it has a doc).
fn benches() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
}

criterion_main!(benches);
