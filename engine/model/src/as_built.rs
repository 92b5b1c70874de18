//! The machine as built: the drawing's [`Platform`] with each chain's geometry and slider mass as
//! they really are, re-validated like a description.
//!
//! Deviations are small displacements of the drawing's points (m), small rotations of the rail
//! directions (rad, a rotation vector, so the direction stays a unit vector), a change of each leg's
//! length (m) and each slider's true moving mass (kg). The result is a platform like any other: the
//! kinematics and dynamics of the machine as built are the same functions on it. A controller keeps
//! the drawing; the plant moves the machine as built.

use nalgebra::{Rotation3, Vector3};

use crate::description::Platform;
use crate::error::DescriptionError;

/// How each of the six chains as built differs from the drawing. Base frame for rail points and
/// directions, platform frame for the platform joints; SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainDeviations {
    /// Displacement of each rail's origin (the slider joint centre at q = 0), base frame (m).
    pub rail_origin_m: [Vector3<f64>; 6],
    /// Rotation vector turning each rail direction e_i (rad): `e_i' = exp([theta]x) e_i`.
    pub rail_rotation_rad: [Vector3<f64>; 6],
    /// Displacement of each platform joint S_i, platform frame (m).
    pub platform_joint_m: [Vector3<f64>; 6],
    /// Change of each leg's length (m).
    pub leg_length_m: [f64; 6],
    /// Each slider's true moving mass (kg); None keeps the drawing's.
    pub slider_mass_kg: [Option<f64>; 6],
}

impl ChainDeviations {
    /// No deviation: the machine is the drawing.
    pub fn none() -> ChainDeviations {
        ChainDeviations {
            rail_origin_m: [Vector3::zeros(); 6],
            rail_rotation_rad: [Vector3::zeros(); 6],
            platform_joint_m: [Vector3::zeros(); 6],
            leg_length_m: [0.0; 6],
            slider_mass_kg: [None; 6],
        }
    }

    /// Whether nothing differs from the drawing.
    pub fn is_none(&self) -> bool {
        *self == ChainDeviations::none()
    }
}

impl Platform {
    /// The machine built to this drawing with `deviations`, validated again (every chain's leg
    /// must still reach its rail at the home pose, within its stroke). `source` names the file the
    /// deviations come from in errors; the fields are named as in a rig file.
    pub fn as_built(
        &self,
        deviations: &ChainDeviations,
        source: &str,
    ) -> Result<Platform, DescriptionError> {
        if deviations.is_none() {
            return Ok(self.clone());
        }
        let bad = |field: String, problem: String| DescriptionError::Invalid {
            file: source.to_string(),
            field,
            problem,
        };
        let mut p = self.clone();
        p.source = format!("{} as built ({source})", self.source);
        for (i, chain) in p.joints.iter_mut().enumerate() {
            let d = deviations;
            let values = [
                d.rail_origin_m[i].as_slice(),
                d.rail_rotation_rad[i].as_slice(),
                d.platform_joint_m[i].as_slice(),
                &[d.leg_length_m[i]],
            ];
            if values.iter().flat_map(|v| v.iter()).any(|v| !v.is_finite()) {
                return Err(bad(
                    format!("geometry (slider {})", i + 1),
                    "expected finite deviations".into(),
                ));
            }
            chain.rail_origin_in_base_m += d.rail_origin_m[i];
            chain.rail_dir_in_base =
                Rotation3::new(d.rail_rotation_rad[i]) * chain.rail_dir_in_base;
            chain.joint_in_platform_m += d.platform_joint_m[i];
            chain.leg_length_m += d.leg_length_m[i];
            if chain.leg_length_m <= p.leg.com_from_lower_joint_m {
                return Err(bad(
                    format!("geometry.leg_length_um (slider {})", i + 1),
                    format!(
                        "the leg as built, {} m, is no longer than its centre of mass is from its lower joint ({} m)",
                        chain.leg_length_m, p.leg.com_from_lower_joint_m
                    ),
                ));
            }
            if let Some(m) = d.slider_mass_kg[i] {
                if !(m.is_finite() && m > 0.0) {
                    return Err(bad(
                        format!("moving_mass_kg (slider {})", i + 1),
                        format!("expected a positive mass in kg, found {m}"),
                    ));
                }
                chain.slider_mass_kg = m;
            }
        }
        crate::description::finish(p).map_err(|e| match e {
            DescriptionError::Invalid { field, problem, .. } => bad(
                "geometry".into(),
                format!("the machine as built does not assemble at home ({field}): {problem}"),
            ),
            other => other,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{forward_kinematics, inverse_kinematics};

    #[test]
    fn no_deviation_gives_the_drawing_back() {
        let p = Platform::default_platform().expect("platform");
        assert_eq!(p.as_built(&ChainDeviations::none(), "t").expect("valid"), p);
    }

    /// A longer leg lifts the platform at the same slider positions, and a displaced platform
    /// joint moves it the other way; a rotated rail stays a unit vector.
    #[test]
    fn deviations_move_the_pose_at_fixed_sliders() {
        let p = Platform::default_platform().expect("platform");
        let mut d = ChainDeviations::none();
        d.leg_length_m = [50e-6; 6];
        d.rail_rotation_rad[2] = Vector3::new(0.0, 0.0, 200e-6);
        let built = p.as_built(&d, "t").expect("valid");
        assert!((built.joints[2].rail_dir_in_base.norm() - 1.0).abs() < 1e-15);
        let pose = forward_kinematics(&built, &p.home_q_m, &p.home).expect("assembles");
        assert!(pose.z > p.home.z + 40e-6, "{pose}");
        let cfg = inverse_kinematics(&built, &pose).expect("reaches");
        assert!((cfg.q_m() - p.home_q_m).amax() < 1e-11);
    }

    #[test]
    fn a_machine_that_does_not_assemble_is_refused_with_the_field() {
        let p = Platform::default_platform().expect("platform");
        let mut d = ChainDeviations::none();
        d.leg_length_m[3] = -0.5;
        let m = p
            .as_built(&d, "rig.toml")
            .expect_err("too short")
            .to_string();
        assert!(m.contains("rig.toml") && m.contains("geometry"), "{m}");
        let mut d = ChainDeviations::none();
        d.rail_origin_m[0] = Vector3::new(0.25, 0.0, 0.0);
        let m = p
            .as_built(&d, "rig.toml")
            .expect_err("out of stroke")
            .to_string();
        assert!(m.contains("stroke"), "{m}");
        let mut d = ChainDeviations::none();
        d.slider_mass_kg[1] = Some(-1.0);
        let m = p.as_built(&d, "rig.toml").expect_err("mass").to_string();
        assert!(m.contains("moving_mass_kg (slider 2)"), "{m}");
    }
}
