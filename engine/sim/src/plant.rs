//! The plant interface the simulated mechanisms implement (the rapier multibody and the reduced
//! model), and its true state. The physical machine is not a plant: it is reached through the
//! drive adapter (`sim_drive::DriveBackend`), which reports what its drives measure.

use nalgebra::{Matrix3, Vector6};
use sim_model::kinematics::rotation;

/// Which simulated plant to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// The rapier3d multibody: every body, joint and loop closure simulated. The default.
    #[default]
    Rapier,
    /// The task-space equations M_X X_ddot + V_X X_dot + G_X = J^T tau integrated by RK4.
    Reduced,
}

impl PlantKind {
    /// The kind named `rapier` or `reduced`, as the command line spells it; None for any other name.
    pub fn parse(s: &str) -> Option<PlantKind> {
        match s {
            "rapier" => Some(PlantKind::Rapier),
            "reduced" => Some(PlantKind::Reduced),
            _ => None,
        }
    }

    /// The kind's name, `rapier` or `reduced`: the one [`PlantKind::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            PlantKind::Rapier => "rapier",
            PlantKind::Reduced => "reduced",
        }
    }
}

/// The true mechanical state at the end of a step (for metrics and validation; controllers see only
/// instruments). Base frame, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Simulated time since the plant was built (s).
    pub time_s: f64,
    /// Slider positions along their rails (m).
    pub q_m: Vector6<f64>,
    /// Slider velocities along their rails (m/s).
    pub q_dot_m_per_s: Vector6<f64>,
    /// Platform pose [x, y, z, alpha, beta, gamma].
    pub pose: Vector6<f64>,
    /// Platform twist [v; omega] of the platform origin.
    pub twist: Vector6<f64>,
    /// Platform acceleration [a; omega_dot] of the platform origin at the end of the step.
    pub accel: Vector6<f64>,
}

impl PlantState {
    /// Platform rotation R (platform to base).
    pub fn rotation(&self) -> Matrix3<f64> {
        rotation(&self.pose.fixed_rows::<3>(3).into_owned())
    }
}

/// Errors while stepping a plant.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PlantError {
    /// A force given to [`Plant::set_forces`] is NaN or infinite; the plant keeps its previous forces.
    #[error("slider force command on slider {slider} is not finite ({value}) at t = {time_s:.4} s")]
    NonFiniteForce {
        /// The slider, numbered 1 to 6.
        slider: usize,
        /// The force found (N).
        value: f64,
        /// The plant's time when the forces were set (s).
        time_s: f64,
    },
    #[error("the plant's state became non-finite at t = {time_s:.4} s (the simulation diverged)")]
    /// The pose or twist became NaN or infinite in a step, or the reduced plant met a singular mass
    /// matrix or Euler-rate map.
    Diverged {
        /// The plant's time at the failure (s).
        time_s: f64,
    },
    /// Rapier refused a leg's joint chain while the plant was built; the text names the leg.
    #[error("could not build the plant: {0}")]
    Build(String),
    /// The kinematics failed at a pose: the start pose of a plant being built, a state of the
    /// reduced plant during a step, or a planned pose in [`crate::validate`].
    #[error("the reduced plant left its valid range at t = {time_s:.4} s: {reason}")]
    Kinematics {
        /// The time of that pose (s); 0 at the start.
        time_s: f64,
        /// What failed (leg out of reach, singular Jacobian, ...).
        reason: sim_model::KinematicsError,
    },
}

/// A mechanism that can be driven by six slider forces and stepped by one servo period.
pub trait Plant: Send {
    /// The step length (s), equal to the servo period.
    fn dt_s(&self) -> f64;
    /// Sets the six slider forces (N, along each rail), held constant over the next step.
    fn set_forces(&mut self, forces_n: &Vector6<f64>) -> Result<(), PlantError>;
    /// Advances one step.
    fn step(&mut self) -> Result<(), PlantError>;
    /// The true state now.
    fn state(&self) -> PlantState;
    /// Largest distance between a leg's upper joint and its platform joint (m); zero for a plant that
    /// closes the loops exactly.
    fn closure_gap_m(&self) -> f64;
    /// Which kind of plant it is.
    fn kind(&self) -> PlantKind;
}

/// Checks six forces for finiteness before they reach a plant.
pub(crate) fn check_forces(forces_n: &Vector6<f64>, time_s: f64) -> Result<(), PlantError> {
    match forces_n.iter().position(|f| !f.is_finite()) {
        Some(i) => Err(PlantError::NonFiniteForce {
            slider: i + 1,
            value: forces_n[i],
            time_s,
        }),
        None => Ok(()),
    }
}
