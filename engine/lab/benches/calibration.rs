//! The calibration budget's cost per point (target: the 33-point calibration with 1,000 Monte
//! Carlo trials per point in under 10 minutes on two cores on the reduced plant, i.e. well under
//! 36 s of budget per point): the whole evaluation of one point (the laboratory's chain, the
//! observation with its forward kinematics, GUM and Monte Carlo) on the prototype's laboratory,
//! and the Monte Carlo alone.

use criterion::{Criterion, criterion_main};
use sim_lab::calibration::{self, budget};
use sim_lab::experiment::Experiment;
use std::hint::black_box;

fn calibration_point(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/calibration.rhai"
    );
    let sets = [
        "plant=\"reduced\"".to_string(),
        "rig=\"zhai2024\"".to_string(),
        "sweep={\"motion.axis\":[\"x\"]}".to_string(),
        "points=[{\"motion.frequency_hz\":0.5,\"motion.amplitude_mm\":100.0,\"motion.cycles\":4.0,\"motion.discard_cycles\":1.0}]".to_string(),
    ];
    let exp = Experiment::load(std::path::Path::new(path), &sets).expect("loads");
    let spec = exp.run_spec(&exp.points[0]).expect("spec");
    let record = sim_lab::run_motion(&spec).expect("runs");
    let mut g = c.benchmark_group("calibration");
    g.sample_size(10);
    g.bench_function("one point, 0.5 Hz x 4 cycles, 1000 trials", |b| {
        b.iter(|| black_box(calibration::calibrate(&spec, &record, 0, 0.5, 1000)))
    });
    let cal = calibration::calibrate(&spec, &record, 0, 0.5, 1000).expect("calibrates");
    let sources = &spec.rig.machine.measurement;
    let noise = calibration::noise(&spec);
    let inputs = budget::inputs(sources, &cal.observation, &noise);
    let wavelength_m = spec.rig.instruments.interferometer.wavelength_m;
    let model = budget::Model::for_laboratory(&cal.observation, sources, wavelength_m);
    g.bench_function("GUM and Monte Carlo alone, 1000 trials", |b| {
        b.iter(|| black_box(budget::evaluate(&model, &inputs, 1000, 1)))
    });
    g.finish();
}

/// This file's benchmarks, under the command line's options (what `criterion_group!` writes,
/// written out so that it has a doc).
fn benches() {
    let mut c = Criterion::default().configure_from_args();
    calibration_point(&mut c);
}

criterion_main!(benches);
