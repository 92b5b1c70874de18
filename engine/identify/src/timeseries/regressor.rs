//! The regressor Y(q, q_dot, q_ddot) of tau = Y theta, built from the model's own inverse dynamics.
//!
//! The virtual-work inverse dynamics (sim_model::dynamics::inverse_dynamics_at) is linear in each
//! body's standard parameters, so each column is the inverse dynamics of a platform whose bodies
//! are all zero but one unit parameter ([`Platform::inertial_basis`], the one platform constructor
//! that does not validate, so such bodies are possible):
//! - platform mass: m = 1, c = 0, I = 0;
//! - first moment m c_k: m = 1, c = e_k, and the inertia about the centre of mass chosen as
//!   -(|c|^2 1 - c c^T) so that the inertia about the origin is zero; minus the mass column. The
//!   terms quadratic in c cancel exactly (the wrench about the origin is linear in m, m c, I_O);
//! - inertia entry I_rc about the origin: m = 0, c = 0, I = the symmetric unit matrix of (r, c);
//! - legs: m_L = 1 with d = 0; then d = +1 and d = -1: the inverse dynamics is a quadratic
//!   A + B d + C d^2 in d at fixed m_L, so B = (f(1) - f(-1)) / 2 is the m_L d column and
//!   C = (f(1) + f(-1)) / 2 - A the m_L d^2 column; I_t = 1 alone;
//! - slider masses: every slider mass 1 at once (each acts on its own slider only).
//!
//! Fifteen evaluations per sample. The rest of tau is per slider and written directly: Coulomb
//! tanh(v / (v_brk / 10)) (the rig's smoothing), viscous v, cable -1 and -(q - q_home), cogging
//! -sin and -cos of 2 pi n q / p (the rig's forces act along +e, the motor supplies the rest).
//!
//! Three columns are combinations of others for every motion, which the regrouping finds and
//! reports (params.rs says which): the leg mass (d = 0) gives f_leg = m (e q_ddot - g) on the
//! slider alone, the slider masses' columns summed; the I_t column differs from the m_L d^2 one
//! only by a force along the leg at its upper joint with its reaction on the slider, which J^-T
//! maps to exactly the slider's own share, so the difference vanishes; and m_L d^2 + I_t acts as
//! point masses at the legs' ends and a share of m_L d.

use nalgebra::{Matrix3, Vector3, Vector6};
use sim_model::description::Leg;
use sim_model::dynamics::inverse_dynamics_at;
use sim_model::kinematics::{
    Configuration, bias_acceleration, forward_kinematics, inverse_kinematics, jacobian,
};
use sim_model::{InertialBasis, Platform};
use sim_model::{KinematicsError, MassProperties};
use sim_plant::MachineAsBuilt;
use std::f64::consts::PI;

use super::params::{INERTIA_ENTRIES, Kind, Parameter, cogging_orders};

/// The mechanical columns at one instant: each a 6-vector of slider forces (N per unit parameter).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MechanicalColumns {
    /// m, m c_x, m c_y, m c_z, I_xx, I_yy, I_zz, I_xy, I_xz, I_yz.
    pub platform: [Vector6<f64>; 10],
    /// m_L, m_L d, m_L d^2, I_t.
    pub legs: [Vector6<f64>; 4],
    /// Slider i's mass column is this value on slider i alone.
    pub sliders: Vector6<f64>,
}

/// Per-slider constants of the load columns.
#[derive(Clone, Debug, PartialEq)]
pub struct SliderConstants {
    /// v_brk / 10 (m/s): the Coulomb level's smoothing.
    pub coulomb_velocity_m_per_s: f64,
    /// The Stribeck hump's v_St = v_brk sqrt 2 (m/s).
    pub stribeck_velocity_m_per_s: f64,
    /// The slider's position at the drawing's home pose (m), where the cable force is f0.
    pub home_q_m: f64,
    /// The magnet pole pitch of the cogging force (m), from the known rig.
    pub pitch_m: f64,
}

/// Builds regressor rows for one machine (the known rig's geometry) and one parameter list.
pub struct Regressor {
    /// The machine as built with its known geometry: kinematics are computed on it.
    pub platform: Platform,
    /// The evaluation platforms, in the order of [`MechanicalColumns`]' construction.
    variants: Vec<Platform>,
    /// Each slider's load-column constants, indexed 0 to 5.
    pub sliders: Vec<SliderConstants>,
    /// The cogging harmonic orders the known rig declares, ascending.
    pub orders: Vec<u32>,
}

/// The kinematics of one instant: joint space in, task space out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instant {
    /// The mechanism at the pose from forward kinematics.
    pub cfg: Configuration,
    /// The twist [v; omega], base frame, from q_dot = J X_dot.
    pub twist: Vector6<f64>,
    /// Its derivative [a; omega_dot], base frame, from q_ddot = J X_ddot + J_dot X_dot.
    pub accel: Vector6<f64>,
}

/// `p`'s geometry with only the given inertial parameters (a basis vector of the columns):
/// the plate-and-payload body `top`, the legs' mass, centre-of-mass distance and transverse
/// inertia, and each slider's mass; no viscous friction (a load column of its own).
fn basis(p: &Platform, top: MassProperties, leg: [f64; 3], slider_mass_kg: f64) -> Platform {
    let [mass_kg, com_from_lower_joint_m, inertia_transverse_kg_m2] = leg;
    p.inertial_basis(&InertialBasis {
        top,
        leg: Leg {
            mass_kg,
            com_from_lower_joint_m,
            inertia_transverse_kg_m2,
            inertia_axial_kg_m2: p.leg().inertia_axial_kg_m2,
        },
        slider_mass_kg: [slider_mass_kg; 6],
        slider_viscous_n_s_per_m: 0.0,
    })
}

impl Regressor {
    /// The regressor of `known` built to `drawing`.
    pub fn new(
        drawing: &Platform,
        known: &MachineAsBuilt,
    ) -> Result<Regressor, sim_model::DescriptionError> {
        let platform = known.true_platform(drawing)?;
        let massless = || MassProperties::principal(0.0, Vector3::zeros(), Vector3::zeros());
        let mut variants = Vec::new();
        let top = |m: f64, c: Vector3<f64>, i: Matrix3<f64>| {
            let body = MassProperties {
                mass_kg: m,
                com_in_body_m: c,
                inertia_about_com_kg_m2: i,
            };
            basis(&platform, body, [0.0; 3], 0.0)
        };
        variants.push(top(1.0, Vector3::zeros(), Matrix3::zeros()));
        for k in 0..3 {
            let c = Vector3::ith(k, 1.0);
            variants.push(top(
                1.0,
                c,
                -(Matrix3::identity() * c.dot(&c) - c * c.transpose()),
            ));
        }
        for (r, c) in INERTIA_ENTRIES {
            let mut i = Matrix3::zeros();
            i[(r, c)] = 1.0;
            i[(c, r)] = 1.0;
            variants.push(top(0.0, Vector3::zeros(), i));
        }
        let leg = |m: f64, d: f64, it: f64| basis(&platform, massless(), [m, d, it], 0.0);
        variants.push(leg(1.0, 0.0, 0.0));
        variants.push(leg(1.0, 1.0, 0.0));
        variants.push(leg(1.0, -1.0, 0.0));
        variants.push(leg(0.0, 0.0, 1.0));
        variants.push(basis(&platform, massless(), [0.0; 3], 1.0));
        let constants = (0..6)
            .map(|i| {
                let s = &known.sliders[i];
                let v_brk = s.friction.breakaway_velocity_m_per_s;
                SliderConstants {
                    coulomb_velocity_m_per_s: v_brk / 10.0,
                    stribeck_velocity_m_per_s: v_brk * std::f64::consts::SQRT_2,
                    home_q_m: drawing.home_q_m()[i],
                    pitch_m: s.cogging.pitch_m,
                }
            })
            .collect();
        Ok(Regressor {
            platform,
            variants,
            sliders: constants,
            orders: cogging_orders(known),
        })
    }

    /// The task-space motion at slider positions, speeds and accelerations (forward kinematics
    /// from `start`, then J and J_dot X_dot).
    pub fn instant(
        &self,
        q: &Vector6<f64>,
        qd: &Vector6<f64>,
        qdd: &Vector6<f64>,
        start: &Vector6<f64>,
    ) -> Result<Instant, KinematicsError> {
        let p = &self.platform;
        let pose = forward_kinematics(p, q, start)?;
        let cfg = inverse_kinematics(p, &pose)?;
        let lu = jacobian(&cfg).lu();
        let singular = || KinematicsError::Singular {
            leg: 0,
            min_leg_rail_cos: 0.0,
        };
        let twist = lu.solve(qd).ok_or_else(singular)?;
        let bias = bias_acceleration(p, &cfg, &twist);
        let accel = lu.solve(&(qdd - bias)).ok_or_else(singular)?;
        Ok(Instant { cfg, twist, accel })
    }

    /// The mechanical columns at an instant.
    pub fn mechanical(&self, at: &Instant) -> Result<MechanicalColumns, KinematicsError> {
        let id = |k: usize| inverse_dynamics_at(&self.variants[k], &at.cfg, &at.twist, &at.accel);
        let mass = id(0)?;
        let mut platform = [Vector6::zeros(); 10];
        platform[0] = mass;
        for k in 0..3 {
            platform[1 + k] = id(1 + k)? - mass;
        }
        for k in 0..6 {
            platform[4 + k] = id(4 + k)?;
        }
        let (a, plus, minus, it) = (id(10)?, id(11)?, id(12)?, id(13)?);
        let legs = [a, (plus - minus) * 0.5, (plus + minus) * 0.5 - a, it];
        Ok(MechanicalColumns {
            platform,
            legs,
            sliders: id(14)?,
        })
    }

    /// Slider i's load column for `kind` at position q and velocity v (N per unit parameter), or
    /// None for a parameter that is not a slider load.
    pub fn load(&self, i: usize, kind: Kind, q: f64, v: f64) -> Option<f64> {
        let c = &self.sliders[i];
        let phase = |n: u32| 2.0 * PI * f64::from(n) * q / c.pitch_m;
        Some(match kind {
            Kind::Coulomb => (v / c.coulomb_velocity_m_per_s).tanh(),
            Kind::Viscous => v,
            Kind::CableForce => -1.0,
            Kind::CableStiffness => -(q - c.home_q_m),
            Kind::CoggingSin(n) => -phase(n).sin(),
            Kind::CoggingCos(n) => -phase(n).cos(),
            _ => return None,
        })
    }

    /// The Stribeck hump's shape at v: sqrt(2e) exp(-(v/v_St)^2) v / v_St, times F_brk - F_C its force.
    pub fn stribeck_shape(&self, i: usize, v: f64) -> f64 {
        let x = v / self.sliders[i].stribeck_velocity_m_per_s;
        (2.0 * std::f64::consts::E).sqrt() * (-x * x).exp() * x
    }
}

impl Regressor {
    /// Every parameter's column at an instant, slider positions `q` and velocities `v`: Y with
    /// one 6-vector per parameter, so that tau = sum_j Y_j theta_j (loads acting continuously).
    pub fn columns(
        &self,
        params: &[Parameter],
        at: &Instant,
        q: &Vector6<f64>,
        v: &Vector6<f64>,
    ) -> Result<Vec<Vector6<f64>>, KinematicsError> {
        let m = self.mechanical(at)?;
        Ok(params
            .iter()
            .map(|p| {
                let mut c = Vector6::zeros();
                for i in column_rows(p) {
                    c[i] = mechanical_value(&m, p, i)
                        .or_else(|| self.load(i, p.kind, q[i], v[i]))
                        .unwrap_or(0.0);
                }
                c
            })
            .collect())
    }
}

/// Where parameter `p`'s column is nonzero: all six sliders, or one.
pub fn column_rows(p: &Parameter) -> std::ops::Range<usize> {
    match p.slider {
        Some(i) => i..i + 1,
        None => 0..6,
    }
}

/// The six-slider column of a mechanical parameter, or the slider mass's value on its slider.
pub fn mechanical_value(m: &MechanicalColumns, p: &Parameter, row: usize) -> Option<f64> {
    let k = match p.kind {
        Kind::SliderMass => return Some(m.sliders[row]),
        Kind::PlatformMass => return Some(m.platform[0][row]),
        Kind::PlatformMoment(k) => 1 + k,
        Kind::PlatformInertia(r, c) => 4 + INERTIA_ENTRIES.iter().position(|e| *e == (r, c))?,
        Kind::LegMass => return Some(m.legs[0][row]),
        Kind::LegMoment => return Some(m.legs[1][row]),
        Kind::LegSecondMoment => return Some(m.legs[2][row]),
        Kind::LegTransverseInertia => return Some(m.legs[3][row]),
        _ => return None,
    };
    Some(m.platform[k][row])
}
