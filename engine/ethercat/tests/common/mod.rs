//! A plant and a segment configuration for the tests of the emulated wire.

#![allow(dead_code)]

use sim_drive::cia402::{DriveState, Goal, next_controlword};
use sim_drive::{EmulatedPlant, ProcessImage, RxPdo, Scaling, TxPdo};
use sim_ethercat::{EmulatedRing, EthercatSegment, SegmentConfig};

/// Six free sliders of 2 kg each, integrated over one servo period per step.
pub struct Sliders {
    pub q: [f64; 6],
    pub v: [f64; 6],
    pub dt: f64,
    pub steps: u64,
    pub last_forces: [f64; 6],
}

impl Sliders {
    pub fn new(dt: f64) -> Sliders {
        Sliders {
            q: std::array::from_fn(|i| 0.01 * (i as f64 + 1.0)),
            v: [0.0; 6],
            dt,
            steps: 0,
            last_forces: [0.0; 6],
        }
    }
}

impl EmulatedPlant for Sliders {
    fn step(&mut self, forces_n: &[f64; 6]) -> Result<([f64; 6], [f64; 6]), sim_drive::PlantError> {
        for ((q, v), f) in self.q.iter_mut().zip(&mut self.v).zip(forces_n) {
            *v += f / 2.0 * self.dt;
            *q += *v * self.dt;
        }
        self.steps += 1;
        self.last_forces = *forces_n;
        Ok((self.q, self.v))
    }

    fn read(&self) -> ([f64; 6], [f64; 6]) {
        (self.q, self.v)
    }
}

/// The AKD scaling of the default platform: 75 N/A, 2 A rated, 0.1 um counts.
pub fn scaling() -> Scaling {
    Scaling {
        force_constant_n_per_a: 75.0,
        rated_current_a: 2.0,
        peak_current_a: 6.0,
        m_per_count: 1e-7,
        m_per_s_per_unit: 1e-7,
    }
}

/// Six emulated drives on free sliders.
pub fn ring() -> EmulatedRing {
    EmulatedRing::new(Sliders::new(0.5e-3), scaling())
}

/// A 0.5 ms cycle with a watchdog (200 ms) and a frame timeout (20 ms) long enough for a loaded CI
/// machine with two cores, where the test thread can wait tens of ms for a core.
pub fn config() -> SegmentConfig {
    let mut cfg = SegmentConfig::new("emulated", 0.5e-3);
    cfg.watchdog_s = 0.2;
    cfg.frame_timeout_s = 20e-3;
    cfg.settle_s = 2.0;
    cfg
}

/// Walks every drive to "operation enabled" through the wire.
pub fn enable(seg: &mut EthercatSegment) -> [TxPdo; 6] {
    let mut tx = seg.read_only().expect("the bring-up's inputs");
    for _ in 0..10 {
        let rx: [RxPdo; 6] = std::array::from_fn(|i| RxPdo {
            controlword: next_controlword(
                DriveState::from_statusword(tx[i].statusword),
                Goal::Enabled,
                false,
            ),
            mode: 10,
            ..RxPdo::default()
        });
        tx = seg.exchange(&rx).expect("exchange");
    }
    assert!(
        tx.iter()
            .all(|t| DriveState::from_statusword(t.statusword) == DriveState::OperationEnabled),
        "{tx:?}"
    );
    tx
}
