//! The dry-run gate: the rig back end refuses to arm unless the identical run has passed in
//! simulation. "Identical" is a content hash ([`gate_hash`]) of the controller's source text, its
//! parameters after overrides, the motion (with its hold and duration), the platform description,
//! the supervisor's limits and the servo period. A simulated run writes a [`GateRecord`]: the hash,
//! what it covers, the margins it kept to every supervisor limit, and the verdict. The rig path
//! reads it back with [`check_gate`].
//!
//! Records live in one folder, one file per hash: `DIR/<hash>.json` (`sim run --gate DIR`, default
//! `gate/`). A later simulated run of the same inputs overwrites the record, so a run that fails
//! after one that passed closes the gate again.

use nalgebra::Vector6;
use serde::{Deserialize, Serialize};
use sim_control::run::Phase;
use sim_control::{Param, Plan};
use sim_drive::Limits;
use sim_model::dynamics::inverse_dynamics;
use sim_model::{Motion, Platform};
use std::path::{Path, PathBuf};

use crate::experiment::fnv1a_hex;
use crate::record::{RunRecord, write_atomic};
use crate::run::RunSpec;

/// Version of the gate record's layout and of the hashed text; a change closes every gate.
pub const GATE_SCHEMA_VERSION: u32 = 3;

/// A gate that does not open, or a record that cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum GateError {
    /// No record exists for the run's hash: the run has not been simulated (or not with these
    /// inputs).
    #[error("no gate record {path} for hash {hash}: this run has not passed in simulation")]
    Missing {
        /// The run's content hash ([`gate_hash`]).
        hash: String,
        /// The record looked for, `DIR/<hash>.json`.
        path: String,
    },
    /// The record is valid and matches the run, but its verdict is failed.
    #[error("gate record {path} for hash {hash} says the simulated run failed: {reason}")]
    Failed {
        /// The run's content hash ([`gate_hash`]).
        hash: String,
        /// The record, `DIR/<hash>.json`.
        path: String,
        /// The record's reason, or a placeholder if it holds none.
        reason: String,
    },
    /// The record (or its folder) cannot be read or written.
    #[error("gate record {path}: {source}")]
    Io {
        /// The record, `DIR/<hash>.json`, or its folder.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The record is not a gate record of this schema (its JSON does not parse onto one), or
    /// cannot be written as JSON.
    #[error("gate record {path}: not a gate record of schema {GATE_SCHEMA_VERSION}: {source}")]
    NotARecord {
        /// The record, `DIR/<hash>.json`.
        path: String,
        /// The JSON error.
        #[source]
        source: serde_json::Error,
    },
    /// The record is of another schema or carries another hash than its file's name.
    #[error(
        "gate record {path}: expected schema {GATE_SCHEMA_VERSION} and hash {hash}, found schema {found_schema} and hash {found_hash}"
    )]
    OtherRecord {
        /// The record, `DIR/<hash>.json`.
        path: String,
        /// The run's content hash ([`gate_hash`]).
        hash: String,
        /// The record's schema version.
        found_schema: u32,
        /// The record's hash field.
        found_hash: String,
    },
    /// The record was edited after it was written: its seal does not match its contents.
    #[error(
        "gate record {path}: the record was edited after it was written (its seal is {seal}, its contents give {contents}); run the simulation again"
    )]
    Edited {
        /// The record, `DIR/<hash>.json`.
        path: String,
        /// The seal the record carries.
        seal: String,
        /// The seal its contents give ([`seal`]).
        contents: String,
    },
    /// The record is sealed and of this hash but covers another run than this one.
    #[error(
        "gate record {path}: the record covers another run than this one ({difference}); run the simulation again"
    )]
    OtherRun {
        /// The record, `DIR/<hash>.json`.
        path: String,
        /// The first field that differs, as `field: record vs run`.
        difference: String,
    },
    /// The controller's parameters cannot be had: its defaults fail, or an override does not
    /// apply.
    #[error("controller {controller}: {source}")]
    Controller {
        /// The controller as given (`pid`, `native:pid`, a file).
        controller: String,
        /// The controller's error ([`sim_control::ControlError`] or
        /// [`sim_control::ParamError`]).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Everything that makes two runs the same run, as far as the gate is concerned.
#[derive(Clone, Debug)]
pub struct GateInputs<'a> {
    /// The controller as given (`pid`, `native:pid`, a file).
    pub controller: &'a str,
    /// Its source text: the script, or the native controller's name.
    pub controller_source: &'a str,
    /// Its parameters after overrides.
    pub parameters: &'a sim_control::Params,
    /// The motion followed after the hold.
    pub motion: &'a Motion,
    /// Time the start pose is held before the motion (s).
    pub hold_s: f64,
    /// Duration of the motion after the hold (s).
    pub duration_s: f64,
    /// The platform description, hashed by content (its source path is left out).
    pub platform: &'a Platform,
    /// The supervisor's limits the rig runs under ([`rig_limits`]).
    pub limits: &'a Limits,
    /// The servo period (s).
    pub servo_period_s: f64,
}

/// The limits the rig runs under at `period_s` and the simulation is judged against: the
/// platform's, with the real-time checks.
pub fn rig_limits(p: &Platform, period_s: f64) -> Limits {
    Limits::for_platform(p).real_time(period_s)
}

/// The typed inputs in their canonical form: serde's serialisation of the description types, in
/// field order.
#[derive(Serialize)]
struct Canonical<'a> {
    gate_schema_version: u32,
    controller: &'a str,
    controller_source: &'a str,
    parameters: serde_json::Map<String, serde_json::Value>,
    motion: &'a Motion,
    hold_s: f64,
    duration_s: f64,
    platform: &'a Platform,
    limits: &'a Limits,
    servo_period_s: f64,
}

fn param_value(p: &Param) -> serde_json::Value {
    match p {
        Param::Number(x) => serde_json::Number::from_f64(*x).map_or_else(
            || serde_json::Value::String(format!("{x:?}")),
            serde_json::Value::Number,
        ),
        Param::Bool(b) => serde_json::Value::Bool(*b),
        Param::Text(t) => serde_json::Value::String(t.clone()),
    }
}

/// The text the hash is taken of: the canonical JSON of the typed inputs (the controller, the
/// exact source text it was compiled from, its parameters after overrides, the motion, hold and
/// duration, the platform, the supervisor's limits, the servo period). Numbers are written in
/// their shortest round-trip form, so equal inputs give equal text and any change shows; it does
/// not depend on how a type prints itself for debugging. The platform's source path is not part
/// of it (the same description from another folder is the same platform).
pub fn gate_text(g: &GateInputs) -> String {
    let canonical = Canonical {
        gate_schema_version: GATE_SCHEMA_VERSION,
        controller: g.controller,
        controller_source: g.controller_source,
        parameters: g
            .parameters
            .0
            .iter()
            .map(|(k, v)| (k.clone(), param_value(v)))
            .collect(),
        motion: g.motion,
        hold_s: g.hold_s,
        duration_s: g.duration_s,
        platform: g.platform,
        limits: g.limits,
        servo_period_s: g.servo_period_s,
    };
    // The serialisers of these types cannot fail (no map with non-text keys, no custom error).
    serde_json::to_string(&canonical).unwrap_or_else(|e| format!("unserialisable inputs: {e}"))
}

/// The content hash of a run (FNV-1a, 16 hex digits).
pub fn gate_hash(g: &GateInputs) -> String {
    fnv1a_hex(gate_text(g).as_bytes())
}

/// The gate inputs of a run that its spec does not hold as such: the controller's source, its
/// parameters after overrides, the rig limits and the servo period.
#[derive(Clone, Debug)]
pub struct SpecGate {
    /// The controller as given (`pid`, a file, `native:pid`).
    pub controller: String,
    /// The text compiled for the run ([`crate::ControllerChoice::source`]): the script's source,
    /// or `native:NAME`.
    pub source: String,
    /// The controller's defaults with the spec's overrides applied.
    pub parameters: sim_control::Params,
    /// [`rig_limits`] of the spec's platform at its servo period.
    pub limits: Limits,
    /// The rig's servo period (s).
    pub servo_period_s: f64,
}

impl SpecGate {
    /// The gate of `spec`, whose controller was given as `controller` (`pid`, a file, `native:pid`).
    pub fn of(spec: &RunSpec, controller: &str) -> Result<SpecGate, GateError> {
        let refuse = |source: Box<dyn std::error::Error + Send + Sync>| GateError::Controller {
            controller: controller.to_string(),
            source,
        };
        let mut parameters = spec.controller.defaults().map_err(|e| refuse(e.into()))?;
        parameters
            .apply_overrides(&spec.overrides)
            .map_err(|e| refuse(e.into()))?;
        let servo_period_s = spec.rig.servo_period_s();
        Ok(SpecGate {
            controller: controller.to_string(),
            // The text compiled for this run, not the file re-read: a script edited after the
            // dry run is another run.
            source: spec.controller.source(),
            parameters,
            limits: rig_limits(&spec.platform, servo_period_s),
            servo_period_s,
        })
    }

    /// The inputs to hash, borrowing `spec` for the motion and the platform.
    pub fn inputs<'a>(&'a self, spec: &'a RunSpec) -> GateInputs<'a> {
        GateInputs {
            controller: &self.controller,
            controller_source: &self.source,
            parameters: &self.parameters,
            motion: &spec.motion,
            hold_s: spec.hold_s,
            duration_s: spec.duration_s,
            platform: &spec.platform,
            limits: &self.limits,
            servo_period_s: self.servo_period_s,
        }
    }
}

/// What a record covers, readable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Covered {
    /// The controller as given (`pid`, `native:pid`, a file).
    pub controller: String,
    /// FNV-1a of the controller's source text.
    pub controller_source_hash: String,
    /// The parameters after overrides, each as `name=value`, in name order.
    pub parameters: Vec<String>,
    /// The motion, as hashed.
    pub motion: serde_json::Value,
    /// Time the start pose is held before the motion (s).
    pub hold_s: f64,
    /// Duration of the motion after the hold (s).
    pub duration_s: f64,
    /// Where the platform description came from; [`check_gate`] does not compare it.
    pub platform: String,
    /// The servo period (s).
    pub servo_period_s: f64,
    /// The supervisor limits, as the rig enforces them and as hashed.
    pub limits: serde_json::Value,
}

/// A number that JSON writes as `null` when it is not finite (serde_json's way) reads back as NaN,
/// so a record of a run that went wrong stays readable.
fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// How close a run came to one limit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Margin {
    /// The peak reached (SI unit of the limit); NaN (null in the file) if the run went non-finite.
    #[serde(deserialize_with = "null_as_nan")]
    pub peak: f64,
    /// The supervisor's limit, in the same unit.
    pub limit: f64,
    /// peak / limit: below 1 keeps clear of the trip.
    #[serde(deserialize_with = "null_as_nan")]
    pub ratio: f64,
    /// The slider (1-6) where the peak was.
    pub slider: usize,
}

impl Margin {
    fn new(peak: f64, limit: f64, slider: usize) -> Margin {
        Margin {
            peak,
            limit,
            ratio: peak / limit,
            slider,
        }
    }
}

/// The margins to every supervisor limit over a simulated run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// Closest approach of a slider to its soft stroke limit (mm); negative past it; none for a
    /// record without a sample.
    pub stroke_clearance_mm: Option<f64>,
    /// The slider of the closest approach (1-6).
    pub stroke_slider: usize,
    /// Peak slider speed (m/s) against the limit.
    pub speed_m_per_s: Margin,
    /// Peak command force (N) against the limit.
    pub force_n: Margin,
    /// Peak following error (m) against the limit, under control.
    pub following_error_m: Margin,
    /// Peak difference between the command and the model's force for the plan (N).
    pub model_deviation_n: Margin,
}

/// A gate record's verdict: written `"passed"` or `"failed"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The run completed and kept inside every limit (positive stroke clearance, every ratio
    /// below 1): the gate opens for this hash.
    Passed,
    /// The run stopped early or came to a limit: the gate stays shut.
    Failed,
}

/// A simulated run's record for the gate: written as `DIR/<hash>.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GateRecord {
    /// The layout's version, [`GATE_SCHEMA_VERSION`] when written.
    pub schema_version: u32,
    /// The run's content hash ([`gate_hash`]), also the file's name.
    pub hash: String,
    /// What the hash covers, readable, to name the field in which another run differs.
    pub covers: Covered,
    /// The back end the simulation ran on.
    pub simulated_on: String,
    /// How close the simulated run came to each supervisor limit.
    pub margins: Margins,
    /// Whether the gate opens for this hash.
    pub verdict: Verdict,
    /// Why it failed: the run's error, or the limits it came to.
    pub reason: Option<String>,
    /// FNV-1a of the record's JSON with this field empty ([`seal`]): a record edited by hand
    /// (its hash, its verdict, a margin) no longer matches it. It tells an edit from the record
    /// as written; it is no signature, and does not stop a forger who recomputes it.
    pub seal: String,
}

/// The seal of `record`: the hash of its JSON with the seal left empty.
pub fn seal(record: &GateRecord) -> String {
    let unsealed = GateRecord {
        seal: String::new(),
        ..record.clone()
    };
    fnv1a_hex(
        serde_json::to_string(&unsealed)
            .unwrap_or_default()
            .as_bytes(),
    )
}

/// The margins of `record` to `limits`, with the model's force along `plan`.
pub fn margins(record: &RunRecord, plan: &Plan, limits: &Limits) -> Margins {
    let mut stroke = (f64::INFINITY, 1);
    let (mut speed, mut force, mut error, mut deviation) = ((0.0, 1), (0.0, 1), (0.0, 1), (0.0, 1));
    let peak = |acc: &mut (f64, usize), v: &Vector6<f64>| {
        let i = v.iamax();
        if v[i].abs() > acc.0 {
            *acc = (v[i].abs(), i + 1);
        }
    };
    for s in &record.samples {
        for i in 0..6 {
            let [lo, hi] = limits.stroke_m[i];
            let clearance = (s.q_m[i] - lo).min(hi - s.q_m[i]);
            if clearance < stroke.0 {
                stroke = (clearance, i + 1);
            }
        }
        peak(&mut speed, &s.q_dot_m_per_s);
        let total = s.feedback_n + s.feedforward_n;
        peak(&mut force, &total);
        if s.phase != Phase::Control {
            continue;
        }
        peak(&mut error, &s.error_m);
        if let Ok(r) = plan.at(s.time_s)
            && let Ok(model) = inverse_dynamics(&plan.platform, &r.pose, &r.twist, &r.accel)
        {
            peak(&mut deviation, &(total - model));
        }
    }
    Margins {
        stroke_clearance_mm: stroke.0.is_finite().then_some(stroke.0 * 1e3),
        stroke_slider: stroke.1,
        speed_m_per_s: Margin::new(speed.0, limits.speed_m_per_s, speed.1),
        force_n: Margin::new(force.0, limits.force_n, force.1),
        following_error_m: Margin::new(error.0, limits.following_error_m, error.1),
        model_deviation_n: Margin::new(deviation.0, limits.model_deviation_n, deviation.1),
    }
}

/// The gate record of a simulated run: passed when the run completed and kept inside every limit.
pub fn gate_record(g: &GateInputs, record: &RunRecord) -> GateRecord {
    let plan = Plan::new(g.platform.clone(), g.motion.clone(), g.hold_s);
    let m = margins(record, &plan, g.limits);
    let mut over: Vec<String> = Vec::new();
    match m.stroke_clearance_mm {
        Some(c) if c > 0.0 => {}
        Some(c) => over.push(format!(
            "slider {} reached {:.3} mm past its soft stroke limit",
            m.stroke_slider, -c
        )),
        None => over.push("the record has no sample".into()),
    }
    for (name, x) in [
        ("speed", &m.speed_m_per_s),
        ("force", &m.force_n),
        ("following error", &m.following_error_m),
        ("model deviation", &m.model_deviation_n),
    ] {
        if x.ratio.is_nan() || x.ratio >= 1.0 {
            over.push(format!(
                "{name} {:.4e} at slider {} against the limit {:.4e}",
                x.peak, x.slider, x.limit
            ));
        }
    }
    let reason = match &record.summary.error {
        Some(e) => Some(format!("the run stopped: {e}")),
        None if !record.summary.status.is_completed() => {
            Some(format!("the run ended {}", record.summary.status))
        }
        None if !over.is_empty() => Some(over.join("; ")),
        None => None,
    };
    let mut sealed = GateRecord {
        schema_version: GATE_SCHEMA_VERSION,
        hash: gate_hash(g),
        covers: covered(g),
        simulated_on: record.summary.backend.name.clone(),
        margins: m,
        verdict: if reason.is_none() {
            Verdict::Passed
        } else {
            Verdict::Failed
        },
        reason,
        seal: String::new(),
    };
    sealed.seal = seal(&sealed);
    sealed
}

fn covered(g: &GateInputs) -> Covered {
    Covered {
        controller: g.controller.to_string(),
        controller_source_hash: fnv1a_hex(g.controller_source.as_bytes()),
        parameters: g
            .parameters
            .0
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect(),
        motion: serde_json::to_value(g.motion).unwrap_or_default(),
        hold_s: g.hold_s,
        duration_s: g.duration_s,
        platform: g.platform.source().to_string(),
        servo_period_s: g.servo_period_s,
        limits: serde_json::to_value(g.limits).unwrap_or_default(),
    }
}

/// Where the record of `hash` lives in `dir`.
pub fn gate_path(dir: &Path, hash: &str) -> PathBuf {
    dir.join(format!("{hash}.json"))
}

/// Writes `record` to `dir/<hash>.json` (atomically), creating `dir`.
pub fn write_gate(dir: &Path, record: &GateRecord) -> Result<PathBuf, GateError> {
    let path = gate_path(dir, &record.hash);
    let shown = || path.display().to_string();
    std::fs::create_dir_all(dir).map_err(|source| GateError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let json = serde_json::to_string_pretty(record).map_err(|source| GateError::NotARecord {
        path: shown(),
        source,
    })?;
    write_atomic(&path, json.as_bytes()).map_err(|source| GateError::Io {
        path: shown(),
        source,
    })?;
    Ok(path)
}

/// Opens the gate for the run of `inputs`: the record `dir/<hash>.json` must exist, be of this
/// schema, carry this hash, cover what these inputs are (controller and its source, parameters,
/// motion, times, limits, period; the platform file's path may differ), be sealed as written (not
/// edited since), and have passed.
pub fn check_gate(dir: &Path, inputs: &GateInputs) -> Result<GateRecord, GateError> {
    let hash = gate_hash(inputs);
    let path = gate_path(dir, &hash);
    let shown = path.display().to_string();
    let text = match sim_model::files::read_bounded(&path, sim_model::files::MAX_ASSET_BYTES) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(GateError::Missing { hash, path: shown });
        }
        Err(source) => {
            return Err(GateError::Io {
                path: shown,
                source,
            });
        }
    };
    let record: GateRecord =
        serde_json::from_str(&text).map_err(|source| GateError::NotARecord {
            path: shown.clone(),
            source,
        })?;
    if record.schema_version != GATE_SCHEMA_VERSION || record.hash != hash {
        return Err(GateError::OtherRecord {
            path: shown,
            hash,
            found_schema: record.schema_version,
            found_hash: record.hash,
        });
    }
    let contents = seal(&record);
    if record.seal != contents {
        return Err(GateError::Edited {
            path: shown,
            seal: record.seal,
            contents,
        });
    }
    let blank_platform = |c: &Covered| Covered {
        platform: String::new(),
        ..c.clone()
    };
    let want = covered(inputs);
    if blank_platform(&record.covers) != blank_platform(&want) {
        return Err(GateError::OtherRun {
            path: shown,
            difference: first_difference(&record.covers, &want),
        });
    }
    if record.verdict != Verdict::Passed {
        return Err(GateError::Failed {
            hash,
            path: shown,
            reason: record
                .reason
                .clone()
                .unwrap_or_else(|| "no reason recorded".into()),
        });
    }
    Ok(record)
}

/// The first field in which what a record covers differs from a run, as `field: record vs run`.
fn first_difference(record: &Covered, run: &Covered) -> String {
    let fields = [
        (
            "controller",
            record.controller.clone(),
            run.controller.clone(),
        ),
        (
            "controller_source_hash",
            record.controller_source_hash.clone(),
            run.controller_source_hash.clone(),
        ),
        ("motion", record.motion.to_string(), run.motion.to_string()),
        ("limits", record.limits.to_string(), run.limits.to_string()),
    ];
    if let Some((name, a, b)) = fields.iter().find(|(_, a, b)| a != b) {
        return format!("{name}: `{a}` in the record, `{b}` in the run");
    }
    if record.parameters != run.parameters {
        return format!(
            "parameters: {:?} in the record, {:?} in the run",
            record.parameters, run.parameters
        );
    }
    format!(
        "hold, duration or period: {} s, {} s, {} s in the record, {} s, {} s, {} s in the run",
        record.hold_s,
        record.duration_s,
        record.servo_period_s,
        run.hold_s,
        run.duration_s,
        run.servo_period_s
    )
}
