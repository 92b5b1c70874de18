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
    pub fn parse(s: &str) -> Option<PlantKind> {
        match s {
            "rapier" => Some(PlantKind::Rapier),
            "reduced" => Some(PlantKind::Reduced),
            _ => None,
        }
    }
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
    pub time_s: f64,
    /// Slider positions along their rails (m).
    pub q_m: Vector6<f64>,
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
    #[error("slider force command on slider {slider} is not finite ({value}) at t = {time_s:.4} s")]
    NonFiniteForce {
        slider: usize,
        value: f64,
        time_s: f64,
    },
    #[error("the plant's state became non-finite at t = {time_s:.4} s (the simulation diverged)")]
    Diverged { time_s: f64 },
    #[error("could not build the plant: {0}")]
    Build(String),
    #[error("the reduced plant left its valid range at t = {time_s:.4} s: {reason}")]
    Kinematics {
        time_s: f64,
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
