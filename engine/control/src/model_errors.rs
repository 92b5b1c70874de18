//! The controller's own model of the platform: the true description with its masses wrong, as a real
//! identified model is. Relative errors: +0.1 means the model believes a body 10 % heavier.

use sim_model::{MassProperties, Platform};

/// Relative mass errors of the controller's model, per kind of body. Inertia tensors scale with their
/// mass (same shape, other density); centres of mass stay.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ModelErrors {
    /// The plate (the moving platform without payload).
    pub plate: f64,
    /// The payload (the accelerometer and its fixture).
    pub payload: f64,
    /// Each leg.
    pub leg: f64,
    /// Each slider.
    pub slider: f64,
}

impl ModelErrors {
    /// The same relative error on every body.
    pub fn uniform(error: f64) -> ModelErrors {
        ModelErrors {
            plate: error,
            payload: error,
            leg: error,
            slider: error,
        }
    }

    /// `true` model with these errors applied. A factor 1 + error must stay positive.
    pub fn apply(&self, truth: &Platform) -> Result<Platform, String> {
        for (name, e) in [
            ("plate", self.plate),
            ("payload", self.payload),
            ("leg", self.leg),
            ("slider", self.slider),
        ] {
            if !(e.is_finite() && e > -1.0) {
                return Err(format!(
                    "{name} mass error: expected a relative error above -1 (e.g. -0.2 for 20 % light), found {e}"
                ));
            }
        }
        let scale = |m: &MassProperties, e: f64| MassProperties {
            mass_kg: m.mass_kg * (1.0 + e),
            com_in_body_m: m.com_in_body_m,
            inertia_about_com_kg_m2: m.inertia_about_com_kg_m2 * (1.0 + e),
        };
        let mut p = truth.clone();
        p.plate = scale(&truth.plate, self.plate);
        p.payload = scale(&truth.payload, self.payload);
        p.top = p.plate.combined(&p.payload);
        p.leg.mass_kg *= 1.0 + self.leg;
        p.leg.inertia_transverse_kg_m2 *= 1.0 + self.leg;
        for chain in &mut p.joints {
            chain.slider_mass_kg *= 1.0 + self.slider;
        }
        p.slider_inertia_kg_m2 *= 1.0 + self.slider;
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::dynamics::static_forces;

    /// A uniform mass error scales every static force by the same factor (statics are linear in the
    /// masses); no error gives the true platform back.
    #[test]
    fn uniform_error_scales_the_statics() {
        let p = Platform::default_platform().expect("platform");
        assert_eq!(ModelErrors::default().apply(&p).expect("valid"), p);
        let heavy = ModelErrors::uniform(0.2).apply(&p).expect("valid");
        let f0 = static_forces(&p, &p.home).expect("statics");
        let f1 = static_forces(&heavy, &p.home).expect("statics");
        assert!((f1 - f0 * 1.2).amax() < 1e-12 * f0.amax().max(1.0));
        assert!(ModelErrors::uniform(-1.0).apply(&p).is_err());
    }
}
