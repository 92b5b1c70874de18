//! Friction of a slider on its rail: Coulomb, viscous and Stribeck as Simscape's Translational
//! Friction block defines them, or the LuGre model where presliding matters.
//!
//! Stribeck (Simscape): F = sqrt(2e) (F_brk - F_C) exp(-(v/v_St)^2) v/v_St + F_C tanh(v/v_Coul) + f v,
//! v_St = v_brk sqrt(2), v_Coul = v_brk / 10. A smooth function of v: near rest it acts as a steep
//! viscous term, so there is no true sticking, only creep at the rate the slope allows.
//!
//! LuGre (Canudas de Wit et al., 1995): bristles of stiffness sigma0 deflect by z,
//! z_dot = v - sigma0 |v| z / g(v), g(v) = F_C + (F_brk - F_C) exp(-(v/v_brk)^2),
//! F = sigma0 z + sigma1 z_dot + f v. It sticks: at rest the bristles hold any force below F_brk.
//!
//! Both are evaluated once per servo period at the velocity the period starts with and held over it
//! (the plants hold every force for a period). That explicit step is stable while the friction's
//! slope at rest times the period stays below the slider's mass ([`Friction::check_step`]).

use serde::{Deserialize, Serialize};

/// Which friction model a slider has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FrictionModel {
    /// Coulomb, viscous and the Stribeck hump, a function of velocity (Simscape).
    #[default]
    Stribeck,
    /// LuGre: a bristle state that sticks below the breakaway force.
    Lugre,
}

/// One slider's friction parameters (N, m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Friction {
    /// Which model the parameters feed (`sliders.friction.model`, one for all six sliders; Stribeck
    /// by default).
    pub model: FrictionModel,
    /// Coulomb level F_C (N).
    pub coulomb_n: f64,
    /// Breakaway force F_brk >= F_C (N); equal to F_C: no Stribeck hump.
    pub breakaway_n: f64,
    /// Breakaway velocity v_brk (m/s): where the Stribeck hump peaks (Simscape's meaning).
    pub breakaway_velocity_m_per_s: f64,
    /// Viscous coefficient f (N s/m).
    pub viscous_n_s_per_m: f64,
    /// LuGre bristle stiffness sigma0 (N/m).
    pub lugre_stiffness_n_per_m: f64,
    /// LuGre bristle damping sigma1 (N s/m).
    pub lugre_damping_n_s_per_m: f64,
}

impl Friction {
    /// No friction at all (air bearings, the ideal rig).
    pub fn none() -> Friction {
        Friction {
            model: FrictionModel::Stribeck,
            coulomb_n: 0.0,
            breakaway_n: 0.0,
            breakaway_velocity_m_per_s: 1e-3,
            viscous_n_s_per_m: 0.0,
            lugre_stiffness_n_per_m: 1e5,
            lugre_damping_n_s_per_m: 300.0,
        }
    }

    /// Whether it exerts no force at any velocity.
    pub fn is_none(&self) -> bool {
        self.coulomb_n == 0.0 && self.breakaway_n == 0.0 && self.viscous_n_s_per_m == 0.0
    }

    /// The steepest slope dF/dv of the model (N s/m): at rest for Stribeck; sigma1 + f for LuGre
    /// (its bristle damping acts at every speed near rest).
    pub fn slope_at_rest_n_s_per_m(&self) -> f64 {
        match self.model {
            FrictionModel::Stribeck => {
                let v_st = self.breakaway_velocity_m_per_s * std::f64::consts::SQRT_2;
                let v_coul = self.breakaway_velocity_m_per_s / 10.0;
                (2.0 * std::f64::consts::E).sqrt() * (self.breakaway_n - self.coulomb_n) / v_st
                    + self.coulomb_n / v_coul
                    + self.viscous_n_s_per_m
            }
            FrictionModel::Lugre => self.lugre_damping_n_s_per_m + self.viscous_n_s_per_m,
        }
    }

    /// Checks that the explicit step of `dt_s` on a slider of `mass_kg` is stable and does not
    /// overshoot: slope x dt / mass below 1 (and for LuGre the bristle spring's sigma0 dt^2 / m too).
    pub fn check_step(&self, mass_kg: f64, dt_s: f64) -> Result<(), UnstableStep> {
        self.check_step_with(0.0, mass_kg, dt_s)
    }

    /// [`Friction::check_step`] with `drag_slope_n_s_per_m` added: the slope at rest of a cable
    /// chain's drag, a Coulomb level smoothed as this friction's Stribeck curve is (drag over
    /// v_brk / 10), whichever model the bearing's friction itself follows.
    pub fn check_step_with(
        &self,
        drag_slope_n_s_per_m: f64,
        mass_kg: f64,
        dt_s: f64,
    ) -> Result<(), UnstableStep> {
        if self.is_none() && drag_slope_n_s_per_m == 0.0 {
            return Ok(());
        }
        let own = if self.is_none() {
            0.0
        } else {
            self.slope_at_rest_n_s_per_m()
        };
        let slope = own + drag_slope_n_s_per_m;
        if slope * dt_s >= mass_kg {
            // What lowers the slope: LuGre's is its bristle damping and viscous term; the Stribeck
            // curve's and the cable drag's smoothing is set by the breakaway velocity.
            let advice = match (self.model, drag_slope_n_s_per_m > 0.0) {
                (FrictionModel::Stribeck, _) => {
                    "raise breakaway_velocity_m_per_s or lower the forces"
                }
                (FrictionModel::Lugre, false) => {
                    "lower lugre_damping_n_s_per_m or viscous_n_s_per_m"
                }
                (FrictionModel::Lugre, true) => {
                    "lower lugre_damping_n_s_per_m or viscous_n_s_per_m, or the cable drag, or raise \
                     breakaway_velocity_m_per_s (it smooths the cable drag)"
                }
            };
            return Err(UnstableStep::Slope {
                slope_n_s_per_m: slope,
                cable_n_s_per_m: drag_slope_n_s_per_m,
                dt_s,
                mass_kg,
                advice,
            });
        }
        if self.model == FrictionModel::Lugre
            && !self.is_none()
            && self.lugre_stiffness_n_per_m * dt_s * dt_s >= mass_kg
        {
            return Err(UnstableStep::BristleStiffness {
                stiffness_n_per_m: self.lugre_stiffness_n_per_m,
                dt_s,
                mass_kg,
            });
        }
        Ok(())
    }

    /// Checks the parameters: every force and coefficient zero or positive, the breakaway at least
    /// the Coulomb level, velocities and LuGre coefficients positive. Errors name the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (field, v) in [
            ("coulomb_n", self.coulomb_n),
            ("breakaway_n", self.breakaway_n),
            ("viscous_n_s_per_m", self.viscous_n_s_per_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((
                    field.into(),
                    format!("expected zero or a positive number, found {v}"),
                ));
            }
        }
        for (field, v) in [
            (
                "breakaway_velocity_m_per_s",
                self.breakaway_velocity_m_per_s,
            ),
            ("lugre_stiffness_n_per_m", self.lugre_stiffness_n_per_m),
            ("lugre_damping_n_s_per_m", self.lugre_damping_n_s_per_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((
                    field.into(),
                    format!("expected a positive number, found {v}"),
                ));
            }
        }
        if self.breakaway_n < self.coulomb_n {
            return Err((
                "breakaway_n".into(),
                format!(
                    "expected at least the Coulomb level {} N, found {} N",
                    self.coulomb_n, self.breakaway_n
                ),
            ));
        }
        Ok(())
    }
}

/// A slider's friction with its state (the LuGre bristles).
#[derive(Clone, Debug)]
pub struct FrictionState {
    params: Friction,
    /// Bristle deflection z (m).
    bristle_m: f64,
}

impl FrictionState {
    /// The friction `params` at rest: no bristle deflection.
    pub fn new(params: Friction) -> FrictionState {
        FrictionState {
            params,
            bristle_m: 0.0,
        }
    }

    /// The friction force on the slider over the next period (N, along +e, so it opposes v), and the
    /// bristle state advanced over the period at velocity `v_m_per_s`.
    pub fn force_n(&mut self, v_m_per_s: f64, dt_s: f64) -> f64 {
        let f = &self.params;
        if f.is_none() {
            return 0.0;
        }
        match f.model {
            FrictionModel::Stribeck => -stribeck_n(f, v_m_per_s),
            FrictionModel::Lugre => {
                let g = f.coulomb_n
                    + (f.breakaway_n - f.coulomb_n)
                        * (-(v_m_per_s / f.breakaway_velocity_m_per_s).powi(2)).exp();
                let sigma0 = f.lugre_stiffness_n_per_m;
                let z = self.bristle_m;
                // With g = 0 (no Coulomb level) the bristles carry nothing: only viscous friction.
                let (z_dot, next) = if g > 0.0 {
                    let rate = sigma0 * v_m_per_s.abs() / g;
                    let z_ss = v_m_per_s.signum() * g / sigma0;
                    let next = if rate > 0.0 {
                        // Exact over the period at constant v: z relaxes to z_ss at `rate`.
                        z_ss + (z - z_ss) * (-rate * dt_s).exp()
                    } else {
                        z
                    };
                    (v_m_per_s - rate * z, next)
                } else {
                    (0.0, 0.0)
                };
                self.bristle_m = next;
                -(sigma0 * z + f.lugre_damping_n_s_per_m * z_dot + f.viscous_n_s_per_m * v_m_per_s)
            }
        }
    }

    /// Back to rest: no bristle deflection.
    pub fn reset(&mut self) {
        self.bristle_m = 0.0;
    }
}

/// The Stribeck curve's magnitude with the sign of v (N): Simscape's Translational Friction.
pub fn stribeck_n(f: &Friction, v_m_per_s: f64) -> f64 {
    let v_st = f.breakaway_velocity_m_per_s * std::f64::consts::SQRT_2;
    let v_coul = f.breakaway_velocity_m_per_s / 10.0;
    let hump = if f.breakaway_n > f.coulomb_n {
        let x = v_m_per_s / v_st;
        (2.0 * std::f64::consts::E).sqrt() * (f.breakaway_n - f.coulomb_n) * (-x * x).exp() * x
    } else {
        0.0
    };
    hump + f.coulomb_n * (v_m_per_s / v_coul).tanh() + f.viscous_n_s_per_m * v_m_per_s
}

/// A servo-period step the explicit friction (and cable drag) model cannot take on a slider.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum UnstableStep {
    /// The slope of the force at rest is too steep: the step would overshoot.
    #[error(
        "its slope at rest, {slope_n_s_per_m:.0} N s/m{}, is too steep for a {:.3} ms step on a {mass_kg} kg slider (it must stay below mass / period = {:.0} N s/m): {advice}",
        cable_share(*.cable_n_s_per_m),
        .dt_s * 1e3,
        .mass_kg / .dt_s
    )]
    Slope {
        /// The slope at rest dF/dv of the friction and the cable drag together (N s/m).
        slope_n_s_per_m: f64,
        /// The cable drag's part of the slope (N s/m).
        cable_n_s_per_m: f64,
        /// The servo period (s).
        dt_s: f64,
        /// The slider's moving mass (kg).
        mass_kg: f64,
        /// What lowers it.
        advice: &'static str,
    },
    /// LuGre's bristle spring is too stiff for the step.
    #[error(
        "its bristle stiffness {stiffness_n_per_m} N/m is too stiff for a {:.3} ms step on a {mass_kg} kg slider (below {:.0} N/m)",
        .dt_s * 1e3,
        .mass_kg / (.dt_s * .dt_s)
    )]
    BristleStiffness {
        /// The LuGre bristle stiffness sigma0 (N/m).
        stiffness_n_per_m: f64,
        /// The servo period (s).
        dt_s: f64,
        /// The slider's moving mass (kg).
        mass_kg: f64,
    },
}

fn cable_share(cable_n_s_per_m: f64) -> String {
    if cable_n_s_per_m > 0.0 {
        format!(" ({cable_n_s_per_m:.0} N s/m of it the cable drag's)")
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stribeck(coulomb: f64, breakaway: f64, v_brk: f64, viscous: f64) -> Friction {
        Friction {
            coulomb_n: coulomb,
            breakaway_n: breakaway,
            breakaway_velocity_m_per_s: v_brk,
            viscous_n_s_per_m: viscous,
            ..Friction::none()
        }
    }

    /// Simscape's curve: odd in v, the Coulomb level plus f v far above v_brk, and its peak, the
    /// breakaway force, near v_brk (the hump's maximum is F_brk - F_C at v_St / sqrt(2) = v_brk,
    /// where tanh(10) = 1 - 4e-9 has reached F_C).
    #[test]
    fn stribeck_curve_has_its_coulomb_level_and_breakaway_peak() {
        let f = stribeck(2.0, 3.0, 1e-3, 10.0);
        for v in [1e-4, 1e-3, 0.1] {
            assert_eq!(stribeck_n(&f, -v), -stribeck_n(&f, v));
        }
        let far = stribeck_n(&f, 0.5);
        assert!((far - (2.0 + 10.0 * 0.5)).abs() < 1e-9, "{far}");
        let peak = (1..2000)
            .map(|k| stribeck_n(&f, k as f64 * 1e-6) - 10.0 * k as f64 * 1e-6)
            .fold(0.0, f64::max);
        assert!((peak - 3.0).abs() < 1e-3, "peak {peak} N");
    }

    /// LuGre at rest holds a force below the breakaway with a bristle deflection F / sigma0; in
    /// steady sliding its force is g(v) + f v, the Stribeck-like curve of the model.
    #[test]
    fn lugre_sticks_below_breakaway_and_slides_on_its_curve() {
        let f = Friction {
            model: FrictionModel::Lugre,
            lugre_stiffness_n_per_m: 1e5,
            lugre_damping_n_s_per_m: 300.0,
            ..stribeck(1.0, 1.5, 2e-3, 5.0)
        };
        let mut s = FrictionState::new(f);
        let dt = 0.4e-3;
        for _ in 0..20_000 {
            s.force_n(0.05, dt);
        }
        let sliding = s.force_n(0.05, dt);
        let g = 1.0 + 0.5 * (-(0.05f64 / 2e-3).powi(2)).exp();
        assert!((sliding + g + 5.0 * 0.05).abs() < 1e-9, "{sliding}");
        // Stopped: z stays, so the force at rest is sigma0 z = g(0.05): held.
        let held = s.force_n(0.0, dt);
        assert!((held + g).abs() < 1e-9, "{held}");
        assert!(f.check_step(3.0, dt).is_ok());
    }

    #[test]
    fn a_step_too_coarse_for_the_friction_is_refused_with_the_numbers() {
        let f = stribeck(5.0, 5.0, 1e-3, 0.0);
        // Slope F_C / (v_brk / 10) = 50,000 N s/m against 3 kg / 0.4 ms = 7,500.
        let e = f.check_step(3.0, 0.4e-3).expect_err("too steep");
        assert!(matches!(e, UnstableStep::Slope { .. }), "{e:?}");
        let m = e.to_string();
        assert!(m.contains("50000 N s/m") && m.contains("7500"), "{m}");
        assert!(stribeck(5.0, 4.0, 1e-3, 0.0).validate().is_err());
        assert!(stribeck(-1.0, 0.0, 1e-3, 0.0).validate().is_err());
        assert!(Friction::none().check_step(0.1, 1.0).is_ok());
    }
}
