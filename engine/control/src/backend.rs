//! The interface between a controller host and what it drives: the simulated rig
//! (`sim_lab::SimBackend`), or the drive adapter over CiA 402 drives (`sim_drive::DriveBackend`,
//! on emulated drives or an EtherCAT segment), each behind the safety supervisor when it is
//! hardware. Modelled on ros2_control's hardware interface: a lifecycle (configure,
//! activate, deactivate) and, while active, one `read` and one `write` per servo period.

use nalgebra::Vector6;

use crate::command::Command;

/// Lifecycle states, as ros2_control's: unconfigured -> (configure) -> inactive -> (activate) ->
/// active -> (deactivate) -> inactive. Reading is allowed once configured; writing only when active.
/// A safety trip ends in `Error` (ros2_control's `on_error`): the drives are disabled and stay so
/// until a deliberate reset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lifecycle {
    /// Not configured yet: the state a back end starts in.
    Unconfigured,
    /// Configured, drives disabled: reading is allowed, writing is not.
    Inactive,
    /// Drives enabled: one `read` and one `write` per servo period.
    Active,
    /// Tripped by the safety supervisor: drives disabled until a deliberate reset.
    Error,
}

/// What the drives report at one servo tick.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BackendState {
    /// Time of this reading (s).
    pub time_s: f64,
    /// Encoder positions of the six sliders (m).
    pub q_m: Vector6<f64>,
    /// The servo's velocity estimates (m/s).
    pub q_dot_m_per_s: Vector6<f64>,
    /// Each motor's current over the last period (A).
    pub current_a: Vector6<f64>,
    /// Which drives limited their current (DAC, peak or continuous rating) over the last period.
    pub current_limited: [bool; 6],
}

/// What the drive chain of a back end can do with a force command: the force it saturates at and
/// the smallest step it resolves (N). A controller reads them from its observation instead of
/// repeating the figures of one chain (`obs.force_limit_n`, `obs.force_step_n` in a script).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ChainLimits {
    /// The largest force a slider's command can ask for (N): the chain's full scale or its
    /// current limit, whichever is lower.
    pub force_limit_n: f64,
    /// One step of the command (N): a DAC count on an analogue chain, one per mille on EtherCAT.
    pub force_step_n: f64,
}

/// A back end refused an operation or failed.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum BackendError {
    /// An operation was asked for in a lifecycle state that does not allow it (a `write` before
    /// `activate`, a second `configure`).
    #[error("{backend}: cannot {operation} while {state:?}")]
    Lifecycle {
        /// The back end's name, as [`Backend::name`] gives it.
        backend: String,
        /// The refused operation (`configure`, `activate`, `deactivate`, `read`, `write`).
        operation: &'static str,
        /// The state the back end was in.
        state: Lifecycle,
    },
    /// The back end could not do what was asked: a drive fault, a transport error, a safety trip.
    #[error("{backend}: {message} at t = {time_s:.4} s")]
    Failed {
        /// The back end's name, as [`Backend::name`] gives it.
        backend: String,
        /// What went wrong, in words (with the source's own words when there is one).
        message: String,
        /// The run's time when it failed (s).
        time_s: f64,
        /// The error beneath, kept whole when there is one (the transport's, say): what
        /// [`std::error::Error::source`] gives.
        #[source]
        source: Option<BackendSource>,
    },
}

/// The error beneath a [`BackendError::Failed`], kept whole. It points at that error as a `Box`
/// would (so [`std::error::Error::source`] gives the error itself, which downcasts to its type),
/// and is shared so that a `BackendError` stays `Clone`.
#[derive(Clone, Debug)]
pub struct BackendSource(std::sync::Arc<dyn std::error::Error + Send + Sync>);

impl BackendSource {
    /// The error `e`, kept whole.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> BackendSource {
        BackendSource(std::sync::Arc::new(e))
    }
}

impl std::ops::Deref for BackendSource {
    type Target = dyn std::error::Error + Send + Sync;

    fn deref(&self) -> &Self::Target {
        &*self.0
    }
}

/// Two sources are equal when they are the same error or say the same (back-end errors compare).
impl PartialEq for BackendSource {
    fn eq(&self, other: &BackendSource) -> bool {
        std::sync::Arc::ptr_eq(&self.0, &other.0) || self.0.to_string() == other.0.to_string()
    }
}

/// A set of six slider drives with their encoders, simulated or real.
pub trait Backend {
    /// The name used in messages (`sim (rapier)`, `ethercat eth0`).
    fn name(&self) -> &str;
    /// The servo period (s): the time one `write` lets pass.
    fn period_s(&self) -> f64;
    /// The force limit and resolution of the drive chain behind this back end.
    fn chain_limits(&self) -> ChainLimits;
    /// The lifecycle state now.
    fn lifecycle(&self) -> Lifecycle;
    /// Checks and applies the configuration; unconfigured -> inactive.
    fn configure(&mut self) -> Result<(), BackendError>;
    /// Enables the drives; inactive -> active.
    fn activate(&mut self) -> Result<(), BackendError>;
    /// Disables the drives (zero force); active -> inactive.
    fn deactivate(&mut self) -> Result<(), BackendError>;
    /// The drives' state now.
    fn read(&mut self) -> Result<BackendState, BackendError>;
    /// Sends six force commands; they act for one servo period, after which the next `read` reports.
    fn write(&mut self, command: &Command) -> Result<(), BackendError>;
    /// The time the forces are ramped to zero over after a failure (s): the supervisor's limit
    /// on a supervised back end, [`crate::run::DEFAULT_RAMP_DOWN_S`] otherwise.
    fn ramp_down_s(&self) -> f64 {
        crate::run::DEFAULT_RAMP_DOWN_S
    }
}

/// The lifecycle bookkeeping every back end needs: checks each transition and names the refused one.
#[derive(Clone, Debug)]
pub struct LifecycleMachine {
    backend: String,
    state: Lifecycle,
}

impl LifecycleMachine {
    /// A machine in [`Lifecycle::Unconfigured`]; `backend` is the name its errors carry.
    pub fn new(backend: &str) -> LifecycleMachine {
        LifecycleMachine {
            backend: backend.to_string(),
            state: Lifecycle::Unconfigured,
        }
    }

    /// The current state.
    pub fn state(&self) -> Lifecycle {
        self.state
    }

    /// Moves from `from` to `to`, or names the operation refused in the current state.
    pub fn transition(
        &mut self,
        operation: &'static str,
        from: Lifecycle,
        to: Lifecycle,
    ) -> Result<(), BackendError> {
        if self.state != from {
            return Err(self.refuse(operation));
        }
        self.state = to;
        Ok(())
    }

    /// Ok when the state is one of `allowed`, else the error naming `operation`.
    pub fn require(
        &self,
        operation: &'static str,
        allowed: &[Lifecycle],
    ) -> Result<(), BackendError> {
        if allowed.contains(&self.state) {
            Ok(())
        } else {
            Err(self.refuse(operation))
        }
    }

    fn refuse(&self, operation: &'static str) -> BackendError {
        BackendError::Lifecycle {
            backend: self.backend.clone(),
            operation,
            state: self.state,
        }
    }
}
