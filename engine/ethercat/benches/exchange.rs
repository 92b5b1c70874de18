//! One cyclic exchange on the emulated segment: pack the outputs, one frame through ethercrab and
//! the six emulated drives (and one period of the test plant), unpack the inputs. Without the wait
//! for the cycle's slot (`EthercatSegment::exchange_now`).

use criterion::{Criterion, criterion_group, criterion_main};
use sim_drive::{EmulatedPlant, RxPdo, Scaling};
use sim_ethercat::{EmulatedRing, EthercatSegment, SegmentConfig};

struct Still;

impl EmulatedPlant for Still {
    fn step(&mut self, _: &[f64; 6]) -> Result<([f64; 6], [f64; 6]), String> {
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
        m_per_count: 1e-7,
        m_per_s_per_unit: 1e-7,
    };
    let ring = EmulatedRing::new(Still, scaling);
    let mut cfg = SegmentConfig::new("emulated", 0.5e-3);
    // Benchmark iterations come faster than the servo period; no watchdog trips between samples.
    cfg.watchdog_s = 5.0;
    let mut seg = match EthercatSegment::open_emulated(&cfg, &ring) {
        Ok(s) => s,
        Err(e) => panic!("bring-up: {e}"),
    };
    let rx = [RxPdo::default(); 6];
    c.bench_function("emulated segment: one cyclic exchange", |b| {
        b.iter(|| seg.exchange_now(&rx))
    });
}

criterion_group!(benches, exchange);
criterion_main!(benches);
