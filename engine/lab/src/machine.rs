//! Which machine as built a run moves: a rig (a shipped one by name or a rig file), its
//! imperfections selected, and the drawing it was built to. One place for `sim run`, `sim exp` and
//! the viewer, so that every run reads a rig the same way.

use sim_model::Platform;
use sim_plant::{Imperfection, MachineAsBuilt, as_built::RigPlatform};
use std::path::Path;

use crate::run::LabError;

/// A rig and what of it to keep.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RigSelection {
    /// A shipped rig (`ideal`, `zhai2024`) or a rig file; empty: the ideal rig.
    pub rig: String,
    /// Imperfections switched off (as drawn).
    pub off: Vec<Imperfection>,
    /// If given, only these imperfections are kept; the rest are as drawn.
    pub only: Option<Vec<Imperfection>>,
    /// Fields of the rig file replaced before it is checked, as its tables.
    pub overrides: toml::Table,
}

impl RigSelection {
    /// The ideal rig, every imperfection off.
    pub fn ideal() -> RigSelection {
        RigSelection::default()
    }

    /// A rig by name or file, whole.
    pub fn named(rig: &str) -> RigSelection {
        RigSelection {
            rig: rig.to_string(),
            ..RigSelection::default()
        }
    }

    /// The machine as built, loaded and checked, with the imperfections selected.
    pub fn machine(&self) -> Result<MachineAsBuilt, LabError> {
        let name = if self.rig.is_empty() {
            "ideal"
        } else {
            &self.rig
        };
        let mut m = MachineAsBuilt::load_with(name, &self.overrides)?;
        for kind in &self.off {
            m = m.without(*kind);
        }
        if let Some(only) = &self.only {
            m = m.only(only);
        }
        Ok(m)
    }
}

/// The drawing a run's machine was built to: the platform file given (`platform`), else the one
/// the rig names, else the built-in one; with `payload_kg` mounted (the rated block scaled) when
/// given. A platform file that differs from the one the rig names is refused.
pub fn drawing(
    platform: Option<&Path>,
    machine: &MachineAsBuilt,
    payload_kg: Option<f64>,
) -> Result<Platform, LabError> {
    let named = match (&machine.platform, platform) {
        (RigPlatform::Given, p) => p.map(Path::to_path_buf),
        (RigPlatform::Builtin, None) => None,
        (RigPlatform::File(f), None) => Some(f.clone()),
        (named, Some(p)) => {
            let same = matches!(named, RigPlatform::File(f) if f == p);
            if !same {
                return Err(LabError::Invalid {
                    what: "platform",
                    expected: "the platform the rig was built to, or none (the rig names its own)",
                    found: format!("{} with the rig {}", p.display(), machine.source),
                });
            }
            Some(p.to_path_buf())
        }
    };
    let p = match &named {
        Some(path) => Platform::load(path)?,
        None => Platform::shipped()?,
    };
    match payload_kg {
        Some(kg) => Ok(p.with_payload(p.rated_payload_scaled(kg))?),
        None => Ok(p),
    }
}
