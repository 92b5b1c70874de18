//! Reading a rig file: the TOML as written (`Raw*`, unknown fields refused), checked field by
//! field into a [`MachineAsBuilt`]. Units at this edge are spelled in the field names: geometry in
//! micrometres and microradians (`_um`, `_urad`), everything else SI.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use sim_model::ChainDeviations;
use sim_model::description::{parse_toml, read_text};
use std::path::{Path, PathBuf};

use super::MachineAsBuilt;
use super::friction::{Friction, FrictionModel};
use super::measurement::MeasurementSources;
use super::per_slider::PerSlider;
use super::slider::{Cable, Cogging, CommandChain, Harmonic, SliderAsBuilt};

/// The rigs shipped in `assets/rigs/`, built in so that `--rig zhai2024` works anywhere.
pub const BUILTIN_RIGS: [(&str, &str); 2] = [
    ("ideal", include_str!("../../../../assets/rigs/ideal.toml")),
    (
        "zhai2024",
        include_str!("../../../../assets/rigs/zhai2024.toml"),
    ),
];

/// Largest geometric deviation a rig file may state (5 mm, 50 mrad): a machine further from its
/// drawing than that is another machine, described by a platform file of its own.
const MAX_DEVIATION_M: f64 = 5e-3;
const MAX_ROTATION_RAD: f64 = 50e-3;

/// Errors reading a rig file: the file, the field and what is wrong.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum RigFileError {
    /// The rig file cannot be read, or its TOML does not parse or has a field no rig file has.
    #[error(transparent)]
    File(#[from] sim_model::DescriptionError),
    /// A field's value is out of its range or inconsistent, or the file with the experiment's
    /// `rig_overrides` merged in does not read as a rig file.
    #[error("{file}: field `{field}`: {problem}")]
    Invalid {
        /// The rig file's name in messages: its path, or `assets/rigs/NAME.toml (built in)`.
        file: String,
        /// The field's dotted path, with `(slider i)` after it when one slider's value is wrong
        /// (`sliders.friction.coulomb_n (slider 2)`).
        field: String,
        /// What was expected and what was found.
        problem: String,
    },
    #[error(
        "no rig `{name}`: not a file, and not a shipped rig ({})",
        BUILTIN_RIGS.map(|r| r.0).join(", ")
    )]
    /// The spec is neither an existing file nor a shipped rig's name, or `builtin:NAME` names no
    /// shipped rig.
    Unknown {
        /// The spec as given.
        name: String,
    },
}

/// A rig's text as `--rig SPEC` names it, by the shipped-file rule
/// ([`sim_model::files::local_copy`]): a shipped rig's name reads `assets/rigs/NAME.toml` under
/// the working directory when there, else the built-in copy; `builtin:NAME` the built-in copy; any
/// other spec is a file.
#[derive(Clone, Debug)]
pub struct RigText {
    /// The rig file's TOML text.
    pub text: String,
    /// Its name in messages and records: the path, or `assets/rigs/NAME.toml (built in)`.
    pub source: String,
    /// The folder its platform path resolves against (none for a built-in copy).
    pub folder: Option<PathBuf>,
    /// Whether it is a built-in copy.
    pub builtin: bool,
}

impl RigText {
    /// Finds and reads the rig `spec` names.
    pub fn resolve(spec: &str) -> Result<RigText, RigFileError> {
        let builtin = |name: &str| {
            BUILTIN_RIGS
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(n, text)| RigText {
                    text: (*text).to_string(),
                    source: format!("assets/rigs/{n}.toml (built in)"),
                    folder: None,
                    builtin: true,
                })
        };
        let file = |path: &Path| -> Result<RigText, RigFileError> {
            let (text, source) = read_text(path)?;
            Ok(RigText {
                text,
                source,
                folder: path.parent().map(Path::to_path_buf),
                builtin: false,
            })
        };
        if let Some(name) = spec.strip_prefix(sim_model::files::BUILTIN_PREFIX) {
            return builtin(name).ok_or_else(|| RigFileError::Unknown { name: spec.into() });
        }
        if let Some(shipped) = builtin(spec) {
            return match sim_model::files::local_copy(&format!("assets/rigs/{spec}.toml")) {
                Some(local) => file(&local),
                None => Ok(shipped),
            };
        }
        let path = Path::new(spec);
        if !path.exists() {
            return Err(RigFileError::Unknown { name: spec.into() });
        }
        file(path)
    }
}

/// The drawing a rig was built to.
#[derive(Clone, Debug, PartialEq)]
pub enum RigPlatform {
    /// The file names none: the platform of the run (any drawing, as the ideal rig).
    Given,
    /// The default platform (`assets/platform.toml`, by the shipped-file rule: the working
    /// directory's copy when there, else the built-in one).
    Builtin,
    /// A platform file, resolved against the rig file's folder.
    File(PathBuf),
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawRig {
    #[serde(default)]
    title: String,
    /// "builtin" or a platform file relative to this file; absent: the run's platform.
    #[serde(default)]
    platform: Option<String>,
    #[serde(default)]
    sliders: RawSliders,
    #[serde(default)]
    chain: RawChain,
    #[serde(default)]
    geometry: RawGeometry,
    /// The calibration laboratory's error sources (checked by `MeasurementSources::check`).
    #[serde(default)]
    measurement: MeasurementSources,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawSliders {
    #[serde(default)]
    moving_mass_kg: Option<PerSlider<f64>>,
    #[serde(default)]
    force_constant_n_per_a: Option<PerSlider<f64>>,
    #[serde(default)]
    friction: RawFriction,
    #[serde(default)]
    cogging: RawCogging,
    #[serde(default)]
    cable: RawCable,
}

fn zero() -> PerSlider<f64> {
    PerSlider::All(0.0)
}
fn one() -> PerSlider<f64> {
    PerSlider::All(1.0)
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawFriction {
    #[serde(default)]
    model: FrictionModel,
    #[serde(default = "zero")]
    coulomb_n: PerSlider<f64>,
    #[serde(default)]
    breakaway_n: Option<PerSlider<f64>>,
    #[serde(default = "default_breakaway_velocity")]
    breakaway_velocity_m_per_s: PerSlider<f64>,
    #[serde(default = "zero")]
    viscous_n_s_per_m: PerSlider<f64>,
    #[serde(default = "default_lugre_stiffness")]
    lugre_stiffness_n_per_m: PerSlider<f64>,
    #[serde(default = "default_lugre_damping")]
    lugre_damping_n_s_per_m: PerSlider<f64>,
}

fn default_breakaway_velocity() -> PerSlider<f64> {
    PerSlider::All(Friction::none().breakaway_velocity_m_per_s)
}
fn default_lugre_stiffness() -> PerSlider<f64> {
    PerSlider::All(Friction::none().lugre_stiffness_n_per_m)
}
fn default_lugre_damping() -> PerSlider<f64> {
    PerSlider::All(Friction::none().lugre_damping_n_s_per_m)
}

impl Default for RawFriction {
    fn default() -> Self {
        RawFriction {
            model: FrictionModel::default(),
            coulomb_n: zero(),
            breakaway_n: None,
            breakaway_velocity_m_per_s: default_breakaway_velocity(),
            viscous_n_s_per_m: zero(),
            lugre_stiffness_n_per_m: default_lugre_stiffness(),
            lugre_damping_n_s_per_m: default_lugre_damping(),
        }
    }
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawCogging {
    #[serde(default)]
    pitch_m: Option<PerSlider<f64>>,
    #[serde(default)]
    harmonic: Vec<RawHarmonic>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawHarmonic {
    order: u32,
    amplitude_n: PerSlider<f64>,
    #[serde(default = "zero")]
    phase_rad: PerSlider<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawCable {
    #[serde(default = "zero")]
    force_n: PerSlider<f64>,
    #[serde(default = "zero")]
    stiffness_n_per_m: PerSlider<f64>,
    #[serde(default = "zero")]
    drag_n: PerSlider<f64>,
}

impl Default for RawCable {
    fn default() -> Self {
        RawCable {
            force_n: zero(),
            stiffness_n_per_m: zero(),
            drag_n: zero(),
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawChain {
    #[serde(default = "one")]
    command_gain: PerSlider<f64>,
    #[serde(default = "zero")]
    command_offset_v: PerSlider<f64>,
    #[serde(default = "one")]
    feedforward_gain: PerSlider<f64>,
    #[serde(default = "zero")]
    feedforward_offset_n: PerSlider<f64>,
    #[serde(default)]
    encoder_resolution_m: Option<PerSlider<f64>>,
}

impl Default for RawChain {
    fn default() -> Self {
        RawChain {
            command_gain: one(),
            command_offset_v: zero(),
            feedforward_gain: one(),
            feedforward_offset_n: zero(),
            encoder_resolution_m: None,
        }
    }
}

fn zero3() -> PerSlider<[f64; 3]> {
    PerSlider::All([0.0; 3])
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RawGeometry {
    #[serde(default = "zero3")]
    rail_origin_um: PerSlider<[f64; 3]>,
    #[serde(default = "zero3")]
    rail_rotation_urad: PerSlider<[f64; 3]>,
    #[serde(default = "zero3")]
    platform_joint_um: PerSlider<[f64; 3]>,
    #[serde(default = "zero")]
    leg_length_um: PerSlider<f64>,
}

impl Default for RawGeometry {
    fn default() -> Self {
        RawGeometry {
            rail_origin_um: zero3(),
            rail_rotation_urad: zero3(),
            platform_joint_um: zero3(),
            leg_length_um: zero(),
        }
    }
}

/// Checks one slider's value of a field and names it `field` (slider i) when wrong.
struct Checker<'a> {
    file: &'a str,
}

impl Checker<'_> {
    fn fail(&self, field: &str, slider: Option<usize>, problem: String) -> RigFileError {
        RigFileError::Invalid {
            file: self.file.to_string(),
            field: match slider {
                Some(i) => format!("{field} (slider {})", i + 1),
                None => field.to_string(),
            },
            problem,
        }
    }

    /// Each of the six values must satisfy `ok`; the error says `expected`.
    fn each(
        &self,
        field: &str,
        v: &PerSlider<f64>,
        ok: impl Fn(f64) -> bool,
        expected: &str,
    ) -> Result<[f64; 6], RigFileError> {
        let values = v.values();
        for (i, x) in values.iter().enumerate() {
            if !(x.is_finite() && ok(*x)) {
                return Err(self.fail(field, Some(i), format!("expected {expected}, found {x}")));
            }
        }
        Ok(values)
    }

    fn positive(&self, field: &str, v: &PerSlider<f64>) -> Result<[f64; 6], RigFileError> {
        self.each(field, v, |x| x > 0.0, "a positive number")
    }

    fn non_negative(&self, field: &str, v: &PerSlider<f64>) -> Result<[f64; 6], RigFileError> {
        self.each(field, v, |x| x >= 0.0, "zero or a positive number")
    }

    fn finite(&self, field: &str, v: &PerSlider<f64>) -> Result<[f64; 6], RigFileError> {
        self.each(field, v, |_| true, "a finite number")
    }

    /// A deviation vector per slider, in `unit` (1e-6 for um and urad), at most `max` (SI) long.
    fn vectors(
        &self,
        field: &str,
        v: &PerSlider<[f64; 3]>,
        unit: f64,
        max: f64,
    ) -> Result<[Vector3<f64>; 6], RigFileError> {
        let mut out = [Vector3::zeros(); 6];
        for (i, o) in out.iter_mut().enumerate() {
            let x = Vector3::from(v.get(i)) * unit;
            if !x.iter().all(|c| c.is_finite()) || x.norm() > max {
                return Err(self.fail(
                    field,
                    Some(i),
                    format!(
                        "expected a finite deviation of at most {:.0} ({}), found {:?}",
                        max / unit,
                        if field.ends_with("_urad") {
                            "urad"
                        } else {
                            "um"
                        },
                        v.get(i)
                    ),
                ));
            }
            *o = x;
        }
        Ok(out)
    }
}

impl MachineAsBuilt {
    /// A shipped rig by name (`ideal`, `zhai2024`) or a rig file.
    pub fn load(spec: &str) -> Result<MachineAsBuilt, RigFileError> {
        MachineAsBuilt::load_with(spec, &toml::Table::new())
    }

    /// [`MachineAsBuilt::load`] with `overrides` merged into the file's tables first (maps merge,
    /// anything else replaces), then checked as the file is.
    pub fn load_with(spec: &str, overrides: &toml::Table) -> Result<MachineAsBuilt, RigFileError> {
        let text = RigText::resolve(spec)?;
        MachineAsBuilt::from_toml_str(&text.text, &text.source, text.folder.as_deref(), overrides)
    }

    /// Parses and checks a rig file's text; `folder` resolves its platform path.
    pub fn from_toml_str(
        text: &str,
        source: &str,
        folder: Option<&Path>,
        overrides: &toml::Table,
    ) -> Result<MachineAsBuilt, RigFileError> {
        let raw: RawRig = if overrides.is_empty() {
            parse_toml(text, source)?
        } else {
            let mut table: toml::Table = parse_toml(text, source)?;
            merge(&mut table, overrides);
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| RigFileError::Invalid {
                    file: source.into(),
                    field: "(with the experiment's rig_overrides)".into(),
                    problem: e.message().to_string(),
                })?
        };
        build(raw, source, folder)
    }
}

/// `base` with `overrides` merged in, recursively.
fn merge(base: &mut toml::Table, overrides: &toml::Table) {
    for (k, v) in overrides {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(old)), toml::Value::Table(new)) => merge(old, new),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

fn build(raw: RawRig, file: &str, folder: Option<&Path>) -> Result<MachineAsBuilt, RigFileError> {
    let c = Checker { file };
    let platform = match raw.platform.as_deref() {
        None => RigPlatform::Given,
        Some("builtin") => RigPlatform::Builtin,
        Some(p) => RigPlatform::File(folder.map_or_else(|| PathBuf::from(p), |f| f.join(p))),
    };
    let s = &raw.sliders;
    let masses = match &s.moving_mass_kg {
        Some(m) => c.positive("sliders.moving_mass_kg", m)?.map(Some),
        None => [None; 6],
    };
    let sliders = sliders_as_built(&c, s, &raw.chain)?;
    let deviations = chain_deviations(&c, &raw.geometry, masses)?;
    raw.measurement
        .check()
        .map_err(|(field, problem)| c.fail(&field, None, problem))?;
    Ok(MachineAsBuilt {
        source: file.to_string(),
        title: raw.title,
        platform,
        sliders,
        deviations,
        measurement: raw.measurement,
    })
}

/// The six sliders as built: force constant, friction, cogging, cable and command chain, each
/// field checked in that order, then each slider's friction checked as a whole.
fn sliders_as_built(
    c: &Checker<'_>,
    s: &RawSliders,
    ch: &RawChain,
) -> Result<[SliderAsBuilt; 6], RigFileError> {
    let kf = match &s.force_constant_n_per_a {
        Some(k) => c.positive("sliders.force_constant_n_per_a", k)?.map(Some),
        None => [None; 6],
    };
    let friction = frictions(c, &s.friction)?;
    let cogging = coggings(c, &s.cogging)?;
    let cable = cables(c, &s.cable)?;
    let chain = command_chains(c, ch)?;
    let sliders = std::array::from_fn(|i| SliderAsBuilt {
        force_constant_n_per_a: kf[i],
        friction: friction[i],
        cogging: cogging[i].clone(),
        cable: cable[i],
        chain: chain[i],
    });
    for (i, s) in sliders.iter().enumerate() {
        s.friction.validate().map_err(|(field, problem)| {
            c.fail(&format!("sliders.friction.{field}"), Some(i), problem)
        })?;
    }
    Ok(sliders)
}

/// Each slider's friction parameters (N, m/s) from `[sliders.friction]`; the breakaway force is
/// the Coulomb force where the file gives none.
fn frictions(c: &Checker<'_>, f: &RawFriction) -> Result<[Friction; 6], RigFileError> {
    let coulomb = c.non_negative("sliders.friction.coulomb_n", &f.coulomb_n)?;
    let breakaway = match &f.breakaway_n {
        Some(b) => c.non_negative("sliders.friction.breakaway_n", b)?,
        None => coulomb,
    };
    let v_brk = c.positive(
        "sliders.friction.breakaway_velocity_m_per_s",
        &f.breakaway_velocity_m_per_s,
    )?;
    let viscous = c.non_negative("sliders.friction.viscous_n_s_per_m", &f.viscous_n_s_per_m)?;
    let sigma0 = c.positive(
        "sliders.friction.lugre_stiffness_n_per_m",
        &f.lugre_stiffness_n_per_m,
    )?;
    let sigma1 = c.positive(
        "sliders.friction.lugre_damping_n_s_per_m",
        &f.lugre_damping_n_s_per_m,
    )?;
    Ok(std::array::from_fn(|i| Friction {
        model: f.model,
        coulomb_n: coulomb[i],
        breakaway_n: breakaway[i],
        breakaway_velocity_m_per_s: v_brk[i],
        viscous_n_s_per_m: viscous[i],
        lugre_stiffness_n_per_m: sigma0[i],
        lugre_damping_n_s_per_m: sigma1[i],
    }))
}

/// Each slider's cogging force from `[sliders.cogging]`: the pole pitch (m) and the harmonics,
/// which need a pitch and an order of 1 or more.
fn coggings(c: &Checker<'_>, cg: &RawCogging) -> Result<[Cogging; 6], RigFileError> {
    let pitch = match &cg.pitch_m {
        Some(p) => Some(c.positive("sliders.cogging.pitch_m", p)?),
        None => None,
    };
    let mut harmonics = [(); 6].map(|_| Vec::new());
    for (k, h) in cg.harmonic.iter().enumerate() {
        let field = |f: &str| format!("sliders.cogging.harmonic[{}].{f}", k + 1);
        if pitch.is_none() {
            return Err(c.fail(
                &field("order"),
                None,
                "a cogging harmonic needs the magnet pole pitch: set sliders.cogging.pitch_m"
                    .into(),
            ));
        }
        if h.order == 0 {
            return Err(c.fail(
                &field("order"),
                None,
                "expected 1 or more (1 is the fundamental)".into(),
            ));
        }
        let a = c.non_negative(&field("amplitude_n"), &h.amplitude_n)?;
        let phase = c.finite(&field("phase_rad"), &h.phase_rad)?;
        for i in 0..6 {
            harmonics[i].push(Harmonic {
                order: h.order,
                amplitude_n: a[i],
                phase_rad: phase[i],
            });
        }
    }
    Ok(std::array::from_fn(|i| Cogging {
        pitch_m: pitch.map_or(Cogging::none().pitch_m, |p| p[i]),
        harmonics: std::mem::take(&mut harmonics[i]),
    }))
}

/// Each slider's cable chain from `[sliders.cable]`: force (N), stiffness (N/m) and drag (N).
fn cables(c: &Checker<'_>, cable: &RawCable) -> Result<[Cable; 6], RigFileError> {
    let cable_force = c.finite("sliders.cable.force_n", &cable.force_n)?;
    let cable_k = c.finite("sliders.cable.stiffness_n_per_m", &cable.stiffness_n_per_m)?;
    let cable_drag = c.non_negative("sliders.cable.drag_n", &cable.drag_n)?;
    Ok(std::array::from_fn(|i| Cable {
        force_n: cable_force[i],
        stiffness_n_per_m: cable_k[i],
        drag_n: cable_drag[i],
    }))
}

/// Each slider's command chain from `[chain]`: gain, offset (V), feedforward gain and offset (N),
/// and encoder resolution (m).
fn command_chains(c: &Checker<'_>, ch: &RawChain) -> Result<[CommandChain; 6], RigFileError> {
    let gain = c.each("chain.command_gain", &ch.command_gain, |g| g > 0.0, "a positive scale (1 = as specified; 0 or below would leave the slider uncontrolled or turn the loop's sign)")?;
    let offset = c.each(
        "chain.command_offset_v",
        &ch.command_offset_v,
        |v| v.abs() < 10.0,
        "an offset below the 10 V full scale",
    )?;
    let ff_gain = c.finite("chain.feedforward_gain", &ch.feedforward_gain)?;
    let ff_offset = c.finite("chain.feedforward_offset_n", &ch.feedforward_offset_n)?;
    let resolution = match &ch.encoder_resolution_m {
        Some(r) => c
            .each(
                "chain.encoder_resolution_m",
                r,
                |x| x > 0.0 && x <= 1e-3,
                "a count between 0 and 1 mm",
            )?
            .map(Some),
        None => [None; 6],
    };
    Ok(std::array::from_fn(|i| CommandChain {
        gain: gain[i],
        offset_v: offset[i],
        feedforward_gain: ff_gain[i],
        feedforward_offset_n: ff_offset[i],
        encoder_resolution_m: resolution[i],
    }))
}

/// How each chain differs from the drawing, from `[geometry]` (um and urad in the file, SI
/// here), with each slider's moving mass (kg) as checked from `[sliders]`.
fn chain_deviations(
    c: &Checker<'_>,
    g: &RawGeometry,
    masses: [Option<f64>; 6],
) -> Result<ChainDeviations, RigFileError> {
    Ok(ChainDeviations {
        rail_origin_m: c.vectors(
            "geometry.rail_origin_um",
            &g.rail_origin_um,
            1e-6,
            MAX_DEVIATION_M,
        )?,
        rail_rotation_rad: c.vectors(
            "geometry.rail_rotation_urad",
            &g.rail_rotation_urad,
            1e-6,
            MAX_ROTATION_RAD,
        )?,
        platform_joint_m: c.vectors(
            "geometry.platform_joint_um",
            &g.platform_joint_um,
            1e-6,
            MAX_DEVIATION_M,
        )?,
        leg_length_m: c
            .each(
                "geometry.leg_length_um",
                &g.leg_length_um,
                |x| x.abs() <= MAX_DEVIATION_M * 1e6,
                "a deviation of at most 5000 um",
            )?
            .map(|x| x * 1e-6),
        slider_mass_kg: masses,
    })
}
