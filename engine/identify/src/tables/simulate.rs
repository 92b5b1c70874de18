//! One candidate machine simulated as the experiment that made the tables ran: the fitted
//! parameters as rig overrides, the two compared controllers at the tables' amplitudes.

use rayon::prelude::*;
use serde_json::{Map, Value, json};
use sim_lab::experiment::{Experiment, ExperimentError};
use sim_lab::{SliderSummary, run_motion};
use sim_plant::MachineAsBuilt;
use std::collections::BTreeMap;
use std::path::Path;

use super::TableError;
use super::data::Arm;

/// A kind of fitted parameter: one per slider.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// The moving mass of the slider (kg): rig field sliders.moving_mass_kg.
    MovingMass,
    /// The motor's force constant (N/A): sliders.force_constant_n_per_a; it scales the loop's
    /// stiffness and every force the chain makes.
    ForceConstant,
    /// The feedforward path's gain: chain.feedforward_gain.
    FeedforwardGain,
    /// The feedforward path's bias (N): chain.feedforward_offset_n.
    FeedforwardOffset,
    /// Viscous friction of the slider (N s/m): sliders.friction.viscous_n_s_per_m. A force in
    /// quadrature with the inertial one: it makes a peak grow faster than the amplitude.
    Viscous,
}

impl Kind {
    /// What a table fit fits unless told otherwise. Viscous friction is left out: a table at one
    /// frequency (the paper's are all at 0.5 Hz) sees the inertial and the viscous force only
    /// through the size of their sum, so viscous friction and moving mass trade along a ridge that
    /// only their priors close (the fit then ends where it starts on it).
    pub const DEFAULT: [Kind; 4] = [
        Kind::MovingMass,
        Kind::ForceConstant,
        Kind::FeedforwardGain,
        Kind::FeedforwardOffset,
    ];

    /// Every kind, in the order [`default_params`] lists them.
    pub const ALL: [Kind; 5] = [
        Kind::MovingMass,
        Kind::ForceConstant,
        Kind::FeedforwardGain,
        Kind::FeedforwardOffset,
        Kind::Viscous,
    ];

    /// The rig file's table and field.
    pub fn field(self) -> (&'static str, &'static str) {
        match self {
            Kind::MovingMass => ("sliders", "moving_mass_kg"),
            Kind::ForceConstant => ("sliders", "force_constant_n_per_a"),
            Kind::FeedforwardGain => ("chain", "feedforward_gain"),
            Kind::FeedforwardOffset => ("chain", "feedforward_offset_n"),
            Kind::Viscous => ("sliders.friction", "viscous_n_s_per_m"),
        }
    }

    /// Its unit, for tables.
    pub fn unit(self) -> &'static str {
        match self {
            Kind::MovingMass => "kg",
            Kind::ForceConstant => "N/A",
            Kind::FeedforwardGain => "",
            Kind::FeedforwardOffset => "N",
            Kind::Viscous => "N s/m",
        }
    }
}

/// One fitted parameter: its kind, its slider (0-based), the prior (a centre and a standard
/// deviation, from the physical range of such parts) and hard bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSpec {
    /// What the parameter is.
    pub kind: Kind,
    /// The slider, 0 to 5.
    pub slider: usize,
    /// The prior's centre (the kind's unit).
    pub prior: f64,
    /// The prior's standard deviation (the kind's unit); the fit's scaled coordinates are
    /// (x - prior) / prior_sigma.
    pub prior_sigma: f64,
    /// Hard lower bound (the kind's unit).
    pub lower: f64,
    /// Hard upper bound (the kind's unit).
    pub upper: f64,
}

impl ParamSpec {
    /// `moving_mass_kg (slider 3)`.
    pub fn name(&self) -> String {
        format!("{} (slider {})", self.kind.field().1, self.slider + 1)
    }
}

/// The fitted parameters of `kinds` (one per slider) with their priors and bounds, for a drawing
/// with force constant `kf` (N/A) and slider mass `slider_kg`:
/// - moving mass: the drawing's, +-1.5 kg (an ironcore forcer of 1-3 kg on a 1-2 kg carriage), in
///   [0.5, 10] kg;
/// - force constant: the drawing's, +-10 % (datasheet tolerance), in [0.5, 1.5] of it;
/// - feedforward gain: 1 +-0.3, in [0.2, 2];
/// - feedforward bias: 0 +-5 N (half the static load), in [-15, 15] N;
/// - viscous friction: 0 +-20 N s/m (air bearings have none; seals and cable chains 1-50), in
///   [0, 100] N s/m.
pub fn default_params(kf: f64, slider_kg: f64, kinds: &[Kind]) -> Vec<ParamSpec> {
    let mut v = Vec::new();
    for &kind in Kind::ALL.iter().filter(|k| kinds.contains(k)) {
        for slider in 0..6 {
            let (prior, prior_sigma, lower, upper) = match kind {
                Kind::MovingMass => (slider_kg, 1.5, 0.5, 10.0),
                Kind::ForceConstant => (kf, 0.1 * kf, 0.5 * kf, 1.5 * kf),
                Kind::FeedforwardGain => (1.0, 0.3, 0.2, 2.0),
                Kind::FeedforwardOffset => (0.0, 5.0, -15.0, 15.0),
                Kind::Viscous => (0.0, 20.0, 0.0, 100.0),
            };
            v.push(ParamSpec {
                kind,
                slider,
                prior,
                prior_sigma,
                lower,
                upper,
            });
        }
    }
    v
}

/// The value of `p` in a machine (its start value for a fit).
pub fn value_in(m: &MachineAsBuilt, drawing_kf: f64, drawing_kg: f64, p: &ParamSpec) -> f64 {
    let s = &m.sliders[p.slider];
    match p.kind {
        Kind::MovingMass => m.deviations.slider_mass_kg[p.slider].unwrap_or(drawing_kg),
        Kind::ForceConstant => s.force_constant_n_per_a.unwrap_or(drawing_kf),
        Kind::FeedforwardGain => s.chain.feedforward_gain,
        Kind::FeedforwardOffset => s.chain.feedforward_offset_n,
        Kind::Viscous => s.friction.viscous_n_s_per_m,
    }
}

/// The experiment of the tables, prepared for fitting, and what it needs to run a candidate.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The declaration: the two controllers only (native twins), the tables' amplitudes, the
    /// reduced plant, no calibration instruments, no figures or report.
    declaration: Value,
    /// The baseline controller's label: the experiment report's `baseline`.
    pub baseline: String,
    /// The feedforward controller's label: the first of the report's `compare`.
    pub feedforward: String,
    /// The rig every candidate starts from (the experiment's or the one given).
    pub base_rig: MachineAsBuilt,
    /// The base rig's name or file as the experiment takes it.
    pub rig: String,
    /// The rig overrides the experiment declares itself (kept under the fitted ones).
    base_overrides: Map<String, Value>,
}

/// Sets `field` in the (dotted) `table` of a rig-overrides map, making the tables on the way.
fn set_nested(map: &mut Map<String, Value>, table: &str, field: &str, value: Value) {
    match table.split_once('.') {
        None => {
            let t = map
                .entry(table.to_string())
                .or_insert_with(|| Value::Object(Map::new()));
            if let Some(t) = t.as_object_mut() {
                t.insert(field.into(), value);
            }
        }
        Some((head, rest)) => {
            let t = map
                .entry(head.to_string())
                .or_insert_with(|| Value::Object(Map::new()));
            if let Some(t) = t.as_object_mut() {
                set_nested(t, rest, field, value);
            }
        }
    }
}

/// A candidate's predicted figures: per (arm, amplitude in mm as bits), the six sliders' summaries.
pub type Prediction = BTreeMap<(Arm, u64), Vec<SliderSummary>>;

impl Simulation {
    /// The experiment file `path` made ready for a fit at `amplitudes_mm`, on `rig` if given (a
    /// shipped rig or a rig file), else on the rig its compared controllers run on. `sets` are
    /// `--set key=value` edits applied first.
    pub fn new(
        path: &Path,
        sets: &[String],
        rig: Option<&str>,
        amplitudes_mm: &[f64],
    ) -> Result<Simulation, TableError> {
        let mut decl = sim_script::load_experiment(path)
            .map_err(|e| TableError::Experiment(ExperimentError::Script(e)))?;
        for s in sets {
            let (k, v) = s
                .split_once('=')
                .ok_or_else(|| TableError::Declaration(format!("--set {s}: expected key=value")))?;
            sim_lab::experiment::set_path(
                &mut decl,
                k.trim(),
                sim_lab::experiment::parse_value(v.trim()),
            )
            .map_err(TableError::Experiment)?;
        }
        // The labels the tables compare: the experiment's paper_table2 report names them.
        let report = decl.get("report").cloned().unwrap_or(Value::Null);
        let baseline = report
            .get("baseline")
            .and_then(Value::as_str)
            .map(str::to_string)
            .ok_or_else(|| TableError::Declaration(format!("{}: its report names no baseline controller (a paper_table2 report: baseline and compare)", path.display())))?;
        let feedforward = report
            .get("compare")
            .and_then(Value::as_array)
            .and_then(|c| c.first())
            .and_then(Value::as_str)
            .map(str::to_string)
            .ok_or_else(|| {
                TableError::Declaration(format!(
                    "{}: its report compares no controller with the baseline",
                    path.display()
                ))
            })?;
        let controllers = decl
            .get("controllers")
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default();
        let mut kept = Vec::new();
        let mut rig_of_points: Option<String> = None;
        for label in [&baseline, &feedforward] {
            let mut c = controllers
                .iter()
                .find(|c| c.get("label").and_then(Value::as_str) == Some(label.as_str()))
                .cloned()
                .ok_or_else(|| {
                    TableError::Declaration(format!("no controller labelled `{label}`"))
                })?;
            // The native twin of a shipped script: the same numbers, without the interpreter.
            if let Some(script) = c.get("script").and_then(Value::as_str)
                && sim_control::native::NATIVE_CONTROLLERS.contains(&script)
            {
                c["script"] = json!(format!("native:{script}"));
            }
            // The rig the points run on goes to the top level, where the fit sets it.
            if let Some(set) = c.get_mut("set").and_then(Value::as_object_mut)
                && let Some(r) = set.remove("rig")
            {
                rig_of_points = r.as_str().map(str::to_string);
            }
            kept.push(c);
        }
        let obj = decl
            .as_object_mut()
            .ok_or_else(|| TableError::Declaration("the declaration is not a map".into()))?;
        let rig = match rig {
            Some(r) => r.to_string(),
            None => rig_of_points
                .or_else(|| obj.get("rig").and_then(Value::as_str).map(str::to_string))
                .unwrap_or_else(|| "ideal".into()),
        };
        let base_overrides = obj
            .get("rig_overrides")
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default();
        obj.insert("controllers".into(), Value::Array(kept));
        obj.insert("plant".into(), json!("reduced"));
        obj.insert("calibration_instruments".into(), json!(false));
        obj.insert("figures".into(), json!([]));
        obj.insert("report".into(), Value::Null);
        obj.insert("rig".into(), json!(rig));
        obj.remove("points");
        obj.insert(
            "sweep".into(),
            json!({ "motion.amplitude_mm": amplitudes_mm }),
        );
        let overrides: toml::Table = serde_json::from_value(Value::Object(base_overrides.clone()))
            .map_err(TableError::RigOverrides)?;
        let base_rig = MachineAsBuilt::load_with(&rig, &overrides).map_err(TableError::Rig)?;
        let sim = Simulation {
            declaration: decl,
            baseline,
            feedforward,
            base_rig,
            rig,
            base_overrides,
        };
        // Checked once here, so that a candidate's failure is the candidate's.
        sim.experiment(&Map::new())?
            .check()
            .into_iter()
            .find_map(Result::err)
            .map_or(Ok(()), |e| Err(TableError::Experiment(e)))?;
        Ok(sim)
    }

    /// The rig overrides of a candidate: each kind's six values (the base rig's where not fitted).
    pub fn overrides(
        &self,
        params: &[ParamSpec],
        x: &[f64],
        drawing_kf: f64,
        drawing_kg: f64,
    ) -> Map<String, Value> {
        let mut out = self.base_overrides.clone();
        for kind in Kind::ALL {
            let mut six: Vec<f64> = (0..6)
                .map(|slider| {
                    value_in(
                        &self.base_rig,
                        drawing_kf,
                        drawing_kg,
                        &ParamSpec {
                            kind,
                            slider,
                            prior: 0.0,
                            prior_sigma: 1.0,
                            lower: 0.0,
                            upper: 0.0,
                        },
                    )
                })
                .collect();
            let mut any = false;
            for (p, v) in params.iter().zip(x) {
                if p.kind == kind {
                    six[p.slider] = *v;
                    any = true;
                }
            }
            if any {
                let (table, field) = kind.field();
                set_nested(&mut out, table, field, json!(six));
            }
        }
        out
    }

    fn experiment(&self, overrides: &Map<String, Value>) -> Result<Experiment, TableError> {
        let mut decl = self.declaration.clone();
        if let Some(obj) = decl.as_object_mut() {
            obj.insert("rig_overrides".into(), Value::Object(overrides.clone()));
        }
        Experiment::from_declaration("table fit", decl, &[]).map_err(TableError::Experiment)
    }

    /// Runs a candidate (its rig overrides) and returns each point's slider summaries. A run that
    /// fails (the candidate is unstable or out of reach) is an error naming the point.
    pub fn predict(&self, overrides: &Map<String, Value>) -> Result<Prediction, TableError> {
        let exp = self.experiment(overrides)?;
        let runs: Result<Vec<_>, TableError> = exp
            .points
            .par_iter()
            .map(|p| {
                let arm = if p.controller.label == self.baseline {
                    Arm::Baseline
                } else {
                    Arm::Feedforward
                };
                let amp = p.decl.motion.amplitude_mm.unwrap_or(f64::NAN);
                let spec = exp.run_spec(p).map_err(TableError::Experiment)?;
                let record = run_motion(&spec).map_err(TableError::Run)?;
                if let Some(e) = &record.summary.error {
                    return Err(TableError::Fit(format!(
                        "{} at {amp} mm failed: {e}",
                        p.controller.label
                    )));
                }
                Ok(((arm, amp.to_bits()), record.summary.sliders))
            })
            .collect();
        Ok(runs?.into_iter().collect())
    }
}
