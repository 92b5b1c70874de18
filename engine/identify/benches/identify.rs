//! Speed of the time-series route on a 20 s record (target: under 10 s): the shipped excitation
//! run on the reduced plant (ideal rig, native PID, 2500 Hz), its `timeseries.csv` read and
//! identified as `sim identify --from` does it.

use criterion::{Criterion, criterion_main};
use sim_identify::timeseries::{LoadTiming, Options, TimeSeries, identify};
use sim_lab::experiment::Experiment;
use sim_lab::{ControllerChoice, run_motion};
use sim_plant::MachineAsBuilt;
use std::hint::black_box;
use std::path::Path;

fn record() -> String {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/excitation.rhai"
    ));
    let exp = Experiment::load(path, &["plant=reduced".to_string()]).expect("the excitation");
    let mut spec = exp.run_spec(&exp.points[0]).expect("its point");
    spec.controller = ControllerChoice::parse("native:pid").expect("native pid");
    let r = run_motion(&spec).expect("the run");
    assert_eq!(r.summary.status, sim_lab::RunStatus::Completed);
    r.csv()
}

fn route(c: &mut Criterion) {
    let csv = record();
    let known = MachineAsBuilt::load("ideal").expect("the ideal rig");
    let drawing = sim_lab::machine::drawing(None, &known, None).expect("drawing");
    let opts = Options {
        load_timing: LoadTiming::HeldOverPeriod,
        ..Options::default()
    };
    let mut group = c.benchmark_group("identify_timeseries");
    group.sample_size(10);
    group.bench_function("read_and_identify_20s_record", |b| {
        b.iter(|| {
            let rec = TimeSeries::parse(black_box(&csv), "bench.csv").expect("parses");
            identify(&rec, &drawing, &known, &opts).expect("identifies")
        })
    });
    let rec = TimeSeries::parse(&csv, "bench.csv").expect("parses");
    group.bench_function("identify_20s_record", |b| {
        b.iter(|| identify(black_box(&rec), &drawing, &known, &opts).expect("identifies"))
    });
    group.finish();
}

/// This file's benchmarks, under the command line's options (what `criterion_group!` writes,
/// written out so that it has a doc).
fn benches() {
    let mut c = Criterion::default().configure_from_args();
    route(&mut c);
}

criterion_main!(benches);
