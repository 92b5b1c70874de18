//! The machine as built: how a real rig differs from the drawing its platform file describes, read
//! from a rig file (`assets/rigs/*.toml`), and the forces and chain errors that follow from it.
//!
//! A rig file names the platform it was built to and lists, per slider, its true moving mass and
//! force constant, its friction, cogging and cable chain, its drive chain's gain and offsets and its
//! encoder, and the geometric deviations of the chains. The plant moves the machine as built; a
//! controller keeps the drawing. Each kind of imperfection can be switched off on its own
//! ([`Imperfection`]), so that its share of an error can be measured.

mod description;
pub mod friction;
pub mod measurement;
mod per_slider;
pub mod slider;

pub use description::{BUILTIN_RIGS, RigFileError, RigPlatform, RigText};
pub use friction::{Friction, FrictionModel, FrictionState, UnstableStep};
pub use measurement::{Frame, MeasurementSources, Quantity};
pub use per_slider::PerSlider;
pub use slider::{Cable, Cogging, CommandChain, Harmonic, SliderAsBuilt, SliderLoad};

use serde::{Deserialize, Serialize};
use sim_model::{ChainDeviations, DescriptionError, Platform};

/// One kind of imperfection of the machine as built, switched on or off as a whole.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Imperfection {
    /// Each slider's true moving mass.
    MovingMass,
    /// Each motor's true force constant.
    ForceConstant,
    /// Friction of the sliders' bearings.
    Friction,
    /// Cogging of the ironcore motors.
    Cogging,
    /// The cable chains' force and drag.
    Cable,
    /// Gain and offset of each analogue command chain (DAC, drive input).
    CommandChain,
    /// Gain and bias of the feedforward path alone.
    FeedforwardPath,
    /// Each encoder's own resolution.
    Encoder,
    /// Deviations of rail origins and directions, platform joints and leg lengths.
    Geometry,
}

impl Imperfection {
    /// Every kind, in declaration order: the order [`Imperfection::parse`] tries them and its error
    /// lists them.
    pub const ALL: [Imperfection; 9] = [
        Imperfection::MovingMass,
        Imperfection::ForceConstant,
        Imperfection::Friction,
        Imperfection::Cogging,
        Imperfection::Cable,
        Imperfection::CommandChain,
        Imperfection::FeedforwardPath,
        Imperfection::Encoder,
        Imperfection::Geometry,
    ];

    /// The name used in experiments and on the command line (`moving_mass`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Imperfection::MovingMass => "moving_mass",
            Imperfection::ForceConstant => "force_constant",
            Imperfection::Friction => "friction",
            Imperfection::Cogging => "cogging",
            Imperfection::Cable => "cable",
            Imperfection::CommandChain => "command_chain",
            Imperfection::FeedforwardPath => "feedforward_path",
            Imperfection::Encoder => "encoder",
            Imperfection::Geometry => "geometry",
        }
    }

    /// Parses a name; the error lists the names.
    pub fn parse(s: &str) -> Result<Imperfection, UnknownImperfection> {
        Imperfection::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| UnknownImperfection {
                name: s.to_string(),
            })
    }
}

/// A name that is no [`Imperfection`]; the message lists the kinds.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[error("no imperfection `{name}`; the kinds are: {}", Imperfection::ALL.map(Imperfection::name).join(", "))]
pub struct UnknownImperfection {
    /// The name that was given.
    pub name: String,
}

/// A validated machine as built: everything in which it differs from its drawing.
#[derive(Clone, Debug, PartialEq)]
pub struct MachineAsBuilt {
    /// Where it came from, for messages and records (`assets/rigs/zhai2024.toml (built in)`).
    pub source: String,
    /// A line saying what machine this is.
    pub title: String,
    /// The drawing it was built to, if the file names one.
    pub platform: RigPlatform,
    /// Each slider as built, index 0 to 5 for sliders 1 to 6.
    pub sliders: [SliderAsBuilt; 6],
    /// Geometry and moving masses, applied to the platform ([`Platform::as_built`]).
    pub deviations: ChainDeviations,
    /// The calibration laboratory around the machine: its error sources and what it knows of them.
    pub measurement: MeasurementSources,
}

impl MachineAsBuilt {
    /// The machine exactly as drawn: no imperfection. Runs on it are today's ideal simulations.
    pub fn ideal() -> MachineAsBuilt {
        MachineAsBuilt {
            source: "ideal".into(),
            title: "the drawing, exactly".into(),
            platform: RigPlatform::Given,
            sliders: std::array::from_fn(|_| SliderAsBuilt::ideal()),
            deviations: ChainDeviations::none(),
            measurement: MeasurementSources::ideal(),
        }
    }

    /// Whether it differs from the drawing in nothing.
    pub fn is_ideal(&self) -> bool {
        self.sliders.iter().all(|s| *s == SliderAsBuilt::ideal()) && self.deviations.is_none()
    }

    /// The same machine with `kind` as drawn.
    pub fn without(&self, kind: Imperfection) -> MachineAsBuilt {
        let mut m = self.clone();
        let ideal = SliderAsBuilt::ideal();
        for s in &mut m.sliders {
            match kind {
                Imperfection::ForceConstant => s.force_constant_n_per_a = None,
                Imperfection::Friction => s.friction = ideal.friction,
                Imperfection::Cogging => s.cogging = ideal.cogging.clone(),
                Imperfection::Cable => s.cable = ideal.cable,
                Imperfection::CommandChain => {
                    s.chain.gain = 1.0;
                    s.chain.offset_v = 0.0;
                }
                Imperfection::FeedforwardPath => {
                    s.chain.feedforward_gain = 1.0;
                    s.chain.feedforward_offset_n = 0.0;
                }
                Imperfection::Encoder => s.chain.encoder_resolution_m = None,
                Imperfection::MovingMass | Imperfection::Geometry => {}
            }
        }
        match kind {
            Imperfection::MovingMass => m.deviations.slider_mass_kg = [None; 6],
            Imperfection::Geometry => {
                let masses = m.deviations.slider_mass_kg;
                m.deviations = ChainDeviations {
                    slider_mass_kg: masses,
                    ..ChainDeviations::none()
                };
            }
            _ => {}
        }
        m
    }

    /// The same machine with only `kinds` as built and everything else as drawn.
    pub fn only(&self, kinds: &[Imperfection]) -> MachineAsBuilt {
        Imperfection::ALL
            .into_iter()
            .filter(|k| !kinds.contains(k))
            .fold(self.clone(), |m, k| m.without(k))
    }

    /// The platform the plant moves: `drawing` (with its payload) as built.
    pub fn true_platform(&self, drawing: &Platform) -> Result<Platform, DescriptionError> {
        drawing.as_built(&self.deviations, &self.source)
    }
}
