//! The reduced plant: the task-space equations of motion M_X X_ddot + V_X X_dot + G_X = J^T tau
//! (paper eqs. 22-25, from `sim_model::dynamics::task_space_terms`) integrated by classical RK4.
//!
//! State: the pose (Euler angles) and the twist [v; omega]. Legs and sliders follow from the kinematics
//! exactly, so the loops are closed by construction. Fourth order: it tracks the model far more closely
//! than rapier's first-order integrator, and serves as the independent check of the rapier plant.

use nalgebra::Vector6;
use sim_model::Platform;
use sim_model::dynamics::{TaskSpaceTerms, task_space_terms};
use sim_model::kinematics::pose_rates_from_twist;

use crate::plant::{Plant, PlantError, PlantKind, PlantState, check_forces};

/// Settings of the reduced plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReducedSettings {
    /// Step length = servo period (s).
    pub dt_s: f64,
    /// RK4 steps per servo period.
    pub substeps: usize,
}

impl Default for ReducedSettings {
    fn default() -> Self {
        ReducedSettings {
            dt_s: 4e-4,
            substeps: 1,
        }
    }
}

/// The RK4 task-space plant.
pub struct ReducedPlant {
    platform: Platform,
    settings: ReducedSettings,
    pose: Vector6<f64>,
    twist: Vector6<f64>,
    forces_n: Vector6<f64>,
    time_s: f64,
    /// The dynamics at the current state, reused by the next step's first RK4 stage.
    terms: TaskSpaceTerms,
    accel: Vector6<f64>,
}

impl ReducedPlant {
    /// Builds the plant of `p` at `pose` moving with `twist` ([v; omega] of the platform origin,
    /// base frame); fails if the task-space dynamics cannot be evaluated there.
    pub fn new(
        p: &Platform,
        settings: ReducedSettings,
        pose: &Vector6<f64>,
        twist: &Vector6<f64>,
    ) -> Result<Self, PlantError> {
        let terms = task_space_terms(p, pose, twist).map_err(|reason| PlantError::Kinematics {
            time_s: 0.0,
            reason,
        })?;
        let mut plant = ReducedPlant {
            platform: p.clone(),
            settings,
            pose: *pose,
            twist: *twist,
            forces_n: Vector6::zeros(),
            time_s: 0.0,
            terms,
            accel: Vector6::zeros(),
        };
        plant.accel = plant.acceleration(&plant.terms)?;
        Ok(plant)
    }

    /// X_ddot = M_X^-1 (J^T tau - V_X X_dot - G_X).
    fn acceleration(&self, terms: &TaskSpaceTerms) -> Result<Vector6<f64>, PlantError> {
        let rhs = terms.residual_force(&self.forces_n);
        terms
            .mass_matrix_x
            .cholesky()
            .map(|c| c.solve(&rhs))
            .ok_or(PlantError::Diverged {
                time_s: self.time_s,
            })
    }

    /// Time derivative of (pose, twist) at a state.
    fn derivative(
        &self,
        pose: &Vector6<f64>,
        twist: &Vector6<f64>,
        terms: Option<&TaskSpaceTerms>,
    ) -> Result<(Vector6<f64>, Vector6<f64>), PlantError> {
        let at = |reason| PlantError::Kinematics {
            time_s: self.time_s,
            reason,
        };
        let owned;
        let terms = match terms {
            Some(t) => t,
            None => {
                owned = task_space_terms(&self.platform, pose, twist).map_err(at)?;
                &owned
            }
        };
        let rates = pose_rates_from_twist(pose, twist).ok_or(PlantError::Diverged {
            time_s: self.time_s,
        })?;
        Ok((rates, self.acceleration(terms)?))
    }
}

impl Plant for ReducedPlant {
    fn dt_s(&self) -> f64 {
        self.settings.dt_s
    }

    fn set_forces(&mut self, forces_n: &Vector6<f64>) -> Result<(), PlantError> {
        check_forces(forces_n, self.time_s)?;
        self.forces_n = *forces_n;
        Ok(())
    }

    fn step(&mut self) -> Result<(), PlantError> {
        let h = self.settings.dt_s / self.settings.substeps as f64;
        for _ in 0..self.settings.substeps {
            let (x, v) = (self.pose, self.twist);
            let (k1x, k1v) = self.derivative(&x, &v, Some(&self.terms))?;
            let (k2x, k2v) =
                self.derivative(&(x + k1x * (h / 2.0)), &(v + k1v * (h / 2.0)), None)?;
            let (k3x, k3v) =
                self.derivative(&(x + k2x * (h / 2.0)), &(v + k2v * (h / 2.0)), None)?;
            let (k4x, k4v) = self.derivative(&(x + k3x * h), &(v + k3v * h), None)?;
            self.pose = x + (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
            self.twist = v + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
            self.time_s += h;
            if !(self
                .pose
                .iter()
                .chain(self.twist.iter())
                .all(|v| v.is_finite()))
            {
                return Err(PlantError::Diverged {
                    time_s: self.time_s,
                });
            }
            self.terms =
                task_space_terms(&self.platform, &self.pose, &self.twist).map_err(|reason| {
                    PlantError::Kinematics {
                        time_s: self.time_s,
                        reason,
                    }
                })?;
        }
        self.accel = self.acceleration(&self.terms)?;
        Ok(())
    }

    fn state(&self) -> PlantState {
        let cfg = &self.terms.configuration;
        PlantState {
            time_s: self.time_s,
            q_m: cfg.q_m(),
            q_dot_m_per_s: self.terms.jacobian * self.twist,
            pose: self.pose,
            twist: self.twist,
            accel: self.accel,
        }
    }

    fn closure_gap_m(&self) -> f64 {
        0.0
    }

    fn kind(&self) -> PlantKind {
        PlantKind::Reduced
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::kinematics::{inverse_kinematics, jacobian};

    /// A step with the static forces held leaves the platform at rest to rounding (an equilibrium).
    #[test]
    fn static_forces_hold_the_home_pose_for_one_step() {
        let p = Platform::default_platform().expect("platform");
        let mut plant =
            ReducedPlant::new(&p, ReducedSettings::default(), &p.home(), &Vector6::zeros())
                .expect("plant");
        let f = sim_model::dynamics::static_forces(&p, &p.home()).expect("statics");
        plant.set_forces(&f).expect("finite");
        plant.step().expect("step");
        assert!(
            plant.state().accel.amax() < 1e-9,
            "{:?}",
            plant.state().accel
        );
        let cfg = inverse_kinematics(&p, &plant.state().pose).expect("pose");
        assert!((jacobian(&cfg) * plant.state().twist).amax() < 1e-12);
    }
}
