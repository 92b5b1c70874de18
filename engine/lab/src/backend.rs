//! The simulated rig behind the controller API's [`Backend`], where the drive adapter
//! (`sim_drive::DriveBackend`) stands on the rig. `write` applies the command and lets one servo
//! period pass; `read` reports the encoders and drives after it.

use nalgebra::Vector6;
use sim_control::backend::LifecycleMachine;
use sim_control::{Backend, BackendError, BackendState, Command, Lifecycle};
use sim_plant::Rig;

/// A [`Rig`] (plant, drives, instruments) as a back end.
pub struct SimBackend {
    name: String,
    rig: Rig,
    lifecycle: LifecycleMachine,
}

impl SimBackend {
    /// Wraps `rig`, named `sim (PLANT)` in messages after `plant_name` (`rapier`, `reduced`); the
    /// lifecycle starts unconfigured.
    pub fn new(rig: Rig, plant_name: &str) -> SimBackend {
        let name = format!("sim ({plant_name})");
        SimBackend {
            lifecycle: LifecycleMachine::new(&name),
            name,
            rig,
        }
    }

    /// The rig: instruments and the true state, for metrics (a controller never sees it).
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    fn failed(&self, e: impl std::fmt::Display) -> BackendError {
        BackendError::Failed {
            backend: self.name.clone(),
            message: e.to_string(),
            time_s: self.rig.read().time_s,
            source: None,
        }
    }
}

impl Backend for SimBackend {
    fn name(&self) -> &str {
        &self.name
    }

    fn period_s(&self) -> f64 {
        self.rig.dt_s()
    }

    fn chain_limits(&self) -> sim_control::ChainLimits {
        let (force_limit_n, force_step_n) = self.rig.chain_limits();
        sim_control::ChainLimits {
            force_limit_n,
            force_step_n,
        }
    }

    fn lifecycle(&self) -> Lifecycle {
        self.lifecycle.state()
    }

    fn configure(&mut self) -> Result<(), BackendError> {
        self.lifecycle
            .transition("configure", Lifecycle::Unconfigured, Lifecycle::Inactive)
    }

    fn activate(&mut self) -> Result<(), BackendError> {
        self.lifecycle
            .transition("activate", Lifecycle::Inactive, Lifecycle::Active)
    }

    /// Disabled drives deliver no force: the command is set to zero.
    fn deactivate(&mut self) -> Result<(), BackendError> {
        self.lifecycle
            .transition("deactivate", Lifecycle::Active, Lifecycle::Inactive)?;
        self.rig
            .write(&Vector6::zeros())
            .map_err(|e| self.failed(e))
    }

    fn read(&mut self) -> Result<BackendState, BackendError> {
        self.lifecycle
            .require("read", &[Lifecycle::Inactive, Lifecycle::Active])?;
        let r = self.rig.read();
        let enc = &r.instruments.encoders;
        Ok(BackendState {
            time_s: r.time_s,
            q_m: enc.position_m,
            q_dot_m_per_s: enc.velocity_m_per_s,
            current_a: Vector6::from_fn(|i, _| r.drives[i].current_a),
            current_limited: std::array::from_fn(|i| {
                r.drives[i].limit.is_some() || r.drives[i].dac_saturated
            }),
        })
    }

    fn write(&mut self, command: &Command) -> Result<(), BackendError> {
        self.lifecycle.require("write", &[Lifecycle::Active])?;
        self.rig
            .write_command(&command.feedback_n, &command.feedforward_n)
            .map_err(|e| self.failed(e))?;
        if let Err(e) = self.rig.step() {
            return Err(self.failed(e));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::Platform;
    use sim_plant::RigConfig;

    /// The lifecycle is ros2_control's: no reading before configure, no writing before activate,
    /// and a deactivated rig gets zero force. Time passes only on write.
    #[test]
    fn lifecycle_guards_read_and_write() {
        let p = Platform::default_platform().expect("platform");
        let cfg = RigConfig::default_for(&p).expect("config");
        let rig = Rig::new(&p, &cfg, &p.home(), &Vector6::zeros()).expect("rig");
        let mut b = SimBackend::new(rig, "rapier");
        let hold = Command {
            feedback_n: sim_model::dynamics::static_forces(&p, &p.home()).expect("statics"),
            feedforward_n: Vector6::zeros(),
        };
        assert!(matches!(
            b.read(),
            Err(BackendError::Lifecycle {
                operation: "read",
                state: Lifecycle::Unconfigured,
                ..
            })
        ));
        b.configure().expect("configure");
        assert!(b.read().is_ok());
        assert!(matches!(
            b.write(&hold),
            Err(BackendError::Lifecycle {
                operation: "write",
                state: Lifecycle::Inactive,
                ..
            })
        ));
        assert!(b.configure().is_err(), "configure twice");
        b.activate().expect("activate");
        let t0 = b.read().expect("read").time_s;
        b.write(&hold).expect("write");
        let t1 = b.read().expect("read").time_s;
        assert!(
            (t1 - t0 - b.period_s()).abs() < 1e-12,
            "one period per write"
        );
        b.deactivate().expect("deactivate");
        assert!(b.write(&hold).is_err(), "no writing once inactive");
    }
}
