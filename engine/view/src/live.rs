//! A run the viewer advances frame by frame: the simulated rig under a controller along a sinusoid,
//! with the last seconds of following error, accelerometer and pose kept for the plots and the
//! wire view. Parameters can change while it runs.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::Vector6;
use sim_control::plan::Trajectory;
use sim_control::run::ClosedLoop;
use sim_control::{
    Backend, Command, ControlError, Controller, Override, Param, ParamError, Params, Plan,
};
use sim_lab::{BackendChoice, ControllerChoice, Prepared, RunSpec, SimBackend};
use sim_model::{Axis, Motion, Platform};
use sim_plant::RigConfig;

/// What the user picked: everything a run starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// The platform as loaded (its own payload).
    pub platform: Platform,
    /// A shipped script (pid, feedforward, fuzzy_smc, computed_torque), a .rhai file or native:NAME.
    pub controller: String,
    /// The axis the sinusoid moves along.
    pub axis: Axis,
    /// Amplitude in mm for a translation, degrees for a rotation (the viewer's edge units).
    pub amplitude: f64,
    /// Frequency of the sinusoid (Hz; 0 holds the start pose).
    pub frequency_hz: f64,
    /// Payload mass (kg): the rated block scaled, as `--payload-mass`.
    pub payload_kg: f64,
    /// Time the start pose is held before the motion (s).
    pub hold_s: f64,
    /// The machine as built the plant moves: a shipped rig (`ideal`, `zhai2024`) or a rig file,
    /// applied to the platform above.
    pub rig: String,
}

/// One kept tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveSample {
    /// Run time from the start of the hold (s).
    pub time_s: f64,
    /// q_ref - q per slider (m).
    pub error_m: Vector6<f64>,
    /// Accelerometer channels x, y, z (V).
    pub accelerometer_v: [f64; 3],
    /// True platform pose (m, rad).
    pub pose: Vector6<f64>,
}

/// The run's state.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Ticking.
    Running,
    /// Stopped by a failure (controller, plant, limits); the commands were ramped down.
    Stopped(String),
}

/// A live run that cannot start, or a parameter it refuses; each keeps its source.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The payload asked for cannot be mounted.
    #[error("payload {kg} kg: {source}")]
    Payload {
        /// The payload's mass (kg).
        kg: f64,
        /// Why the platform refuses it.
        source: sim_model::DescriptionError,
    },
    /// The run's checks refuse it (motion, controller, parameters), as for `sim run`.
    #[error(transparent)]
    Run(#[from] sim_lab::LabError),
    /// The rig (the machine as built) cannot be built or read.
    #[error(transparent)]
    Rig(#[from] sim_plant::RigError),
    /// The controller cannot be built, or refuses a parameter change.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The closed loop does not start (the back end's lifecycle).
    #[error(transparent)]
    Start(#[from] sim_control::run::RunError),
}

/// A live run.
pub struct Live {
    /// What the run was started with.
    pub setup: Setup,
    /// The platform it moves (the setup's with its payload), shared with the run's plan.
    pub platform: Arc<Platform>,
    plan: Arc<Plan>,
    backend: SimBackend,
    choice: ControllerChoice,
    controller: Box<dyn Controller + Send>,
    /// The parameters in force.
    pub params: Params,
    previous: Command,
    /// Running, or stopped and why.
    pub status: Status,
    /// Kept ticks, oldest first, over the last [`Live::KEEP_S`].
    pub history: VecDeque<LiveSample>,
    /// Every how many ticks one is kept.
    keep_every: usize,
    ticks: usize,
    /// Set when a parameter change rebuilt the controller (a native law keeps no live parameters).
    pub note: Option<String>,
}

impl Live {
    /// Seconds of history kept for the plots.
    pub const KEEP_S: f64 = 4.0;
    /// Longest stretch checked for reach and limits at start (a sinusoid repeats, so two periods
    /// or this long, whichever is shorter, cover it).
    const CHECK_S: f64 = 10.0;

    /// Starts a run: the platform with the payload, the motion checked for reach, limits and
    /// forces, the controller with its default parameters (or `params`, if given).
    pub fn start(setup: &Setup, params: Option<&Params>) -> Result<Live, LiveError> {
        let platform = Arc::new(
            setup
                .platform
                .with_payload(setup.platform.rated_payload_scaled(setup.payload_kg))
                .map_err(|source| LiveError::Payload {
                    kg: setup.payload_kg,
                    source,
                })?,
        );
        let amplitude = if setup.axis.is_rotation() {
            setup.amplitude.to_radians()
        } else {
            setup.amplitude * 1e-3
        };
        let motion = Motion::sine(
            platform.home(),
            setup.axis,
            amplitude,
            setup.frequency_hz,
            0.0,
        );
        let mut rig_cfg = RigConfig::default_for(&platform)?;
        let machine = sim_lab::machine::RigSelection::named(setup.rig.trim()).machine()?;
        rig_cfg.machine = Arc::new(machine);
        let dt = rig_cfg.servo_period_s();
        let span = if setup.frequency_hz > 0.0 {
            (2.0 / setup.frequency_hz).min(Self::CHECK_S)
        } else {
            1.0
        };
        let choice = ControllerChoice::parse(&setup.controller)?;
        // The run is open-ended; its spec covers the span the start checks (a sinusoid repeats).
        let spec = RunSpec {
            platform: platform.clone(),
            motion,
            motion_label: String::new(),
            duration_s: span,
            hold_s: setup.hold_s,
            discard_s: 0.0,
            controller: choice.clone(),
            overrides: params
                .iter()
                .flat_map(|p| p.0.iter())
                .map(|(name, v)| Override::typed(name, v.clone()))
                .collect(),
            trajectory: Trajectory::Exact,
            rig: rig_cfg,
            backend: BackendChoice::Sim,
            max_ticks: sim_lab::run::MAX_TICKS,
        };
        // The checks every run makes (times, motion, parameters) and the controller, as for
        // `sim run`.
        let (params, plan, controller) = Prepared::new(&spec, dt)?.into_parts();
        let mut backend = spec.sim_backend(&plan)?;
        ClosedLoop::new(&plan).start(&mut backend)?;
        Ok(Live {
            setup: setup.clone(),
            platform,
            plan,
            backend,
            choice,
            controller,
            params,
            previous: Command::default(),
            status: Status::Running,
            history: VecDeque::new(),
            // 2500 Hz servo: every 5th tick gives 500 samples per second for the plots.
            keep_every: ((2e-3 / dt).round() as usize).max(1),
            ticks: 0,
            note: None,
        })
    }

    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.backend.rig().read().time_s
    }

    /// The servo period (s).
    pub fn period_s(&self) -> f64 {
        self.backend.period_s()
    }

    /// Advances the run by `sim_s` of simulated time, or until `budget` of wall time is spent;
    /// returns the ticks run. A failure ramps the commands down and stops the run.
    pub fn advance(&mut self, sim_s: f64, budget: Duration) -> usize {
        if self.status != Status::Running {
            return 0;
        }
        let started = Instant::now();
        let steps = (sim_s / self.period_s()).round() as usize;
        let mut lp = ClosedLoop::resume(&self.plan, self.previous);
        let mut done = 0;
        while done < steps && started.elapsed() < budget {
            match lp.tick(&mut self.backend, self.controller.as_mut()) {
                Ok(tick) => {
                    self.ticks += 1;
                    done += 1;
                    if self.ticks.is_multiple_of(self.keep_every) {
                        let rig = self.backend.rig();
                        self.history.push_back(LiveSample {
                            time_s: tick.state.time_s,
                            error_m: tick.observation.reference.q_m - tick.state.q_m,
                            accelerometer_v: rig.read().instruments.accelerometer.voltage_v.into(),
                            pose: rig.true_state().pose,
                        });
                    }
                }
                Err(e) => {
                    self.status =
                        Status::Stopped(match lp.ramp_down(&mut self.backend, |_| (), |_, _| ()) {
                            Ok(()) => e.to_string(),
                            Err(ramp) => format!("{e}; the ramp-down after it failed too: {ramp}"),
                        });
                    break;
                }
            }
        }
        self.previous = lp.previous();
        let now = self.time_s();
        while self
            .history
            .front()
            .is_some_and(|s| s.time_s < now - Self::KEEP_S)
        {
            self.history.pop_front();
        }
        done
    }

    /// Sets parameter `name` to `value` while running. A script takes it at the next tick with
    /// its state kept; a native law is built anew (its state starts over), and `note` says so.
    pub fn set_param(&mut self, name: &str, value: Param) -> Result<(), LiveError> {
        let mut one = Params::default();
        one.0.insert(name.to_string(), value.clone());
        let mut all = self.params.clone();
        all.0.insert(name.to_string(), value);
        match self.controller.set_params(&one) {
            Ok(()) => {
                self.note = None;
            }
            Err(ControlError::Param {
                reason: ParamError::AtStartOnly,
                ..
            }) => {
                self.controller = self.choice.build(&all, &self.plan, self.period_s())?;
                self.note = Some(format!(
                    "{} takes parameters at start only: it was built anew (its state starts over)",
                    self.controller.name()
                ));
            }
            Err(e) => return Err(e.into()),
        }
        self.params = all;
        Ok(())
    }

    /// The latest kept sample.
    pub fn latest(&self) -> Option<&LiveSample> {
        self.history.back()
    }
}
