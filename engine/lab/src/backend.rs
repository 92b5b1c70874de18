//! The simulated rig behind the controller API's [`Backend`]: what a physical drive adapter will
//! replace. `write` applies the command and lets one servo period pass; `read` reports the encoders
//! and drives after it.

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
            .write(&command.total_n())
            .map_err(|e| self.failed(e))?;
        if let Err(e) = self.rig.step() {
            return Err(self.failed(e));
        }
        Ok(())
    }
}
