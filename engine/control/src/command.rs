//! What a controller sees each servo tick and what it returns, and the trait every controller
//! implements (native Rust or a Rhai script).

use nalgebra::Vector6;
use sim_model::KinematicsError;

use crate::plan::Reference;

/// Everything a controller may use at one servo tick. Sliders are numbered 1-6 in messages and
/// 0-5 in vectors (NOTATION.md); positions along each rail in m, forces in N.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Time of this tick (s), counted from the start of the run (the hold before the motion included).
    pub time_s: f64,
    /// Servo period (s): the time until the next tick.
    pub dt_s: f64,
    /// What the drive chain can do with a command: its force limit and step (N).
    pub chain: crate::backend::ChainLimits,
    /// Slider positions measured by the encoders (m).
    pub q_m: Vector6<f64>,
    /// The servo's velocity estimate of each slider (m/s).
    pub q_dot_m_per_s: Vector6<f64>,
    /// The planned motion at this tick, in task space and slider space.
    pub reference: Reference,
    /// The command returned at the previous tick (zero at the first).
    pub previous: Command,
}

/// Six slider force commands (N), split so that a back end can route the feedforward part to its
/// own input (the paper adds the torque feedforward at the drive's current loop; CiA 402 has the
/// torque offset 0x60B2 for it).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Command {
    /// The servo law's output: position loop, its velocity and acceleration feedforward gains (N).
    pub feedback_n: Vector6<f64>,
    /// Model-based force feedforward, added at the current loop (N).
    pub feedforward_n: Vector6<f64>,
}

impl Command {
    /// Feedback plus feedforward: the force each drive is asked for (N).
    pub fn total_n(&self) -> Vector6<f64> {
        self.feedback_n + self.feedforward_n
    }

    /// The first non-finite force, as (slider 1-6, part, value).
    pub fn first_non_finite(&self) -> Option<(usize, &'static str, f64)> {
        for (part, v) in [
            ("feedback", &self.feedback_n),
            ("feedforward", &self.feedforward_n),
        ] {
            if let Some(i) = v.iter().position(|f| !f.is_finite()) {
                return Some((i + 1, part, v[i]));
            }
        }
        None
    }
}

/// Why a controller could not give a command. Each variant names the controller and the simulated
/// time, so a message alone says where and when.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ControlError {
    /// A script failed to compile or raised an error; `location` is `file:line:column`.
    #[error("{location}: {message}{}", at_time(*time_s))]
    Script {
        /// Where: `file:line:column`, or as much of it as is known (the script's name alone).
        location: String,
        /// What went wrong, in words.
        message: String,
        /// Simulated time of the tick (None when compiling or initialising).
        time_s: Option<f64>,
    },
    /// The command does not have six forces.
    #[error(
        "{controller}: the {part} command has {found} forces, expected 6 (one per slider) at t = {time_s:.4} s"
    )]
    WrongLength {
        /// The controller's name, as [`Controller::name`] gives it.
        controller: String,
        /// Which part of the command: `feedback` or `feedforward`.
        part: String,
        /// The number of forces returned.
        found: usize,
        /// Simulated time of the tick (s).
        time_s: f64,
    },
    /// A force is NaN or infinite.
    #[error(
        "{controller}: the {part} force of slider {slider} is not finite ({value}) at t = {time_s:.4} s"
    )]
    NonFinite {
        /// The controller's name, as [`Controller::name`] gives it.
        controller: String,
        /// Which part of the command: `feedback` or `feedforward`.
        part: String,
        /// The first slider with a non-finite force, 1 to 6.
        slider: usize,
        /// The force found (NaN or infinite).
        value: f64,
        /// Simulated time of the tick (s).
        time_s: f64,
    },
    /// The controller's model failed (an unreachable pose, a singular Jacobian).
    #[error("{controller}: model: {reason} at t = {time_s:.4} s")]
    Model {
        /// The controller's name, as [`Controller::name`] gives it.
        controller: String,
        /// The model's error.
        reason: KinematicsError,
        /// Simulated time of the tick (s); 0 when the model failed while the controller was built.
        time_s: f64,
    },
    /// A parameter the controller needs is missing or has the wrong type.
    #[error("{controller}: {reason}")]
    Param {
        /// The controller's name, as [`Controller::name`] gives it.
        controller: String,
        /// Which parameter, and what was wrong with it.
        reason: crate::params::ParamError,
    },
}

fn at_time(time_s: Option<f64>) -> String {
    time_s.map_or(String::new(), |t| format!(" (at t = {t:.4} s)"))
}

/// A control law: one call per servo tick. Native and scripted controllers implement it alike; the
/// closed loop and the back ends see nothing else.
pub trait Controller {
    /// The name used in messages: a script's file name, or `native:pid`.
    fn name(&self) -> &str;
    /// The command for this tick.
    fn step(&mut self, obs: &Observation) -> Result<Command, ControlError>;
    /// Takes new parameter values while running, keeping the controller's state (the viewer's
    /// sliders). A controller that reads its parameters only at start refuses; the caller then
    /// builds a new one.
    fn set_params(&mut self, params: &crate::Params) -> Result<(), ControlError> {
        let _ = params;
        Err(ControlError::Param {
            controller: self.name().to_string(),
            reason: crate::params::ParamError::AtStartOnly,
        })
    }
}

/// Checks that every force of `cmd` is finite; the error names the slider and the part.
pub fn check_command(controller: &str, cmd: &Command, time_s: f64) -> Result<(), ControlError> {
    match cmd.first_non_finite() {
        None => Ok(()),
        Some((slider, part, value)) => Err(ControlError::NonFinite {
            controller: controller.to_string(),
            part: part.to_string(),
            slider,
            value,
            time_s,
        }),
    }
}
