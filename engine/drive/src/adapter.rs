//! The drive adapter: six CiA 402 drives behind the controller API's [`Backend`], over any
//! [`ProcessImage`] (EtherCAT on a rig, the emulated segment in tests). The feedback part of a
//! command goes to the target torque (0x6071), the feedforward part to the torque offset (0x60B2),
//! both in per mille of the rated current.

use nalgebra::Vector6;
use sim_control::backend::{BackendSource, LifecycleMachine};
use sim_control::{Backend, BackendError, BackendState, Command, Lifecycle};

use crate::cia402::{DriveState, Goal, TorqueMode, next_controlword};
use crate::process::{ProcessImage, RxPdo, TxPdo};
use crate::scaling::Scaling;

/// Cycles the drives get to reach "operation enabled" (or "switch on disabled") before the adapter
/// reports which one did not follow: 4 transitions need 4 cycles; 50 allows for slow drives.
pub const STATE_CHANGE_CYCLES: usize = 50;

/// The adapter's configuration, logged at start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdapterConfig {
    /// The force, current and position scaling all six drives share.
    pub scaling: Scaling,
    /// Servo period (s): the distributed-clock cycle, a multiple of 62.5 us and at least 250 us.
    pub period_s: f64,
    /// What the drives report in 0x6502.
    pub supported_modes: u32,
}

/// Six drives as a [`Backend`].
pub struct DriveBackend<P: ProcessImage> {
    name: String,
    process: P,
    cfg: AdapterConfig,
    mode: Option<TorqueMode>,
    lifecycle: LifecycleMachine,
    inputs: [TxPdo; 6],
    /// Exchanges since the drives were first enabled (since the start before that).
    cycles: u64,
    /// The drives were enabled once: the run's time started.
    started: bool,
    /// Forces that saturated the per-mille range on the last write.
    pub saturated: [bool; 6],
}

impl<P: ProcessImage> DriveBackend<P> {
    /// An unconfigured adapter over `process` with `cfg`; `name` is the back end's name in
    /// messages. Nothing is exchanged until `configure`.
    pub fn new(process: P, cfg: AdapterConfig, name: &str) -> Self {
        DriveBackend {
            name: name.to_string(),
            lifecycle: LifecycleMachine::new(name),
            process,
            cfg,
            mode: None,
            inputs: [TxPdo::default(); 6],
            cycles: 0,
            started: false,
            saturated: [false; 6],
        }
    }

    /// The process image, to change (a test injects faults into the emulated segment through it).
    pub fn process(&mut self) -> &mut P {
        &mut self.process
    }

    /// The process image, to look at (the emulated segment's plant, its watchdog).
    pub fn process_ref(&self) -> &P {
        &self.process
    }

    /// The run's time: zero when the drives are first enabled, whatever the bring-up and the
    /// walk through the CiA 402 states took, so that runs on two transports share one time base.
    fn time_s(&self) -> f64 {
        self.cycles as f64 * self.cfg.period_s
    }

    fn failed(&self, message: String) -> BackendError {
        self.failed_from(message, None)
    }

    /// A failure said in `message` whose cause is the error `source`, kept whole.
    fn failed_by(
        &self,
        message: String,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> BackendError {
        self.failed_from(message, Some(BackendSource::new(source)))
    }

    fn failed_from(&self, message: String, source: Option<BackendSource>) -> BackendError {
        BackendError::Failed {
            backend: self.name.clone(),
            message,
            time_s: self.time_s(),
            source,
        }
    }

    fn states(&self) -> [DriveState; 6] {
        std::array::from_fn(|i| DriveState::from_statusword(self.inputs[i].statusword))
    }

    /// The first drive in fault, with its error code.
    fn fault(&self) -> Option<String> {
        self.states().iter().enumerate().find_map(|(i, s)| {
            matches!(s, DriveState::Fault | DriveState::FaultReactionActive).then(|| {
                format!(
                    "drive {} is in fault, error code 0x{:04X}",
                    i + 1,
                    self.inputs[i].error_code
                )
            })
        })
    }

    fn cycle(&mut self, rx: &[RxPdo; 6]) -> Result<(), BackendError> {
        let tx = self
            .process
            .exchange(rx)
            .map_err(|e| self.failed_by(e.to_string(), e))?;
        self.cycles += 1;
        self.inputs = tx;
        Ok(())
    }

    /// Walks every drive towards `goal`, zero torque meanwhile, until `done` holds for all.
    fn drive_to(
        &mut self,
        goal: Goal,
        done: impl Fn(DriveState, &TxPdo) -> bool,
    ) -> Result<(), BackendError> {
        let mode = self.mode.map_or(0, TorqueMode::code);
        for _ in 0..STATE_CHANGE_CYCLES {
            let states = self.states();
            if (0..6).all(|i| done(states[i], &self.inputs[i])) {
                return Ok(());
            }
            let rx = std::array::from_fn(|i| RxPdo {
                controlword: next_controlword(states[i], goal, false),
                mode,
                ..RxPdo::default()
            });
            self.cycle(&rx)?;
        }
        let states = self.states();
        let i = (0..6)
            .find(|&i| !done(states[i], &self.inputs[i]))
            .unwrap_or(0);
        Err(self.failed(format!(
            "drive {} did not follow the controlword towards {goal:?} in {STATE_CHANGE_CYCLES} cycles: statusword 0x{:04X} ({:?}), mode display {}",
            i + 1,
            self.inputs[i].statusword,
            states[i],
            self.inputs[i].mode_display
        )))
    }
}

impl<P: ProcessImage> Backend for DriveBackend<P> {
    fn name(&self) -> &str {
        &self.name
    }

    fn period_s(&self) -> f64 {
        self.cfg.period_s
    }

    /// Per mille of the rated current: the step is one per mille, the limit the drive's peak
    /// current (0x6073), or the i16 range of the torque objects if that is lower.
    fn chain_limits(&self) -> sim_control::ChainLimits {
        let s = &self.cfg.scaling;
        let step = s.n_per_per_mille();
        sim_control::ChainLimits {
            force_limit_n: (step * f64::from(i16::MAX))
                .min(s.peak_current_a * s.force_constant_n_per_a),
            force_step_n: step,
        }
    }

    fn lifecycle(&self) -> Lifecycle {
        self.lifecycle.state()
    }

    /// Checks the segment (six drives, a cycle the drives accept, their watchdog on, a torque mode
    /// they support).
    fn configure(&mut self) -> Result<(), BackendError> {
        self.lifecycle
            .require("configure", &[Lifecycle::Unconfigured])?;
        if self.process.slaves() != 6 {
            return Err(self.failed(format!(
                "expected 6 drives on the segment, found {}",
                self.process.slaves()
            )));
        }
        if let Err(e) = crate::cycle::cycle_ns(self.cfg.period_s) {
            return Err(self.failed_by(e.to_string(), e));
        }
        // A hung host must not leave the drives at their last torque: their own watchdog stops them.
        if self.process.watchdog_cycles().is_none() {
            return Err(self.failed(
                "the drives' process-data watchdog is off: a host that stops would leave them at their last torque; enable it (0x0420 on EtherCAT, EmulatedSegment::watchdog_cycles)".into(),
            ));
        }
        self.mode = Some(TorqueMode::choose(self.cfg.supported_modes).ok_or_else(|| {
            self.failed(format!(
                "the drives support neither cyclic synchronous nor profile torque (0x6502 = 0x{:08X})",
                self.cfg.supported_modes
            ))
        })?);
        self.inputs = self
            .process
            .read_only()
            .map_err(|e| self.failed_by(format!("the drives' inputs cannot be read: {e}"), e))?;
        self.lifecycle
            .transition("configure", Lifecycle::Unconfigured, Lifecycle::Inactive)
    }

    /// Enables every drive and checks the mode it reports is the one set.
    fn activate(&mut self) -> Result<(), BackendError> {
        self.lifecycle.require("activate", &[Lifecycle::Inactive])?;
        let code = self.mode.map_or(0, TorqueMode::code);
        self.drive_to(Goal::Enabled, |s, tx| {
            s == DriveState::OperationEnabled && tx.mode_display == code
        })?;
        if !self.started {
            self.started = true;
            self.cycles = 0;
        }
        self.lifecycle
            .transition("activate", Lifecycle::Inactive, Lifecycle::Active)
    }

    fn deactivate(&mut self) -> Result<(), BackendError> {
        self.lifecycle.require("deactivate", &[Lifecycle::Active])?;
        self.drive_to(Goal::Disabled, |s, _| {
            !matches!(
                s,
                DriveState::OperationEnabled | DriveState::SwitchedOn | DriveState::QuickStopActive
            )
        })?;
        self.lifecycle
            .transition("deactivate", Lifecycle::Active, Lifecycle::Inactive)
    }

    fn read(&mut self) -> Result<BackendState, BackendError> {
        self.lifecycle
            .require("read", &[Lifecycle::Inactive, Lifecycle::Active])?;
        if let Some(f) = self.fault() {
            return Err(self.failed(f));
        }
        let s = &self.cfg.scaling;
        Ok(BackendState {
            time_s: self.time_s(),
            q_m: Vector6::from_fn(|i, _| s.position_m(self.inputs[i].position_counts)),
            q_dot_m_per_s: Vector6::from_fn(|i, _| {
                f64::from(self.inputs[i].velocity_units) * s.m_per_s_per_unit
            }),
            current_a: Vector6::from_fn(|i, _| {
                f64::from(self.inputs[i].torque_actual_pm) * s.rated_current_a / 1000.0
            }),
            current_limited: self.saturated,
        })
    }

    fn write(&mut self, command: &Command) -> Result<(), BackendError> {
        self.lifecycle.require("write", &[Lifecycle::Active])?;
        let s = self.cfg.scaling;
        let mode = self.mode.map_or(0, TorqueMode::code);
        let mut rx = [RxPdo::default(); 6];
        for (i, pdo) in rx.iter_mut().enumerate() {
            let (fb, sat_fb) = s.per_mille(command.feedback_n[i]);
            let (ff, sat_ff) = s.per_mille(command.feedforward_n[i]);
            self.saturated[i] = sat_fb || sat_ff;
            *pdo = RxPdo {
                controlword: next_controlword(DriveState::OperationEnabled, Goal::Enabled, false),
                mode,
                target_torque_pm: fb,
                torque_offset_pm: ff,
            };
        }
        self.cycle(&rx)?;
        if let Some(f) = self.fault() {
            return Err(self.failed(f));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::process::TransportError;
    use std::error::Error as _;

    /// A segment of six drives whose exchanges and reads fail with the errors given.
    struct Failing {
        exchange: TransportError,
        read_only: Option<TransportError>,
    }

    impl ProcessImage for Failing {
        fn slaves(&self) -> usize {
            6
        }
        fn exchange(&mut self, _rx: &[RxPdo; 6]) -> Result<[TxPdo; 6], TransportError> {
            Err(self.exchange.clone())
        }
        fn read_only(&mut self) -> Result<[TxPdo; 6], TransportError> {
            self.read_only
                .clone()
                .map_or(Ok([TxPdo::default(); 6]), Err)
        }
        fn watchdog_cycles(&self) -> Option<u32> {
            Some(10)
        }
    }

    fn backend(process: Failing) -> DriveBackend<Failing> {
        let cfg = AdapterConfig {
            scaling: Scaling {
                force_constant_n_per_a: 50.0,
                rated_current_a: 3.0,
                peak_current_a: 9.0,
                m_per_count: 1e-7,
                m_per_s_per_unit: 1e-7,
            },
            period_s: 0.0005,
            // Cyclic synchronous torque (bit 9).
            supported_modes: 1 << 9,
        };
        DriveBackend::new(process, cfg, "failing drives")
    }

    /// The transport's error under a back-end failure, downcast to its own type.
    fn transport_source(e: &BackendError) -> Option<&TransportError> {
        e.source()?.downcast_ref::<TransportError>()
    }

    #[test]
    fn a_failed_exchange_keeps_the_transport_error_as_the_source() {
        let lost = TransportError::NoFrame { missed: 3 };
        let mut b = backend(Failing {
            exchange: lost.clone(),
            read_only: None,
        });
        b.configure().expect("configure reads without a cycle");
        let e = b.activate().expect_err("no frame comes back");
        assert_eq!(
            e.to_string(),
            "failing drives: no process data for 3 cycles (working counter 0) at t = 0.0000 s"
        );
        assert_eq!(transport_source(&e), Some(&lost), "{e:?}");
    }

    #[test]
    fn unreadable_inputs_keep_the_transport_error_as_the_source() {
        let down = TransportError::Segment {
            message: "not up".into(),
        };
        let mut b = backend(Failing {
            exchange: TransportError::NoFrame { missed: 1 },
            read_only: Some(down.clone()),
        });
        let e = b.configure().expect_err("the inputs cannot be read");
        assert_eq!(
            e.to_string(),
            "failing drives: the drives' inputs cannot be read: segment: not up at t = 0.0000 s"
        );
        assert_eq!(transport_source(&e), Some(&down), "{e:?}");
        // A clone keeps the same source, and compares equal.
        assert_eq!(e.clone(), e);
    }

    #[test]
    fn a_refused_period_keeps_the_cycle_error_as_the_source() {
        let mut b = backend(Failing {
            exchange: TransportError::NoFrame { missed: 1 },
            read_only: None,
        });
        b.cfg.period_s = 0.0003;
        let e = b.configure().expect_err("0.3 ms is no drive cycle");
        let cycle = e
            .source()
            .and_then(|s| s.downcast_ref::<crate::cycle::CycleError>())
            .expect("the cycle error is the source");
        assert_eq!(
            e.to_string(),
            format!("failing drives: {cycle} at t = 0.0000 s")
        );
    }
}
