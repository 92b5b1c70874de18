//! One cyclic exchange on the emulated segment: pack the outputs, one frame through ethercrab and
//! the six emulated drives (and one period of the test plant), unpack the inputs. Without the wait
//! for the cycle's slot (`EthercatSegment::exchange_now`).

use criterion::{Criterion, criterion_main};
use sim_drive::{EmulatedPlant, RxPdo, Scaling};
use sim_ethercat::{EmulatedRing, EthercatSegment, SegmentConfig};

struct Still;

impl EmulatedPlant for Still {
    fn step(&mut self, _: &[f64; 6]) -> Result<([f64; 6], [f64; 6]), sim_drive::PlantError> {
        Ok(([0.0; 6], [0.0; 6]))
    }

    fn read(&self) -> ([f64; 6], [f64; 6]) {
        ([0.0; 6], [0.0; 6])
    }
}

fn exchange(c: &mut Criterion) {
    let scaling = Scaling {
        force_constant_n_per_a: 75.0,
        rated_current_a: 2.0,
        peak_current_a: 6.0,
        m_per_count: 1e-7,
        m_per_s_per_unit: 1e-7,
    };
    let ring = EmulatedRing::new(Still, scaling);
    let mut cfg = SegmentConfig::new("emulated", 0.5e-3);
    // Benchmark iterations come faster than the servo period; no watchdog trips between samples.
    cfg.watchdog_s = 5.0;
    // The process shares two cores with whatever else runs; a late wake-up is not a lost frame.
    cfg.frame_timeout_s = 20e-3;
    let mut seg = match EthercatSegment::open_emulated(&cfg, &ring) {
        Ok(s) => s,
        Err(e) => panic!("bring-up: {e}"),
    };
    let rx = [RxPdo::default(); 6];
    c.bench_function("emulated segment: one cyclic exchange", |b| {
        b.iter(|| seg.exchange_now(&rx))
    });
    // CPU time of the whole process (the caller's thread, which also runs the emulated drives, and
    // async-io's timer thread, which ethercrab's frame timeouts wake) per exchange, from the
    // process's user and system time in /proc/self/stat (Linux; skipped elsewhere).
    let n = 20_000u32;
    let mut failed = 0;
    let mut first_error = None;
    if let Some(before) = cpu_s() {
        for _ in 0..n {
            if let Err(e) = seg.exchange_now(&rx) {
                failed += 1;
                first_error.get_or_insert(e);
            }
        }
        if let Some(after) = cpu_s() {
            println!(
                "emulated segment: {:.1} us of CPU per exchange ({n} exchanges, the whole process; {failed} failed{})",
                (after - before) / f64::from(n) * 1e6,
                first_error.map_or(String::new(), |e| format!(", the first: {e}"))
            );
        }
    }
}

/// User plus system CPU time of this process (s), at the kernel's clock tick (100 Hz).
fn cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// This file's benchmarks, under the command line's options (what `criterion_group!` writes,
/// written out so that it has a doc).
fn benches() {
    let mut c = Criterion::default().configure_from_args();
    exchange(&mut c);
}

criterion_main!(benches);
