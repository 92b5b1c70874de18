//! The platform description: the TOML file as written (`raw`), and the validated, immutable [`Platform`].
//!
//! Loading parses with serde (unknown fields rejected) and validates once; every error names the file,
//! the field and what is wrong. Field names and frames: see NOTATION.md.

use nalgebra::{Matrix3, Vector3, Vector6};
use std::path::Path;

use crate::error::DescriptionError;
use crate::kinematics;

/// The default description, built into the binary so `sim check` runs with no file at hand.
pub const DEFAULT_PLATFORM_TOML: &str = include_str!("../../../assets/platform.toml");
/// The name the built-in description is reported under.
pub const DEFAULT_PLATFORM_NAME: &str = "assets/platform.toml (built in)";

/// Tolerance on |e| = 1 for a rail direction: looser than f64 rounding of a hand-typed unit vector
/// (about 1e-16) but far tighter than any real mistake (a typo changes |e| by more than 1e-3).
const UNIT_VECTOR_TOLERANCE: f64 = 1e-9;

/// The closest two sliders' tracks may come (m): the centre lines of two carriages 50 mm apart
/// still pass each other; closer (or on one rail with overlapping strokes) they would collide.
pub const MIN_SLIDER_TRACK_DISTANCE_M: f64 = 0.05;

/// The most a rail may rise out of the base's x-y plane (rad, about 5.7 degrees). The machine
/// described here has horizontal rails: its models were checked against each other for those,
/// and a steep rail makes the drive carry the slider's weight, a different machine.
pub const MAX_RAIL_INCLINATION_RAD: f64 = 0.1;

/// How far a stroke end may lie from its rail origin (m): a linear-motor rail is a few metres at
/// most; beyond this a number is a unit mistake, and positions lose their precision.
pub const MAX_STROKE_END_M: f64 = 10.0;

mod raw {
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Description {
        #[serde(serialize_with = "crate::canonical::vector")]
        pub gravity_m_per_s2: [f64; 3],
        pub kinematics: Kinematics,
        pub platform: Platform,
        pub payload: Payload,
        pub slider: Slider,
        pub leg: Leg,
        pub motor: Motor,
        pub drive: Drive,
        pub limits: Limits,
        pub joint: Vec<Joint>,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Kinematics {
        pub ik_branch: i32,
        pub characteristic_length_m: f64,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Platform {
        pub mass_kg: f64,
        pub inertia_kg_m2: [f64; 3],
        pub com_m: [f64; 3],
        pub home_pose: [f64; 6],
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Payload {
        pub mass_kg: f64,
        pub inertia_kg_m2: [f64; 3],
        pub com_m: [f64; 3],
        pub rated_mass_kg: f64,
        pub rated_inertia_kg_m2: [f64; 3],
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Slider {
        pub mass_kg: f64,
        pub inertia_kg_m2: [f64; 3],
        pub viscous_friction_n_s_per_m: f64,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Leg {
        pub length_m: f64,
        pub mass_kg: f64,
        pub com_from_lower_joint_m: f64,
        pub inertia_kg_m2: [f64; 3],
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Motor {
        pub force_constant_n_per_a: f64,
        pub current_continuous_a: f64,
        pub current_peak_a: f64,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Drive {
        pub current_continuous_a: f64,
        pub current_peak_a: f64,
        pub analog_a_per_v: f64,
        pub analog_full_scale_v: f64,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Limits {
        #[serde(serialize_with = "crate::canonical::vector")]
        pub translation_range_m: [f64; 3],
        #[serde(serialize_with = "crate::canonical::vector")]
        pub rotation_range_rad: [f64; 3],
        pub platform_speed_m_per_s: f64,
        pub platform_acceleration_m_per_s2: f64,
        pub slider_speed_m_per_s: f64,
        pub slider_acceleration_m_per_s2: f64,
        pub min_leg_rail_cos: f64,
        pub max_condition_number: f64,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Joint {
        pub rail_origin_m: [f64; 3],
        pub rail_dir: [f64; 3],
        pub platform_joint_m: [f64; 3],
        pub stroke_m: [f64; 2],
    }
}

/// Mass properties of one rigid body: mass, centre of mass in the body frame, inertia about the centre
/// of mass with axes of the body frame (kg m^2).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MassProperties {
    /// Mass of the body.
    pub mass_kg: f64,
    /// Centre of mass in the body frame (for the plate and payload, the platform frame).
    #[serde(serialize_with = "crate::canonical::vector")]
    pub com_in_body_m: Vector3<f64>,
    /// Inertia tensor about the centre of mass, axes of the body frame.
    #[serde(serialize_with = "crate::canonical::matrix3")]
    pub inertia_about_com_kg_m2: Matrix3<f64>,
}

impl MassProperties {
    /// A body with principal moments along the body axes.
    pub fn principal(
        mass_kg: f64,
        com_in_body_m: Vector3<f64>,
        moments_kg_m2: Vector3<f64>,
    ) -> Self {
        Self {
            mass_kg,
            com_in_body_m,
            inertia_about_com_kg_m2: Matrix3::from_diagonal(&moments_kg_m2),
        }
    }

    /// The two bodies rigidly joined: total mass, combined centre of mass and the inertia about it
    /// (parallel-axis theorem).
    pub fn combined(&self, other: &MassProperties) -> MassProperties {
        let mass_kg = self.mass_kg + other.mass_kg;
        if mass_kg <= 0.0 {
            return self.clone();
        }
        let com =
            (self.com_in_body_m * self.mass_kg + other.com_in_body_m * other.mass_kg) / mass_kg;
        let shifted = |b: &MassProperties| {
            let d = b.com_in_body_m - com;
            b.inertia_about_com_kg_m2
                + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * b.mass_kg
        };
        MassProperties {
            mass_kg,
            com_in_body_m: com,
            inertia_about_com_kg_m2: shifted(self) + shifted(other),
        }
    }
}

/// One chain of the mechanism: its rail, slider, leg and platform joint.
///
/// The drawing gives every chain the same slider mass and leg length (`[slider]` and `[leg]` of the
/// description); the machine as built may differ chain by chain ([`Platform::as_built`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Joint {
    /// Slider ball-joint centre at q = 0, base frame (m).
    #[serde(serialize_with = "crate::canonical::vector")]
    pub rail_origin_in_base_m: Vector3<f64>,
    /// Unit rail direction e_i, base frame.
    #[serde(serialize_with = "crate::canonical::vector")]
    pub rail_dir_in_base: Vector3<f64>,
    /// Platform ball-joint centre S_i, platform frame (m).
    #[serde(serialize_with = "crate::canonical::vector")]
    pub joint_in_platform_m: Vector3<f64>,
    /// Slider travel [min, max] along the rail (m).
    pub stroke_m: [f64; 2],
    /// Length of the leg between its ball-joint centres (m).
    pub leg_length_m: f64,
    /// Mass of everything that moves with the slider along its rail: carriage, forcer, lower ball
    /// joint (kg).
    pub slider_mass_kg: f64,
}

/// The legs' mass properties, the same for all six: an axisymmetric tube (each leg's length is
/// its chain's, [`Joint::leg_length_m`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Leg {
    /// Mass of one leg.
    pub mass_kg: f64,
    /// Distance of the centre of mass from the lower (slider) joint along the leg (m).
    pub com_from_lower_joint_m: f64,
    /// Moment of inertia about a transverse axis through the centre of mass (kg m^2).
    pub inertia_transverse_kg_m2: f64,
    /// Moment of inertia about the leg's own axis (kg m^2); only the passive spin sees it.
    pub inertia_axial_kg_m2: f64,
}

/// Linear motor and drive figures that bound the force a slider can get.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Actuation {
    /// Motor force per ampere rms (`motor.force_constant_n_per_a`).
    pub force_constant_n_per_a: f64,
    /// Motor continuous current rating (`motor.current_continuous_a`); no limit here uses it.
    pub motor_current_continuous_a: f64,
    /// Motor peak current rating (`motor.current_peak_a`), at least the continuous one.
    pub motor_current_peak_a: f64,
    /// Drive continuous current rating (`drive.current_continuous_a`); no limit here uses it.
    pub drive_current_continuous_a: f64,
    /// Drive peak current rating (`drive.current_peak_a`).
    pub drive_current_peak_a: f64,
    /// Current commanded per volt of the drive's analogue input (`drive.analog_a_per_v`).
    pub analog_a_per_v: f64,
    /// Full scale of the analogue command, +- this many volts (`drive.analog_full_scale_v`).
    pub analog_full_scale_v: f64,
}

impl Actuation {
    /// The largest current the drive chain can deliver: motor peak, drive peak and the analogue
    /// command's full scale, whichever is lowest (A).
    pub fn current_limit_a(&self) -> f64 {
        self.motor_current_peak_a
            .min(self.drive_current_peak_a)
            .min(self.analog_a_per_v * self.analog_full_scale_v)
    }
    /// The largest force a slider can get (N).
    pub fn force_limit_n(&self) -> f64 {
        self.current_limit_a() * self.force_constant_n_per_a
    }

    /// One count of the motion controller's 16-bit DAC over +-`analog_full_scale_v`, as a force
    /// (N): the unit a Turbo PMAC's servo output is in (10 V / 32768 x 0.145 A/V x 75 N/A =
    /// 3.32 mN on the paper's). It belongs to the controller's output, not to the chain a run
    /// models: a law written in DAC counts keeps its gains behind a fieldbus drive, whose own
    /// command step (one per mille) is 45 times coarser.
    pub fn dac_count_n(&self) -> f64 {
        self.analog_full_scale_v / 32768.0 * self.analog_a_per_v * self.force_constant_n_per_a
    }
}

/// Factors on the masses of each kind of body, for [`Platform::with_mass_scales`]: 1.1 means a
/// body believed 10 % heavier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassScales {
    /// The plate (the moving platform without payload).
    pub plate: f64,
    /// The payload (the accelerometer and its fixture).
    pub payload: f64,
    /// Each leg.
    pub leg: f64,
    /// Each slider.
    pub slider: f64,
}

/// The inertial parameters of [`Platform::inertial_basis`]: what the inverse dynamics are
/// linear in. A basis vector sets one of them and zeroes the rest.
#[derive(Clone, Debug, PartialEq)]
pub struct InertialBasis {
    /// Plate and payload as one body.
    pub top: MassProperties,
    /// The legs (all six alike).
    pub leg: Leg,
    /// Each slider's moving mass (kg).
    pub slider_mass_kg: [f64; 6],
    /// Viscous friction of each slider on its rail (N s/m).
    pub slider_viscous_n_s_per_m: f64,
}

/// Limits every planned motion is checked against.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Limits {
    /// Largest translation from home on x, y, z, either way (m).
    #[serde(serialize_with = "crate::canonical::vector")]
    pub translation_range_m: Vector3<f64>,
    /// Largest rotation from home on alpha, beta, gamma, either way (rad).
    #[serde(serialize_with = "crate::canonical::vector")]
    pub rotation_range_rad: Vector3<f64>,
    /// Largest speed of the platform origin, base frame.
    pub platform_speed_m_per_s: f64,
    /// Largest acceleration of the platform origin, base frame.
    pub platform_acceleration_m_per_s2: f64,
    /// Largest |q_dot| of each slider along its rail.
    pub slider_speed_m_per_s: f64,
    /// Largest |q_ddot| of each slider along its rail.
    pub slider_acceleration_m_per_s2: f64,
    /// Smallest |n.e| allowed on any leg, below 1: near 0 the slider force per platform force
    /// grows without bound.
    pub min_leg_rail_cos: f64,
    /// Largest condition number of J with its rotation columns divided by the characteristic
    /// length.
    pub max_condition_number: f64,
}

/// The validated platform description, sealed: its fields are read through accessors and every
/// platform comes from a constructor that validates it ([`Platform::load`] and the other
/// loaders, [`Platform::with_payload`], [`Platform::with_mass_scales`], [`Platform::as_built`]);
/// derived quantities (the combined top body, the home slider positions) are computed there once.
/// State lives elsewhere (MuJoCo's model/data split). The one unvalidated constructor,
/// [`Platform::inertial_basis`], is named for what it gives: a basis vector of the inertial
/// parameters for identification, not a machine.
///
/// Its fields cannot be written, or read, from outside the model crate:
///
/// ```compile_fail
/// let mut p = sim_model::Platform::default_platform().unwrap();
/// p.home = nalgebra::Vector6::zeros();
/// ```
///
/// ```
/// let p = sim_model::Platform::default_platform().unwrap();
/// assert_ne!(p.home(), nalgebra::Vector6::zeros()); // read through the accessor
/// ```
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Platform {
    /// Where the description came from, for messages; not part of what the platform is, so not
    /// serialised (the same description from another folder is the same platform).
    #[serde(skip)]
    pub(crate) source: String,
    #[serde(serialize_with = "crate::canonical::vector")]
    pub(crate) gravity_m_per_s2: Vector3<f64>,
    /// Sign of the square root in the closed-form inverse kinematics (-1 or +1).
    pub(crate) ik_branch: f64,
    pub(crate) characteristic_length_m: f64,
    /// The plate alone.
    pub(crate) plate: MassProperties,
    /// The payload alone (mass 0 when none is mounted).
    pub(crate) payload: MassProperties,
    pub(crate) rated_payload: MassProperties,
    /// Plate and payload combined: the body the dynamics moves.
    pub(crate) top: MassProperties,
    #[serde(serialize_with = "crate::canonical::vector")]
    pub(crate) slider_inertia_kg_m2: Vector3<f64>,
    pub(crate) slider_viscous_n_s_per_m: f64,
    pub(crate) leg: Leg,
    pub(crate) actuation: Actuation,
    pub(crate) limits: Limits,
    pub(crate) joints: [Joint; 6],
    /// Home pose (x, y, z in m; alpha, beta, gamma in rad).
    #[serde(serialize_with = "crate::canonical::vector")]
    pub(crate) home: Vector6<f64>,
    /// Slider positions at home (m).
    #[serde(serialize_with = "crate::canonical::vector")]
    pub(crate) home_q_m: Vector6<f64>,
}

impl Platform {
    /// Where the description came from, for messages.
    pub fn source(&self) -> &str {
        &self.source
    }
    /// Gravity in the base frame (m/s^2).
    pub fn gravity_m_per_s2(&self) -> Vector3<f64> {
        self.gravity_m_per_s2
    }
    /// Sign of the square root in the closed-form inverse kinematics (-1 or +1).
    pub fn ik_branch(&self) -> f64 {
        self.ik_branch
    }
    /// The length that makes rotations and translations comparable in the Jacobian's condition
    /// number (m).
    pub fn characteristic_length_m(&self) -> f64 {
        self.characteristic_length_m
    }
    /// The plate alone.
    pub fn plate(&self) -> &MassProperties {
        &self.plate
    }
    /// The payload alone (mass 0 when none is mounted).
    pub fn payload(&self) -> &MassProperties {
        &self.payload
    }
    /// The payload the platform is rated for (Table 1: 5 kg).
    pub fn rated_payload(&self) -> &MassProperties {
        &self.rated_payload
    }
    /// Plate and payload combined: the body the dynamics moves.
    pub fn top(&self) -> &MassProperties {
        &self.top
    }
    /// Each slider's principal moments of inertia (kg m^2).
    pub fn slider_inertia_kg_m2(&self) -> Vector3<f64> {
        self.slider_inertia_kg_m2
    }
    /// Viscous friction of each slider on its rail (N s/m).
    pub fn slider_viscous_n_s_per_m(&self) -> f64 {
        self.slider_viscous_n_s_per_m
    }
    /// The legs' mass properties.
    pub fn leg(&self) -> &Leg {
        &self.leg
    }
    /// Motor and drive figures.
    pub fn actuation(&self) -> &Actuation {
        &self.actuation
    }
    /// Limits every planned motion is checked against.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
    /// The six chains.
    pub fn joints(&self) -> &[Joint; 6] {
        &self.joints
    }
    /// Home pose (x, y, z in m; alpha, beta, gamma in rad).
    pub fn home(&self) -> Vector6<f64> {
        self.home
    }
    /// Slider positions at home (m).
    pub fn home_q_m(&self) -> Vector6<f64> {
        self.home_q_m
    }

    /// The built-in default description.
    pub fn default_platform() -> Result<Platform, DescriptionError> {
        Self::from_toml_str(DEFAULT_PLATFORM_TOML, DEFAULT_PLATFORM_NAME)
    }

    /// The default platform by the shipped-file rule ([`crate::files::local_copy`]):
    /// `assets/platform.toml` under the working directory when one is there, else the built-in
    /// copy.
    pub fn shipped() -> Result<Platform, DescriptionError> {
        match crate::files::local_copy("assets/platform.toml") {
            Some(path) => Self::load(&path),
            None => Self::default_platform(),
        }
    }

    /// Loads and validates a description file.
    pub fn load(path: &Path) -> Result<Platform, DescriptionError> {
        let (text, source) = read_text(path)?;
        Self::from_toml_str(&text, &source)
    }

    /// Parses and validates a description; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Platform, DescriptionError> {
        build(&parse_toml(text, source)?, source)
    }

    /// The same platform with every body's mass scaled by its factor (a controller's model of
    /// it, believing the masses wrong), re-validated. Inertia tensors scale with their mass (same
    /// shape, other density); centres of mass stay. Each factor must be finite and positive.
    pub fn with_mass_scales(&self, s: &MassScales) -> Result<Platform, DescriptionError> {
        let mut p = self.clone();
        for (field, factor) in [
            ("plate", s.plate),
            ("payload", s.payload),
            ("leg", s.leg),
            ("slider", s.slider),
        ] {
            if !(factor.is_finite() && factor > 0.0) {
                return Err(err(
                    &p.source,
                    &format!("{field}.mass_kg"),
                    format!("expected a positive, finite mass factor, found {factor}"),
                ));
            }
        }
        let scale = |m: &MassProperties, f: f64| MassProperties {
            mass_kg: m.mass_kg * f,
            com_in_body_m: m.com_in_body_m,
            inertia_about_com_kg_m2: m.inertia_about_com_kg_m2 * f,
        };
        p.plate = scale(&self.plate, s.plate);
        p.payload = scale(&self.payload, s.payload);
        p.top = p.plate.combined(&p.payload);
        p.leg.mass_kg *= s.leg;
        p.leg.inertia_transverse_kg_m2 *= s.leg;
        for chain in &mut p.joints {
            chain.slider_mass_kg *= s.slider;
        }
        p.slider_inertia_kg_m2 *= s.slider;
        check_mass(&p.source, "platform.mass_kg", p.plate.mass_kg, false)?;
        check_inertia(
            &p.source,
            "platform.inertia_kg_m2",
            &p.plate.inertia_about_com_kg_m2,
            p.plate.mass_kg,
        )?;
        check_mass(&p.source, "payload.mass_kg", p.payload.mass_kg, true)?;
        check_mass(&p.source, "leg.mass_kg", p.leg.mass_kg, false)?;
        for (i, chain) in p.joints.iter().enumerate() {
            check_mass(
                &p.source,
                &format!("joint[{}] slider mass_kg", i + 1),
                chain.slider_mass_kg,
                false,
            )?;
        }
        finish(p)
    }

    /// This platform's geometry with other inertial parameters: the plate-and-payload body, the
    /// legs, the sliders' masses and their viscous friction. **Not a machine and not
    /// validated**: the inverse dynamics are linear in these parameters, so identification
    /// evaluates them on basis vectors (a unit mass, a unit product of inertia, zero elsewhere),
    /// which no body has. Use it only to build such columns; the dynamics of a basis platform are
    /// a regressor column, never a force to command.
    pub fn inertial_basis(&self, basis: &InertialBasis) -> Platform {
        let mut p = self.clone();
        p.plate = basis.top.clone();
        p.payload = MassProperties::principal(0.0, Vector3::zeros(), Vector3::zeros());
        p.top = basis.top.clone();
        p.leg = basis.leg.clone();
        for (chain, m) in p.joints.iter_mut().zip(basis.slider_mass_kg) {
            chain.slider_mass_kg = m;
        }
        p.slider_viscous_n_s_per_m = basis.slider_viscous_n_s_per_m;
        p
    }

    /// The same platform with another payload mounted, re-validated (home must stay reachable).
    pub fn with_payload(&self, payload: MassProperties) -> Result<Platform, DescriptionError> {
        let mut p = self.clone();
        let field = |f: &str| format!("payload.{f}");
        check_mass(&p.source, &field("mass_kg"), payload.mass_kg, true)?;
        check_inertia(
            &p.source,
            &field("inertia_kg_m2"),
            &payload.inertia_about_com_kg_m2,
            payload.mass_kg,
        )?;
        p.payload = payload;
        p.top = p.plate.combined(&p.payload);
        finish(p)
    }

    /// The rated payload of the description (Table 1: 5 kg), scaled to `mass_kg` when given: a block of
    /// the same shape and density scaled in mass keeps its inertia per kilogram.
    pub fn rated_payload_scaled(&self, mass_kg: f64) -> MassProperties {
        let r = &self.rated_payload;
        let scale = if r.mass_kg > 0.0 {
            mass_kg / r.mass_kg
        } else {
            0.0
        };
        MassProperties {
            mass_kg,
            com_in_body_m: r.com_in_body_m,
            inertia_about_com_kg_m2: r.inertia_about_com_kg_m2 * scale,
        }
    }
}

/// Reads an asset file; the second value is the name errors give it. Shared by every TOML asset loader.
pub fn read_text(path: &Path) -> Result<(String, String), DescriptionError> {
    let source = path.display().to_string();
    match crate::files::read_bounded(path, crate::files::MAX_ASSET_BYTES) {
        Ok(text) => Ok((text, source)),
        Err(e) => Err(DescriptionError::Io {
            file: source,
            message: e.to_string(),
        }),
    }
}

/// Parses an asset's TOML (serde; the types reject unknown fields), an error carrying
/// `source:line:column` and the parser's message. Shared by every TOML asset loader.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    source: &str,
) -> Result<T, DescriptionError> {
    toml::from_str(text).map_err(|e| DescriptionError::Parse {
        file: match e.span() {
            Some(span) => format!("{source}:{}", line_column(text, span.start)),
            None => source.to_string(),
        },
        message: e.message().to_string(),
    })
}

/// `line:column` (1-based, columns in characters) of a byte offset into a text, for error messages
/// about description files (shared by every TOML asset loader).
pub fn line_column(text: &str, offset: usize) -> String {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("{line}:{column}")
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn err(file: &str, field: &str, problem: String) -> DescriptionError {
    DescriptionError::Invalid {
        file: file.to_string(),
        field: field.to_string(),
        problem,
    }
}

fn check_finite(file: &str, field: &str, values: &[f64]) -> Result<(), DescriptionError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(err(
            file,
            field,
            format!("expected a finite number, found {v}"),
        )),
        None => Ok(()),
    }
}

fn check_positive(file: &str, field: &str, value: f64) -> Result<(), DescriptionError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(err(
            file,
            field,
            format!("expected a positive number, found {value}"),
        ))
    }
}

fn check_mass(
    file: &str,
    field: &str,
    mass: f64,
    zero_allowed: bool,
) -> Result<(), DescriptionError> {
    if !mass.is_finite() || mass < 0.0 || (mass == 0.0 && !zero_allowed) {
        let expected = if zero_allowed {
            "zero or positive"
        } else {
            "positive"
        };
        return Err(err(
            file,
            field,
            format!("expected a {expected} mass in kg, found {mass}"),
        ));
    }
    Ok(())
}

/// An inertia must be positive definite for a body with mass (and zero for a massless payload), and its
/// principal moments must satisfy the triangle inequality of a real body.
fn check_inertia(
    file: &str,
    field: &str,
    inertia: &Matrix3<f64>,
    mass: f64,
) -> Result<(), DescriptionError> {
    check_finite(file, field, inertia.as_slice())?;
    let moments = inertia.symmetric_eigenvalues();
    if mass == 0.0 {
        if moments.iter().any(|m| *m != 0.0) {
            return Err(err(
                file,
                field,
                format!("a zero mass needs a zero inertia, found moments {moments:?}"),
            ));
        }
        return Ok(());
    }
    if moments.iter().any(|m| *m <= 0.0) {
        return Err(err(
            file,
            field,
            format!(
                "expected positive moments of inertia in kg m^2, found {:?}",
                moments.as_slice()
            ),
        ));
    }
    let (a, b, c) = (moments[0], moments[1], moments[2]);
    let slack = 1e-12 * (a + b + c);
    if a + b < c - slack || b + c < a - slack || a + c < b - slack {
        return Err(err(
            file,
            field,
            format!(
                "moments {:?} break the triangle inequality: no real body has them",
                moments.as_slice()
            ),
        ));
    }
    Ok(())
}

fn build(r: &raw::Description, file: &str) -> Result<Platform, DescriptionError> {
    check_finite(file, "gravity_m_per_s2", &r.gravity_m_per_s2)?;
    let ik_branch = match r.kinematics.ik_branch {
        -1 => -1.0,
        1 => 1.0,
        other => {
            return Err(err(
                file,
                "kinematics.ik_branch",
                format!("expected -1 or 1, found {other}"),
            ));
        }
    };
    check_positive(
        file,
        "kinematics.characteristic_length_m",
        r.kinematics.characteristic_length_m,
    )?;

    let (plate, payload, rated_payload) = bodies(r, file)?;
    let (slider_inertia, viscous, leg) = slider_and_leg(r, file)?;
    let actuation = actuation(&r.motor, &r.drive, file)?;
    let limits = limits(&r.limits, file)?;
    let joints = joints(r, file)?;
    let top = plate.combined(&payload);
    let platform = Platform {
        source: file.to_string(),
        gravity_m_per_s2: v3(r.gravity_m_per_s2),
        ik_branch,
        characteristic_length_m: r.kinematics.characteristic_length_m,
        plate,
        payload,
        rated_payload,
        top,
        slider_inertia_kg_m2: slider_inertia,
        slider_viscous_n_s_per_m: viscous,
        leg,
        actuation,
        limits,
        joints,
        home: Vector6::from_row_slice(&r.platform.home_pose),
        home_q_m: Vector6::zeros(),
    };
    finish(platform)
}

/// The plate, the payload mounted and the rated payload, each checked (mass, inertia).
fn bodies(
    r: &raw::Description,
    file: &str,
) -> Result<(MassProperties, MassProperties, MassProperties), DescriptionError> {
    check_mass(file, "platform.mass_kg", r.platform.mass_kg, false)?;
    check_finite(file, "platform.com_m", &r.platform.com_m)?;
    check_finite(file, "platform.home_pose", &r.platform.home_pose)?;
    let plate = MassProperties::principal(
        r.platform.mass_kg,
        v3(r.platform.com_m),
        v3(r.platform.inertia_kg_m2),
    );
    check_inertia(
        file,
        "platform.inertia_kg_m2",
        &plate.inertia_about_com_kg_m2,
        plate.mass_kg,
    )?;

    check_mass(file, "payload.mass_kg", r.payload.mass_kg, true)?;
    check_finite(file, "payload.com_m", &r.payload.com_m)?;
    let payload = MassProperties::principal(
        r.payload.mass_kg,
        v3(r.payload.com_m),
        v3(r.payload.inertia_kg_m2),
    );
    check_inertia(
        file,
        "payload.inertia_kg_m2",
        &payload.inertia_about_com_kg_m2,
        payload.mass_kg,
    )?;
    check_mass(file, "payload.rated_mass_kg", r.payload.rated_mass_kg, true)?;
    let rated_payload = MassProperties::principal(
        r.payload.rated_mass_kg,
        v3(r.payload.com_m),
        v3(r.payload.rated_inertia_kg_m2),
    );
    check_inertia(
        file,
        "payload.rated_inertia_kg_m2",
        &rated_payload.inertia_about_com_kg_m2,
        rated_payload.mass_kg,
    )?;
    Ok((plate, payload, rated_payload))
}

/// Each slider's inertia and viscous friction, and the legs' mass properties, checked.
fn slider_and_leg(
    r: &raw::Description,
    file: &str,
) -> Result<(Vector3<f64>, f64, Leg), DescriptionError> {
    check_mass(file, "slider.mass_kg", r.slider.mass_kg, false)?;
    let slider_inertia = v3(r.slider.inertia_kg_m2);
    check_inertia(
        file,
        "slider.inertia_kg_m2",
        &Matrix3::from_diagonal(&slider_inertia),
        r.slider.mass_kg,
    )?;
    let viscous = r.slider.viscous_friction_n_s_per_m;
    if !(viscous.is_finite() && viscous >= 0.0) {
        return Err(err(
            file,
            "slider.viscous_friction_n_s_per_m",
            format!("expected zero or a positive number, found {viscous}"),
        ));
    }

    check_positive(file, "leg.length_m", r.leg.length_m)?;
    check_mass(file, "leg.mass_kg", r.leg.mass_kg, false)?;
    let com = r.leg.com_from_lower_joint_m;
    if !(com.is_finite() && (0.0..=r.leg.length_m).contains(&com)) {
        return Err(err(
            file,
            "leg.com_from_lower_joint_m",
            format!(
                "expected a distance between 0 and the leg length {} m, found {com}",
                r.leg.length_m
            ),
        ));
    }
    let li = r.leg.inertia_kg_m2;
    check_inertia(
        file,
        "leg.inertia_kg_m2",
        &Matrix3::from_diagonal(&v3(li)),
        r.leg.mass_kg,
    )?;
    if (li[0] - li[1]).abs() > 1e-12 * li[0].abs() {
        return Err(err(
            file,
            "leg.inertia_kg_m2",
            format!(
                "a leg is an axisymmetric tube: expected equal transverse moments, found {} and {}",
                li[0], li[1]
            ),
        ));
    }
    Ok((
        slider_inertia,
        viscous,
        Leg {
            mass_kg: r.leg.mass_kg,
            com_from_lower_joint_m: com,
            inertia_transverse_kg_m2: li[0],
            inertia_axial_kg_m2: li[2],
        },
    ))
}

/// The motor and drive figures, all positive, the peak current at least the continuous.
fn actuation(m: &raw::Motor, d: &raw::Drive, file: &str) -> Result<Actuation, DescriptionError> {
    for (field, v) in [
        ("motor.force_constant_n_per_a", m.force_constant_n_per_a),
        ("motor.current_continuous_a", m.current_continuous_a),
        ("motor.current_peak_a", m.current_peak_a),
        ("drive.current_continuous_a", d.current_continuous_a),
        ("drive.current_peak_a", d.current_peak_a),
        ("drive.analog_a_per_v", d.analog_a_per_v),
        ("drive.analog_full_scale_v", d.analog_full_scale_v),
    ] {
        check_positive(file, field, v)?;
    }
    if m.current_peak_a < m.current_continuous_a {
        return Err(err(
            file,
            "motor.current_peak_a",
            format!(
                "expected at least the continuous current {} A, found {}",
                m.current_continuous_a, m.current_peak_a
            ),
        ));
    }
    Ok(Actuation {
        force_constant_n_per_a: m.force_constant_n_per_a,
        motor_current_continuous_a: m.current_continuous_a,
        motor_current_peak_a: m.current_peak_a,
        drive_current_continuous_a: d.current_continuous_a,
        drive_current_peak_a: d.current_peak_a,
        analog_a_per_v: d.analog_a_per_v,
        analog_full_scale_v: d.analog_full_scale_v,
    })
}

/// The motion limits: positive ranges, speeds and accelerations, a leg-rail cosine below 1.
fn limits(l: &raw::Limits, file: &str) -> Result<Limits, DescriptionError> {
    for (field, values) in [
        ("limits.translation_range_m", &l.translation_range_m),
        ("limits.rotation_range_rad", &l.rotation_range_rad),
    ] {
        check_finite(file, field, values)?;
        if let Some(v) = values.iter().find(|v| **v <= 0.0) {
            return Err(err(
                file,
                field,
                format!("expected a positive range (+- about home) on each axis, found {v}"),
            ));
        }
    }
    for (field, v) in [
        ("limits.platform_speed_m_per_s", l.platform_speed_m_per_s),
        (
            "limits.platform_acceleration_m_per_s2",
            l.platform_acceleration_m_per_s2,
        ),
        ("limits.slider_speed_m_per_s", l.slider_speed_m_per_s),
        (
            "limits.slider_acceleration_m_per_s2",
            l.slider_acceleration_m_per_s2,
        ),
        ("limits.min_leg_rail_cos", l.min_leg_rail_cos),
        ("limits.max_condition_number", l.max_condition_number),
    ] {
        check_positive(file, field, v)?;
    }
    if l.min_leg_rail_cos >= 1.0 {
        return Err(err(
            file,
            "limits.min_leg_rail_cos",
            format!("expected a value below 1, found {}", l.min_leg_rail_cos),
        ));
    }
    Ok(Limits {
        translation_range_m: v3(l.translation_range_m),
        rotation_range_rad: v3(l.rotation_range_rad),
        platform_speed_m_per_s: l.platform_speed_m_per_s,
        platform_acceleration_m_per_s2: l.platform_acceleration_m_per_s2,
        slider_speed_m_per_s: l.slider_speed_m_per_s,
        slider_acceleration_m_per_s2: l.slider_acceleration_m_per_s2,
        min_leg_rail_cos: l.min_leg_rail_cos,
        max_condition_number: l.max_condition_number,
    })
}

/// The six chains: unit, nearly horizontal rail directions, strokes in order and within reach,
/// every leg the drawing's length and every slider its mass.
fn joints(r: &raw::Description, file: &str) -> Result<[Joint; 6], DescriptionError> {
    if r.joint.len() != 6 {
        return Err(err(
            file,
            "joint",
            format!("a 6-PSS has six [[joint]] tables, found {}", r.joint.len()),
        ));
    }
    let mut joints = Vec::with_capacity(6);
    for (i, j) in r.joint.iter().enumerate() {
        let field = |f: &str| format!("joint[{}].{f}", i + 1);
        check_finite(file, &field("rail_origin_m"), &j.rail_origin_m)?;
        check_finite(file, &field("platform_joint_m"), &j.platform_joint_m)?;
        check_finite(file, &field("rail_dir"), &j.rail_dir)?;
        check_finite(file, &field("stroke_m"), &j.stroke_m)?;
        let e = v3(j.rail_dir);
        if (e.norm() - 1.0).abs() > UNIT_VECTOR_TOLERANCE {
            return Err(err(
                file,
                &field("rail_dir"),
                format!(
                    "expected a unit vector, found {:?} of length {}",
                    j.rail_dir,
                    e.norm()
                ),
            ));
        }
        if j.stroke_m[0] >= j.stroke_m[1] {
            return Err(err(
                file,
                &field("stroke_m"),
                format!("expected [min, max] with min < max, found {:?}", j.stroke_m),
            ));
        }
        if j.stroke_m.iter().any(|s| s.abs() > MAX_STROKE_END_M) {
            return Err(err(
                file,
                &field("stroke_m"),
                format!(
                    "expected stroke ends within +-{MAX_STROKE_END_M} m of the rail origin (a linear-motor rail is a few metres at most), found {:?} m",
                    j.stroke_m
                ),
            ));
        }
        let inclination = e.z.abs().min(1.0).asin();
        if inclination > MAX_RAIL_INCLINATION_RAD {
            return Err(err(
                file,
                &field("rail_dir"),
                format!(
                    "the rails of this machine are horizontal: expected a direction within {:.1} deg of the base's x-y plane, found one {:.1} deg out of it ({:?})",
                    MAX_RAIL_INCLINATION_RAD.to_degrees(),
                    inclination.to_degrees(),
                    j.rail_dir
                ),
            ));
        }
        joints.push(Joint {
            rail_origin_in_base_m: v3(j.rail_origin_m),
            rail_dir_in_base: e,
            joint_in_platform_m: v3(j.platform_joint_m),
            stroke_m: j.stroke_m,
            leg_length_m: r.leg.length_m,
            slider_mass_kg: r.slider.mass_kg,
        });
    }
    joints
        .try_into()
        .map_err(|_| err(file, "joint", "expected six joints".to_string()))
}

/// Checks the home pose against the geometry and fills in the home slider positions; also run on
/// every platform a transform makes (a payload, the machine as built).
pub(crate) fn finish(mut p: Platform) -> Result<Platform, DescriptionError> {
    let file = p.source.clone();
    let cfg = kinematics::inverse_kinematics(&p, &p.home).map_err(|e| {
        err(
            &file,
            "platform.home_pose",
            format!("home pose is not reachable: {e}"),
        )
    })?;
    for (i, leg) in cfg.legs.iter().enumerate() {
        let stroke = p.joints[i].stroke_m;
        if !(stroke[0] <= leg.q_m && leg.q_m <= stroke[1]) {
            return Err(err(
                &file,
                &format!("joint[{}].stroke_m", i + 1),
                format!(
                    "the stroke [{}, {}] m does not contain the home position q = {:.6} m",
                    stroke[0], stroke[1], leg.q_m
                ),
            ));
        }
    }
    let check = kinematics::check_pose(&p, &cfg);
    if let Err(e) = check {
        return Err(err(
            &file,
            "platform.home_pose",
            format!("home pose is not usable: {e}"),
        ));
    }
    p.home_q_m = cfg.q_m();
    check_tracks(&p)?;
    check_holding(&p)?;
    Ok(p)
}

/// Two sliders whose tracks (the centre line over the stroke) come closer than
/// [`MIN_SLIDER_TRACK_DISTANCE_M`] would collide: refused with the pair and the distance.
fn check_tracks(p: &Platform) -> Result<(), DescriptionError> {
    let track = |j: &Joint| {
        (
            j.rail_origin_in_base_m + j.rail_dir_in_base * j.stroke_m[0],
            j.rail_origin_in_base_m + j.rail_dir_in_base * j.stroke_m[1],
        )
    };
    for a in 0..6 {
        for b in a + 1..6 {
            let d = segment_distance(track(&p.joints[a]), track(&p.joints[b]));
            if d < MIN_SLIDER_TRACK_DISTANCE_M {
                return Err(err(
                    &p.source,
                    &format!("joint[{}]", b + 1),
                    format!(
                        "sliders {} and {} would collide: their tracks over the stroke come {:.1} mm close, expected at least {:.0} mm",
                        a + 1,
                        b + 1,
                        d * 1e3,
                        MIN_SLIDER_TRACK_DISTANCE_M * 1e3
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The shortest distance between two segments (each by its ends), by the clamped closest points.
fn segment_distance(
    (p0, p1): (Vector3<f64>, Vector3<f64>),
    (q0, q1): (Vector3<f64>, Vector3<f64>),
) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let (c, b) = (d1.dot(&r), d1.dot(&d2));
    let denom = a * e - b * b;
    // Parallel (or degenerate) segments: any point of the first; the clamps below find the rest.
    let mut s = if denom > 1e-12 * a * e {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

/// The drives must be able to hold the platform at home: each slider's static force within the
/// drive chain's force limit. Refused with the force, the limit and what weighs.
fn check_holding(p: &Platform) -> Result<(), DescriptionError> {
    let limit = p.actuation.force_limit_n();
    let statics = crate::dynamics::static_forces(p, &p.home).map_err(|e| {
        err(
            &p.source,
            "platform.home_pose",
            format!("no static forces at home: {e}"),
        )
    })?;
    let i = statics.iamax();
    let f = statics[i];
    // Plain where readable, powers of ten where not (1.8e300 N does not fit a column).
    let num = |x: f64| {
        if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
            format!("{}", (x * 1e3).round() / 1e3)
        } else {
            format!("{x:.4e}")
        }
    };
    if !(f.is_finite() && f.abs() <= limit) {
        return Err(err(
            &p.source,
            "platform",
            format!(
                "the drives cannot hold the platform at home: slider {} needs {} N, the drive chain gives at most {limit} N (plate {} kg, payload {} kg, gravity {} m/s^2)",
                i + 1,
                num(f),
                num(p.plate.mass_kg),
                num(p.payload.mass_kg),
                num(p.gravity_m_per_s2.norm())
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_edit(from: &str, to: &str) -> Result<Platform, DescriptionError> {
        assert!(
            DEFAULT_PLATFORM_TOML.contains(from),
            "test edit {from:?} not in the default file"
        );
        Platform::from_toml_str(&DEFAULT_PLATFORM_TOML.replacen(from, to, 1), "edited.toml")
    }

    fn message(r: Result<Platform, DescriptionError>) -> String {
        match r {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn default_loads_with_home_at_zero_slider_positions() {
        let p = Platform::default_platform().expect("default description");
        assert!(p.home_q_m.amax() < 1e-12, "home q = {:?}", p.home_q_m);
        assert_eq!(p.top.mass_kg, 4.0);
    }

    #[test]
    fn unknown_field_is_rejected_with_line_and_name() {
        let m = message(with_edit("mass_kg = 4.0", "mass_kg = 4.0\nmas = 1.0"));
        assert!(
            m.contains("edited.toml") && m.contains("unknown field") && m.contains("mas"),
            "{m}"
        );
        // The inserted key is on the line after the platform's mass, at column 1.
        let line = DEFAULT_PLATFORM_TOML
            .lines()
            .position(|l| l.starts_with("mass_kg = 4.0"))
            .expect("mass line")
            + 2;
        assert!(
            m.starts_with(&format!("edited.toml:{line}:1:")),
            "no line:column in: {m}"
        );
    }

    #[test]
    fn rail_direction_not_unit() {
        let m = message(with_edit(
            "rail_dir = [-1.0, 0.0, 0.0]",
            "rail_dir = [-1.0, 0.1, 0.0]",
        ));
        assert!(
            m.contains("joint[1].rail_dir") && m.contains("unit vector"),
            "{m}"
        );
    }

    #[test]
    fn zero_or_negative_mass() {
        let m = message(with_edit("mass_kg = 2.0", "mass_kg = -2.0"));
        assert!(m.contains("slider.mass_kg") && m.contains("-2"), "{m}");
        let m = message(with_edit("mass_kg = 0.4", "mass_kg = 0.0"));
        assert!(m.contains("leg.mass_kg"), "{m}");
    }

    #[test]
    fn inertia_not_positive() {
        let m = message(with_edit(
            "inertia_kg_m2 = [0.06303333333333333, 0.06303333333333333, 0.125]",
            "inertia_kg_m2 = [0.063, -0.063, 0.125]",
        ));
        assert!(
            m.contains("platform.inertia_kg_m2") && m.contains("positive"),
            "{m}"
        );
    }

    #[test]
    fn home_unreachable_and_leg_cannot_reach() {
        let m = message(with_edit(
            "home_pose = [0.0, 0.0, 0.6,",
            "home_pose = [0.0, 0.0, 1.6,",
        ));
        assert!(m.contains("platform.home_pose") && m.contains("leg"), "{m}");
        let m = message(with_edit("length_m = 0.9", "length_m = 0.5"));
        assert!(
            m.contains("platform.home_pose") && m.contains("cannot reach"),
            "{m}"
        );
    }

    #[test]
    fn stroke_must_contain_home() {
        let m = message(with_edit(
            "stroke_m = [-0.2, 0.2]",
            "stroke_m = [0.05, 0.2]",
        ));
        assert!(
            m.contains("joint[1].stroke_m") && m.contains("home position"),
            "{m}"
        );
    }

    /// What the machine can hold and what its parts can be (issue 15, item 10): each input that
    /// `sim check` called valid, and one more of each kind, refused with the field and numbers.
    #[test]
    fn a_machine_that_cannot_be_built_or_hold_itself_is_refused() {
        for (from, to, field, why) in [
            // Two sliders on one rail 51 mm apart; two rails 40 mm apart.
            (
                "rail_origin_m = [0.8150176757693907, 0.1, 0.0]",
                "rail_origin_m = [0.8660176757693907, -0.1, 0.0]",
                "joint[2]",
                "sliders 1 and 2 would collide: their tracks over the stroke come 0.0 mm close",
            ),
            (
                "rail_origin_m = [0.8150176757693907, 0.1, 0.0]",
                "rail_origin_m = [0.8150176757693907, -0.06, 0.0]",
                "joint[2]",
                "come 40.0 mm close, expected at least 50 mm",
            ),
            // A vertical rail; one 10 degrees up.
            (
                "rail_dir = [-1.0, 0.0, 0.0]",
                "rail_dir = [0.0, 0.0, 1.0]",
                "joint[1].rail_dir",
                "found one 90.0 deg out of it",
            ),
            (
                "rail_dir = [-1.0, 0.0, 0.0]",
                "rail_dir = [-0.984807753012208, 0.0, 0.17364817766693033]",
                "joint[1].rail_dir",
                "found one 10.0 deg out of it",
            ),
            // Negative ranges.
            (
                "translation_range_m = [0.175, 0.175, 0.125]",
                "translation_range_m = [-0.175, 0.175, 0.125]",
                "limits.translation_range_m",
                "expected a positive range",
            ),
            (
                "rotation_range_rad = [0.17453292519943295,",
                "rotation_range_rad = [0.0,",
                "limits.rotation_range_rad",
                "found 0",
            ),
            // A stroke of +-1e300 m; of 20 m.
            (
                "stroke_m = [-0.2, 0.2]",
                "stroke_m = [-1e300, 1e300]",
                "joint[1].stroke_m",
                "within +-10 m",
            ),
            (
                "stroke_m = [-0.2, 0.2]",
                "stroke_m = [-0.2, 20.0]",
                "joint[1].stroke_m",
                "within +-10 m",
            ),
            // A 1e300 kg plate; gravity of 1e6 m/s^2; a 60 kg plate (the limit is 108.75 N).
            (
                "mass_kg = 4.0",
                "mass_kg = 1e300",
                "platform",
                "slider 1 needs 1.8198e300 N, the drive chain gives at most 108.75 N",
            ),
            (
                "gravity_m_per_s2 = [0.0, 0.0, -9.81]",
                "gravity_m_per_s2 = [0.0, 0.0, -1e6]",
                "platform",
                "needs 964612.917 N",
            ),
            (
                "mass_kg = 4.0",
                "mass_kg = 60.0",
                "platform",
                "cannot hold the platform at home",
            ),
        ] {
            let m = message(with_edit(from, to));
            assert!(
                m.contains(&format!("field `{field}`")) && m.contains(why),
                "{to}: {m}"
            );
        }
        // A heavy payload through the transform is checked the same way.
        let p = Platform::default_platform().expect("default");
        let heavy = p.with_payload(MassProperties::principal(
            100.0,
            Vector3::new(0.0, 0.0, 0.081),
            Vector3::new(1.0, 1.0, 1.0),
        ));
        assert!(
            heavy
                .expect_err("100 kg")
                .to_string()
                .contains("cannot hold the platform at home")
        );
    }

    #[test]
    fn six_joints_exactly() {
        let cut = DEFAULT_PLATFORM_TOML.rfind("[[joint]]").expect("joints");
        let m = message(Platform::from_toml_str(
            &DEFAULT_PLATFORM_TOML[..cut],
            "five.toml",
        ));
        assert!(m.contains("six") && m.contains("found 5"), "{m}");
    }

    #[test]
    fn payload_override_combines_mass_and_inertia() {
        let p = Platform::default_platform().expect("default");
        let rated = p.rated_payload_scaled(5.0);
        let q = p.with_payload(rated).expect("rated payload");
        assert_eq!(q.top.mass_kg, 9.0);
        // Combined COM: (4 * 0.025 + 5 * 0.081) / 9.
        assert!((q.top.com_in_body_m.z - (4.0 * 0.025 + 5.0 * 0.081) / 9.0).abs() < 1e-15);
        // Parallel axis: transverse moment grows by each mass times its squared offset from the new COM.
        let c = q.top.com_in_body_m.z;
        let expect = 0.06303333333333333
            + 4.0 * (0.025 - c).powi(2)
            + 0.012826666666666667
            + 5.0 * (0.081 - c).powi(2);
        assert!((q.top.inertia_about_com_kg_m2[(0, 0)] - expect).abs() < 1e-15);
        let bad = MassProperties::principal(-1.0, Vector3::zeros(), Vector3::zeros());
        assert!(p.with_payload(bad).is_err());
    }

    /// A model's mass scales reach every body and nothing else, and the scaled platform is
    /// validated again: a factor that is not a positive number, or a body the drives could not
    /// hold, is refused with its field.
    #[test]
    fn mass_scales_scale_every_body_and_are_validated_again() {
        let p = Platform::default_platform().expect("default");
        let p = p
            .with_payload(p.rated_payload_scaled(5.0))
            .expect("payload");
        let s = MassScales {
            plate: 1.1,
            payload: 0.9,
            leg: 1.2,
            slider: 0.8,
        };
        let q = p.with_mass_scales(&s).expect("scaled");
        assert_eq!(q.plate.mass_kg, p.plate.mass_kg * 1.1);
        assert_eq!(q.plate.com_in_body_m, p.plate.com_in_body_m);
        assert_eq!(
            q.plate.inertia_about_com_kg_m2,
            p.plate.inertia_about_com_kg_m2 * 1.1
        );
        assert_eq!(q.payload.mass_kg, p.payload.mass_kg * 0.9);
        assert_eq!(q.top, q.plate.combined(&q.payload));
        assert_eq!(q.leg.mass_kg, p.leg.mass_kg * 1.2);
        assert_eq!(
            q.leg.inertia_transverse_kg_m2,
            p.leg.inertia_transverse_kg_m2 * 1.2
        );
        assert_eq!(q.leg.com_from_lower_joint_m, p.leg.com_from_lower_joint_m);
        for (a, b) in q.joints.iter().zip(&p.joints) {
            assert_eq!(a.slider_mass_kg, b.slider_mass_kg * 0.8);
            assert_eq!(a.rail_dir_in_base, b.rail_dir_in_base);
        }
        assert_eq!(q.slider_inertia_kg_m2, p.slider_inertia_kg_m2 * 0.8);
        assert_eq!(q.home_q_m, p.home_q_m);
        let unit = MassScales {
            plate: 1.0,
            payload: 1.0,
            leg: 1.0,
            slider: 1.0,
        };
        assert_eq!(p.with_mass_scales(&unit).expect("unit"), p);

        for (bad, field) in [
            (MassScales { plate: 0.0, ..unit }, "plate.mass_kg"),
            (
                MassScales {
                    leg: f64::NAN,
                    ..unit
                },
                "leg.mass_kg",
            ),
            (
                MassScales {
                    slider: -2.0,
                    ..unit
                },
                "slider.mass_kg",
            ),
        ] {
            let e = p.with_mass_scales(&bad).expect_err("a bad factor");
            assert!(
                matches!(&e, DescriptionError::Invalid { field: f, .. } if f == field),
                "{e}"
            );
            assert!(e.to_string().contains("mass factor"), "{e}");
        }
        // A plate believed 100 times heavier (400 kg) needs more than the drives give.
        let e = p
            .with_mass_scales(&MassScales {
                plate: 100.0,
                ..unit
            })
            .expect_err("too heavy to hold");
        assert!(e.to_string().contains("cannot hold the platform"), "{e}");
    }
}
