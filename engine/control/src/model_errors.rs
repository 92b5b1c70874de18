//! The controller's own model of the platform: the true description with its masses wrong, as a real
//! identified model is. Relative errors: +0.1 means the model believes a body 10 % heavier.

use sim_model::{MassScales, Platform};

/// The kinds of body a model's mass error applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Body {
    /// The moving platform's plate, without payload.
    Plate,
    /// The payload mounted on the plate.
    Payload,
    /// The six legs, one error for all.
    Leg,
    /// The six sliders on their rails, one error for all.
    Slider,
}

impl Body {
    /// The body's name in messages: `plate`, `payload`, `leg` or `slider`.
    pub fn name(self) -> &'static str {
        match self {
            Body::Plate => "plate",
            Body::Payload => "payload",
            Body::Leg => "leg",
            Body::Slider => "slider",
        }
    }
}

/// Why a model with these mass errors cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModelErrorsError {
    /// A relative error of -1 or below (a mass that is not positive), or not finite.
    #[error(
        "{} mass error: expected a relative error above -1 (e.g. -0.2 for 20 % light), found {found}",
        body.name()
    )]
    Factor {
        /// The body whose error is out of range.
        body: Body,
        /// The relative error given.
        found: f64,
    },
    /// The model the errors give fails the platform's own checks (the platform's
    /// [`Platform::with_mass_scales`]), e.g. drives that could not hold the body it believes in.
    #[error("the model with these mass errors is refused: {0}")]
    Platform(#[from] sim_model::DescriptionError),
}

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

    /// Whether `error` is a relative mass error a model can have: finite and above -1 (a
    /// factor 1 + error that stays positive).
    pub fn is_valid(error: f64) -> bool {
        error.is_finite() && error > -1.0
    }

    /// The model `truth` with these errors applied. A factor 1 + error must stay positive; the error
    /// names the first body whose error does not.
    pub fn apply(&self, truth: &Platform) -> Result<Platform, ModelErrorsError> {
        for (body, e) in [
            (Body::Plate, self.plate),
            (Body::Payload, self.payload),
            (Body::Leg, self.leg),
            (Body::Slider, self.slider),
        ] {
            if !ModelErrors::is_valid(e) {
                return Err(ModelErrorsError::Factor { body, found: e });
            }
        }
        Ok(truth.with_mass_scales(&MassScales {
            plate: 1.0 + self.plate,
            payload: 1.0 + self.payload,
            leg: 1.0 + self.leg,
            slider: 1.0 + self.slider,
        })?)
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
        let f0 = static_forces(&p, &p.home()).expect("statics");
        let f1 = static_forces(&heavy, &p.home()).expect("statics");
        assert!((f1 - f0 * 1.2).amax() < 1e-12 * f0.amax().max(1.0));
        assert!(ModelErrors::uniform(-1.0).apply(&p).is_err());
        let light_payload = ModelErrors {
            payload: -1.5,
            ..ModelErrors::default()
        };
        let e = light_payload.apply(&p).expect_err("a negative mass");
        assert!(
            matches!(
                e,
                ModelErrorsError::Factor {
                    body: Body::Payload,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().starts_with("payload mass error"), "{e}");
        // A valid factor whose model fails the platform's own checks: a plate believed 100
        // times heavier than it is, which no drive could hold.
        let e = ModelErrors {
            plate: 99.0,
            ..ModelErrors::default()
        }
        .apply(&p)
        .expect_err("too heavy to hold");
        assert!(matches!(e, ModelErrorsError::Platform(_)), "{e:?}");
        assert!(e.to_string().contains("cannot hold the platform"), "{e}");
    }
}
