//! The closed loop: read the back end, build the observation, ask the controller, check its command,
//! write it. A controller's failure (an error, a wrong or non-finite command) stops the loop with the
//! time and the reason, after ramping the last good command down so the plant is left safe.

use nalgebra::Vector6;
use sim_model::KinematicsError;

use crate::backend::{Backend, BackendError, BackendState, Lifecycle};
use crate::command::{Command, ControlError, Controller, Observation, check_command};
use crate::plan::Plan;

/// Default duration of the ramp from the last good command to zero after a failure (s): long against
/// the current loop (0.1 ms) so the drives do not jerk, short against the mechanism's unstable modes
/// (time constants from 0.18 s), so the platform barely moves while the force goes.
pub const DEFAULT_RAMP_DOWN_S: f64 = 0.02;

/// The number of servo ticks a ramp of `duration_s` takes at period `period_s`: at least one.
/// The one rule for every ramp-down, the loop's after a controller failure and the supervisor's
/// after a trip, so the two write the same commands.
pub fn ramp_steps(duration_s: f64, period_s: f64) -> usize {
    (duration_s / period_s).ceil().max(1.0) as usize
}

/// The command at tick `k` (1-based) of a ramp of `steps` ticks from `from` to zero: linear, zero
/// at the last tick.
pub fn ramp_command(from: &Command, k: usize, steps: usize) -> Command {
    let scale = 1.0 - k as f64 / steps as f64;
    Command {
        feedback_n: from.feedback_n * scale,
        feedforward_n: from.feedforward_n * scale,
    }
}

/// Why a closed loop stopped early.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum RunError {
    /// The controller failed or returned a command that does not pass the check.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The back end refused an operation or failed.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// The plan's reference could not be computed at a reading's time (its pose out of reach of
    /// the inverse kinematics).
    #[error("the reference motion is unreachable at t = {time_s:.4} s: {reason}")]
    Reference {
        /// The reading's time (s).
        time_s: f64,
        /// The model's error.
        reason: KinematicsError,
    },
    /// The run failed, and the ramp-down after it failed too: both are said.
    #[error("{cause}; the ramp-down after it failed too: {ramp}")]
    RampDown {
        /// The failure that stopped the run.
        cause: Box<RunError>,
        /// The first failure during the ramp-down that followed.
        ramp: Box<RunError>,
    },
}

/// Whether a tick ran the controller or ramped down after a failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The controller ran and its command was written.
    Control,
    /// The loop wrote a step of the ramp to zero after a failure.
    RampDown,
}

/// One servo tick as it happened: what the controller saw, what it commanded.
#[derive(Clone, Debug, PartialEq)]
pub struct Tick {
    /// Whether the controller ran or the loop was ramping down.
    pub phase: Phase,
    /// The drives' reading at this tick (currents over the period before it).
    pub state: BackendState,
    /// What the controller saw (on a ramp tick, what it would have seen).
    pub observation: Observation,
    /// The command written at this tick.
    pub command: Command,
}

/// The loop's own state between ticks: the plan and the last command.
pub struct ClosedLoop<'a> {
    plan: &'a Plan,
    previous: Command,
    /// Time of the last reading (s), for a ramp tick whose reading fails.
    read_at_s: Option<f64>,
}

impl<'a> ClosedLoop<'a> {
    /// A loop at the start of `plan`, its previous command zero.
    pub fn new(plan: &'a Plan) -> ClosedLoop<'a> {
        ClosedLoop {
            plan,
            previous: Command::default(),
            read_at_s: None,
        }
    }

    /// A loop that goes on from a command written before (a run advanced in pieces, as the
    /// viewer does frame by frame).
    pub fn resume(plan: &'a Plan, previous: Command) -> ClosedLoop<'a> {
        ClosedLoop {
            plan,
            previous,
            read_at_s: None,
        }
    }

    /// The last command written.
    pub fn previous(&self) -> Command {
        self.previous
    }

    /// Configures and activates `backend` if it is not active yet.
    pub fn start(&self, backend: &mut dyn Backend) -> Result<(), RunError> {
        if backend.lifecycle() == Lifecycle::Unconfigured {
            backend.configure()?;
        }
        if backend.lifecycle() == Lifecycle::Inactive {
            backend.activate()?;
        }
        Ok(())
    }

    /// One servo tick. On a controller error nothing is written: call [`ClosedLoop::ramp_down`].
    pub fn tick(
        &mut self,
        backend: &mut dyn Backend,
        controller: &mut dyn Controller,
    ) -> Result<Tick, RunError> {
        let state = backend.read()?;
        let time_s = state.time_s;
        self.read_at_s = Some(time_s);
        let reference = self
            .plan
            .at(time_s)
            .map_err(|reason| RunError::Reference { time_s, reason })?;
        let observation = Observation {
            time_s,
            dt_s: backend.period_s(),
            chain: backend.chain_limits(),
            q_m: state.q_m,
            q_dot_m_per_s: state.q_dot_m_per_s,
            reference,
            previous: self.previous,
        };
        let command = controller.step(&observation)?;
        check_command(controller.name(), &command, time_s)?;
        backend.write(&command)?;
        self.previous = command;
        Ok(Tick {
            phase: Phase::Control,
            state,
            observation,
            command,
        })
    }

    /// Ramps the last good command linearly to zero over the back end's ramp time
    /// ([`Backend::ramp_down_s`]), then deactivates the back end. Each ramp tick goes to `record`
    /// with what `observe` saw of the back end just before it, so the record shows what the plant
    /// did meanwhile. A supervised back end that tripped writes its own ramp, by the same rule
    /// ([`ramp_command`]), so what is recorded is what it wrote. A reading that fails (a drive in
    /// fault, lost process data) does not stop the ramp, which is what keeps the other drives
    /// safe: that tick is recorded with its readings as NaN (not read), one period on. Nor does a
    /// write that fails (a drive adapter reports a faulted drive after the frame went out to the
    /// others): the ramp goes on to zero, and the first failure is returned at the end.
    pub fn ramp_down<B: Backend, X>(
        &mut self,
        backend: &mut B,
        mut observe: impl FnMut(&B) -> X,
        mut record: impl FnMut(&Tick, &X),
    ) -> Result<(), RunError> {
        let dt = backend.period_s();
        let steps = ramp_steps(backend.ramp_down_s(), dt);
        let last = self.previous;
        let mut failure = None;
        for k in 1..=steps {
            let seen = observe(backend);
            let state = match backend.read() {
                Ok(s) => s,
                Err(_) => BackendState {
                    time_s: self.read_at_s.map_or(0.0, |t| t + dt),
                    q_m: Vector6::repeat(f64::NAN),
                    q_dot_m_per_s: Vector6::repeat(f64::NAN),
                    current_a: Vector6::repeat(f64::NAN),
                    current_limited: [false; 6],
                },
            };
            self.read_at_s = Some(state.time_s);
            let command = ramp_command(&last, k, steps);
            if let Err(e) = backend.write(&command) {
                failure.get_or_insert(RunError::from(e));
            }
            let reference = self.plan.at(state.time_s).unwrap_or_default();
            let tick = Tick {
                phase: Phase::RampDown,
                state,
                observation: Observation {
                    time_s: state.time_s,
                    dt_s: dt,
                    chain: backend.chain_limits(),
                    q_m: state.q_m,
                    q_dot_m_per_s: state.q_dot_m_per_s,
                    reference,
                    previous: self.previous,
                },
                command,
            };
            record(&tick, &seen);
            self.previous = command;
        }
        if let Err(e) = backend.deactivate() {
            failure.get_or_insert(RunError::from(e));
        }
        failure.map_or(Ok(()), Err)
    }
}

/// Runs `controller` on `backend` along `plan` for `steps` servo periods. Before each tick
/// `observe` looks at the back end (the instruments of a simulated rig, say) and `record` gets the
/// tick with what was seen. On a failure the command is ramped down over the back end's ramp time
/// (those ticks recorded too), the back end deactivated, and the failure returned; everything
/// recorded so far stays with the caller. A failure of the ramp itself is added to the error.
pub fn run_closed_loop<B: Backend, X>(
    backend: &mut B,
    controller: &mut dyn Controller,
    plan: &Plan,
    steps: usize,
    mut observe: impl FnMut(&B) -> X,
    mut record: impl FnMut(&Tick, &X),
) -> Result<usize, RunError> {
    let mut lp = ClosedLoop::new(plan);
    lp.start(backend)?;
    for _ in 0..steps {
        let seen = observe(backend);
        match lp.tick(backend, controller) {
            Ok(tick) => record(&tick, &seen),
            Err(e) => {
                return Err(match lp.ramp_down(backend, &mut observe, &mut record) {
                    Ok(()) => e,
                    Err(ramp) => RunError::RampDown {
                        cause: Box::new(e),
                        ramp: Box::new(ramp),
                    },
                });
            }
        }
    }
    backend.deactivate()?;
    Ok(steps)
}
