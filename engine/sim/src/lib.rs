//! The simulated plant of the 6-PSS: the rapier3d multibody (the default ground truth), the reduced
//! task-space plant, and the accuracy checks that tie both to the model.
//!
//! Owns everything that moves in simulation. It knows the model crate and rapier; it knows nothing of
//! controllers, scripts or the command line. Controllers reach a plant only through [`Plant`].

pub mod as_built;
pub mod drive;
pub mod instruments;
pub mod plant;
pub mod rapier_plant;
pub mod reduced;
pub mod rig;
pub mod validate;

pub use as_built::{Imperfection, MachineAsBuilt};
pub use plant::{Plant, PlantError, PlantKind, PlantState};
pub use rapier_plant::{RapierPlant, RapierSettings};
pub use reduced::{ReducedPlant, ReducedSettings};
pub use rig::{Rig, RigConfig, RigError, RigReading};

use nalgebra::Vector6;
use sim_model::Platform;

/// Settings for either plant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlantSettings {
    /// Settings of the rapier plant ([`PlantKind::Rapier`]).
    pub rapier: RapierSettings,
    /// Settings of the reduced plant ([`PlantKind::Reduced`]).
    pub reduced: ReducedSettings,
}

impl PlantSettings {
    /// Both plants at the same servo period.
    pub fn with_dt(dt_s: f64) -> PlantSettings {
        let mut s = PlantSettings::default();
        s.rapier.dt_s = dt_s;
        s.reduced.dt_s = dt_s;
        s
    }
}

/// Builds a plant of the given kind at a pose and twist.
pub fn build_plant(
    kind: PlantKind,
    platform: &Platform,
    settings: &PlantSettings,
    pose: &Vector6<f64>,
    twist: &Vector6<f64>,
) -> Result<Box<dyn Plant>, PlantError> {
    Ok(match kind {
        PlantKind::Rapier => Box::new(RapierPlant::new(platform, settings.rapier, pose, twist)?),
        PlantKind::Reduced => Box::new(ReducedPlant::new(platform, settings.reduced, pose, twist)?),
    })
}
