//! An experiment's declaration, checked field by field, and its expansion into points.
//!
//! The declaration is the JSON of an experiment script's `experiment()` map. `--set key=value` edits
//! it at a dotted path before it is checked; the sweep and the explicit point list edit a copy of it
//! per point. Every point is then a complete declaration without sweep, checked again, so a point's
//! error names the point and the field.

use serde::Deserialize;
use serde_json::{Map, Value};
use std::collections::BTreeMap;

use super::ExperimentError;

/// Version of the declaration's fields (experiments/README.md).
pub const EXPERIMENT_SCHEMA_VERSION: u32 = 1;

/// The motion of one point: a sinusoid on one axis about home, `home + A cos(2 pi f t + phase)`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// x, y, z, alpha, beta or gamma.
    pub axis: sim_model::Axis,
    /// Amplitude for x, y, z (mm).
    #[serde(default)]
    pub amplitude_mm: Option<f64>,
    /// Amplitude for alpha, beta, gamma (deg).
    #[serde(default)]
    pub amplitude_deg: Option<f64>,
    pub frequency_hz: f64,
    #[serde(default)]
    pub phase_deg: f64,
    /// Cycles measured.
    pub cycles: f64,
    /// Cycles run first and left out of the figures (transients).
    #[serde(default)]
    pub discard_cycles: f64,
    /// More sines added to the main one, on any axes: a multisine (an exciting trajectory for
    /// identification). `frequency_hz` stays the period's base frequency, so every extra frequency
    /// should be a whole multiple of it for the motion to be periodic.
    #[serde(default)]
    pub extra_sines: Vec<SineSpec>,
}

/// One more sine of a motion: `A cos(2 pi f t + phase)` on one axis.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineSpec {
    pub axis: sim_model::Axis,
    #[serde(default)]
    pub amplitude_mm: Option<f64>,
    #[serde(default)]
    pub amplitude_deg: Option<f64>,
    pub frequency_hz: f64,
    #[serde(default)]
    pub phase_deg: f64,
}

/// One controller of the experiment.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Its name in tables and results, e.g. "PID + FF (paper)".
    pub label: String,
    /// A shipped script by name, a .rhai file, or native:NAME.
    pub script: String,
    /// Parameter overrides.
    #[serde(default)]
    pub params: BTreeMap<String, Value>,
    /// Fields of the point set for this controller only, by dotted key, e.g.
    /// `#{ rig: "ideal" }`: a controller that runs on another rig or trajectory than the others.
    #[serde(default)]
    pub set: BTreeMap<String, Value>,
}

/// How the servo's reference is made from the motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryKind {
    /// The motion itself at every servo tick.
    #[default]
    Exact,
    /// A Turbo PMAC SPLINE1 move through the motion's poses every `segment_ms`.
    Spline1,
}

/// Which comparison a report prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReportKind {
    /// Peak and RMS following error beside the paper's Table 2 and Fig. 7.
    PaperTable2,
    /// Sensitivity per axis and frequency with its uncertainty, the 3x3 matrix, the configured
    /// sensor's true values and the paper's Table 3 beside them.
    Calibration,
    /// Each imperfection's part in each controller's error.
    Ablation,
}

/// What a figure draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FigureKind {
    /// A metric of every point against a swept value, one line per series.
    Metric,
    /// A metric of every point as bars grouped by the values of `x`.
    Bars,
    /// The time series of the points `where` selects, per slider.
    Series,
}

impl FigureKind {
    /// As a declaration writes it.
    pub fn name(self) -> &'static str {
        match self {
            FigureKind::Metric => "metric",
            FigureKind::Bars => "bars",
            FigureKind::Series => "series",
        }
    }
}

/// A named comparison printed after the run.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSpec {
    /// Which comparison.
    pub kind: ReportKind,
    /// The label of the baseline controller (paper_table2).
    #[serde(default)]
    pub baseline: String,
    /// The labels compared against it (paper_table2); the first is set beside the paper's
    /// feedforward cell by cell.
    #[serde(default)]
    pub compare: Vec<String>,
    /// Another baseline and its comparisons, shown after the cell-by-cell table (paper_table2):
    /// e.g. the ideal rig for contrast.
    #[serde(default)]
    pub contrast: Option<ContrastSpec>,
    /// Monte Carlo trials of each point's uncertainty budget (GUM Supplement 1); absent: 1,000.
    #[serde(default)]
    pub trials: Option<usize>,
    /// The limits of ISO 16063-11's conditions each calibration point is checked against.
    #[serde(default)]
    pub conditions: ConditionsSpec,
}

/// Limits on a calibration point's motion and signals (fractions). A point beyond one is flagged
/// in the report and left out of the certificate's results. The defaults are our reading of
/// ISO 16063-11's requirements on the exciter and the signals (clause 4); set them to your
/// edition's or your procedure's.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConditionsSpec {
    /// Total harmonic distortion of the acceleration (eq. 30); default 0.02.
    pub max_distortion: f64,
    /// Transverse motion ratio (eq. 29); default 0.10.
    pub max_transverse: f64,
    /// RMS of the accelerometer channel left by a fit of the fundamental and harmonics 2-5,
    /// over the fundamental's RMS; default 0.05 (the simulated platform's servo vibration alone
    /// gives 1-4 %, which both instruments see).
    pub max_noise: f64,
}

impl Default for ConditionsSpec {
    fn default() -> Self {
        ConditionsSpec {
            max_distortion: 0.02,
            max_transverse: 0.10,
            max_noise: 0.05,
        }
    }
}

/// A second comparison in a report: a baseline and the labels set against it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContrastSpec {
    pub baseline: String,
    #[serde(default)]
    pub compare: Vec<String>,
}

/// A figure `sim exp` draws into `DIR/figures/` after the run.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureSpec {
    /// "metric": a metric of every point against a swept value (one line per series); "bars": a
    /// metric of every point as bars grouped by the values of `x` (any kind of value, e.g. the
    /// imperfections switched off);
    /// "series": the time series of the points `where` selects, per slider ("following_error" or
    /// "command" as `y`).
    pub kind: FigureKind,
    /// The figure's title; also names its file.
    pub title: String,
    /// metric: the swept key on the x axis, e.g. "motion.amplitude_mm".
    #[serde(default)]
    pub x: String,
    /// metric and bars: a quantity of each point ([`super::Quantity`], e.g. "transverse_ratio";
    /// in a metric figure `<c>` for one series per channel, e.g. `cross_axis_<c>_ratio`); series:
    /// a time series ([`super::SeriesKind`], e.g. "following_error" or "command").
    pub y: super::FigureY,
    /// Keys whose values split the points into series; the controller's label by default.
    #[serde(default = "default_figure_series")]
    pub series: Vec<String>,
    /// A key whose every value gets a panel of its own, e.g. "motion.axis".
    #[serde(default)]
    pub panel: Option<String>,
    /// Only the points with these values, by dotted key.
    #[serde(default, rename = "where")]
    pub filter: BTreeMap<String, Value>,
    /// A logarithmic x axis (frequencies).
    #[serde(default)]
    pub log_x: bool,
    /// A logarithmic y axis (errors or distortions over decades); not for bars.
    #[serde(default)]
    pub log_y: bool,
    /// metric: the metric giving each point's error bar (its half-width, e.g. an expanded
    /// uncertainty in the y metric's unit).
    #[serde(default)]
    pub error: Option<super::Plotted>,
    /// metric: a metric drawn as a dashed line beside the measured points (e.g. the configured
    /// sensor's true value).
    #[serde(default)]
    pub reference: Option<super::Plotted>,
    /// metric: the paper's published numbers of the same quantity drawn beside the simulated
    /// ones, as markers.
    #[serde(default)]
    pub paper: Option<PaperData>,
}

/// The paper's numbers a figure can draw (shipped in `experiments/data/`), each for the one
/// quantity and axes it is: a figure declaring one must plot that quantity against that key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperData {
    /// Table 2: peak following error against amplitude, without and with feedforward, the mean
    /// of the six sliders (for `y: "peak_error_mean_m"`, `x: "motion.amplitude_mm"`).
    Table2Peak,
    /// Fig. 7: RMS following error of slider 1 against amplitude, without and with feedforward
    /// (for `y: "rms_error_1_m"`, `x: "motion.amplitude_mm"`).
    Fig7RmsSlider1,
    /// Table 3: the prototype's sensitivity against frequency, per axis (for
    /// `y: "corrected_sensitivity_v_per_m_s2"`, `x: "motion.frequency_hz"`,
    /// `panel: "motion.axis"`).
    Table3Sensitivity,
}

impl PaperData {
    /// The quantity, x key and panel key the data are of.
    pub fn axes(self) -> (super::Quantity, &'static str, Option<&'static str>) {
        use super::{Metric, Quantity, Statistic};
        match self {
            PaperData::Table2Peak => (
                Quantity::Metric(Metric::PeakErrorMean),
                "motion.amplitude_mm",
                None,
            ),
            PaperData::Fig7RmsSlider1 => (
                Quantity::Slider {
                    index: 0,
                    statistic: Statistic::Rms,
                },
                "motion.amplitude_mm",
                None,
            ),
            PaperData::Table3Sensitivity => (
                Quantity::Metric(Metric::CorrectedSensitivity),
                "motion.frequency_hz",
                Some("motion.axis"),
            ),
        }
    }
}

fn default_figure_series() -> Vec<String> {
    vec!["controller".into()]
}

impl FigureSpec {
    /// Whether a point with these values is one this figure shows.
    pub fn selects(&self, values: &BTreeMap<String, Value>) -> bool {
        values_match(values, &self.filter)
    }
}

/// Whether a point's `values` have every value of `filter` (numbers compared as numbers, so 1 and
/// 1.0 match).
pub fn values_match(values: &BTreeMap<String, Value>, filter: &BTreeMap<String, Value>) -> bool {
    filter.iter().all(|(k, v)| match (values.get(k), v) {
        (Some(Value::Number(a)), Value::Number(b)) => a.as_f64() == b.as_f64(),
        (Some(a), b) => a == b,
        (None, _) => false,
    })
}

/// Fields every point has (the declaration without its sweep).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointDecl {
    /// The experiment's name: its output folder under `out/` (letters, digits, `-`, `_` and
    /// `.`).
    pub name: String,
    /// A title for the results and reports; empty when absent.
    #[serde(default)]
    pub title: String,
    /// A platform description file; the built-in one when absent.
    #[serde(default)]
    pub platform: Option<String>,
    /// Payload mass (kg), the rated block scaled (as --payload-mass); the file's payload when absent.
    #[serde(default)]
    pub payload_kg: Option<f64>,
    /// "rapier" or "reduced".
    #[serde(default)]
    pub plant: sim_plant::PlantKind,
    /// The machine as built: a shipped rig (`ideal`, `zhai2024`) or a rig file.
    #[serde(default = "default_rig")]
    pub rig: String,
    /// Imperfections of the rig switched off (`moving_mass`, `friction`, ...).
    #[serde(default)]
    pub rig_off: Vec<sim_plant::Imperfection>,
    /// Only these imperfections of the rig, the others as drawn; all when absent.
    #[serde(default)]
    pub rig_only: Option<Vec<sim_plant::Imperfection>>,
    /// Rig-file fields that differ from the rig's file, as its tables
    /// (e.g. `#{ sliders: #{ friction: #{ coulomb_n: 0.5 } } }`).
    #[serde(default)]
    pub rig_overrides: Map<String, Value>,
    /// "exact" (the motion itself) or "spline1" (a PMAC SPLINE1 move of `segment_ms` segments).
    #[serde(default)]
    pub trajectory: TrajectoryKind,
    /// SPLINE1 segment time (ms).
    #[serde(default = "default_segment_ms")]
    pub segment_ms: f64,
    /// Seed of the instruments' noise.
    #[serde(default)]
    pub seed: u64,
    /// "sim" (the rig directly) or "emulated" (the drive adapter over six emulated CiA 402 drives,
    /// behind the safety supervisor; needs a servo period of a multiple of 62.5 us).
    #[serde(default)]
    pub backend: crate::run::BackendChoice,
    /// Servo period (s).
    #[serde(default = "default_period")]
    pub servo_period_s: f64,
    /// Time the start pose is held before the motion (s).
    #[serde(default = "default_hold")]
    pub hold_s: f64,
    /// The most servo ticks (hold and motion) a point may take; a longer point is refused before
    /// the experiment starts. Default `sim_lab::run::MAX_TICKS` (2.5e6).
    #[serde(default = "default_max_ticks")]
    pub max_ticks: f64,
    /// The most points the experiment may have (sweeps, points, controllers and repeats
    /// multiplied); more are refused before any is built. Default 10,000 (`MAX_POINTS`).
    #[serde(default = "default_max_points")]
    pub max_points: f64,
    /// The motion, one sine on one axis about home (and any extra sines).
    pub motion: MotionSpec,
    /// The controllers, each run at every point of the grid; at least one.
    pub controllers: Vec<ControllerSpec>,
    /// Drive settings that differ from the platform's (fields of the drive model, SI).
    #[serde(default)]
    pub drive: Map<String, Value>,
    /// An instrument configuration file like assets/instruments.toml; the built-in one when absent.
    #[serde(default)]
    pub instruments_file: Option<String>,
    /// Instrument settings that differ from the instrument file, as its tables
    /// (e.g. `#{ accelerometer: #{ noise_std_v: 0.0 } }`).
    #[serde(default)]
    pub instruments: Map<String, Value>,
    /// false switches every noise source off (accelerometer and interferometer noise).
    #[serde(default = "default_noise")]
    pub noise: bool,
    /// false leaves the interferometer and the accelerometer out (they read NaN; no distortion,
    /// transverse or calibration metrics): a tracking sweep then runs two to three times faster.
    #[serde(default = "default_noise")]
    pub calibration_instruments: bool,
    /// Repeats of every point with seeds seed, seed + 1, ... (for type-A uncertainties).
    #[serde(default = "default_repeats")]
    pub repeats: u64,
    /// The comparison printed after the run; none when absent.
    #[serde(default)]
    pub report: Option<ReportSpec>,
    /// Figures drawn after the run (experiments/README.md); a default one when none is declared.
    #[serde(default)]
    pub figures: Vec<FigureSpec>,
    /// Declared for the whole experiment, ignored per point.
    #[serde(default)]
    pub sweep: BTreeMap<String, Vec<Value>>,
    /// Explicit points, each a map of dotted keys to values, combined with every point of the
    /// sweep's grid; like `sweep`, ignored per point.
    #[serde(default)]
    pub points: Vec<BTreeMap<String, Value>>,
}

/// The most points an experiment has unless it raises `max_points`: 10,000 (the shipped ones
/// have up to 120). Each point holds its declaration, and each runs for seconds to minutes: a
/// sweep of 1e5 points took 980 MB and 20 s before the first point ran, with no word of it.
pub const MAX_POINTS: usize = 10_000;

fn default_max_points() -> f64 {
    MAX_POINTS as f64
}

fn default_max_ticks() -> f64 {
    crate::run::MAX_TICKS as f64
}

fn default_rig() -> String {
    "ideal".into()
}

fn default_segment_ms() -> f64 {
    50.0
}

fn default_hold() -> f64 {
    1.0
}

fn default_period() -> f64 {
    0.4e-3
}

fn default_noise() -> bool {
    true
}

fn default_repeats() -> u64 {
    1
}

/// One run of the experiment: a controller on a complete declaration.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Position in the experiment's deterministic order (0-based).
    pub index: usize,
    /// The swept values that made this point, by dotted key (the controller's label under
    /// "controller").
    pub values: BTreeMap<String, Value>,
    /// The point's complete declaration: the experiment's with the point's values and its
    /// controller's own `set` applied (the seed advanced for a repeat), checked.
    pub decl: PointDecl,
    /// The controller the point runs, with its parameter overrides.
    pub controller: ControllerSpec,
}

/// Parses `text` as JSON if it can (numbers, true/false, arrays, quoted strings), else as a string.
pub fn parse_value(text: &str) -> Value {
    serde_json::from_str(text).unwrap_or_else(|_| Value::String(text.to_string()))
}

/// Sets `path` (dotted) in `root` to `value`. `sweep.<key>` addresses a sweep entry whose key itself
/// has dots; `controllers.<label>.params.<name>` one controller's parameter; `params.<name>` the
/// parameter of every controller that declares it (checked when the point is built).
pub fn set_path(root: &mut Value, path: &str, value: Value) -> Result<(), ExperimentError> {
    let bad = |problem: &str| ExperimentError::Set {
        key: path.to_string(),
        problem: problem.to_string(),
    };
    if let Some(key) = path.strip_prefix("sweep.") {
        let sweep = root
            .as_object_mut()
            .ok_or_else(|| bad("the experiment is not a map"))?
            .entry("sweep")
            .or_insert_with(|| Value::Object(Map::new()));
        let Value::Array(_) = value else {
            return Err(bad("a sweep takes a list, e.g. [10, 20, 40]"));
        };
        sweep
            .as_object_mut()
            .ok_or_else(|| bad("`sweep` is not a map"))?
            .insert(key.to_string(), value);
        return Ok(());
    }
    if let Some(name) = path.strip_prefix("params.") {
        let controllers = root
            .get_mut("controllers")
            .and_then(Value::as_array_mut)
            .ok_or_else(|| bad("the experiment has no controllers list"))?;
        for c in controllers {
            if let Some(obj) = c.as_object_mut() {
                let params = obj
                    .entry("params")
                    .or_insert_with(|| Value::Object(Map::new()));
                if let Some(p) = params.as_object_mut() {
                    p.insert(format!("?{name}"), value.clone());
                }
            }
        }
        return Ok(());
    }
    if let Some(rest) = path.strip_prefix("controllers.") {
        // A controller's parameter, or a field of its own `set` (what it overrides of the point).
        let (label, table, param) = match (rest.split_once(".params."), rest.split_once(".set.")) {
            (Some((l, p)), _) => (l, "params", p),
            (None, Some((l, p))) => (l, "set", p),
            (None, None) => {
                return Err(bad(
                    "expected controllers.<label>.params.<name> or controllers.<label>.set.<key>",
                ));
            }
        };
        let controllers = root
            .get_mut("controllers")
            .and_then(Value::as_array_mut)
            .ok_or_else(|| bad("the experiment has no controllers list"))?;
        let c = controllers
            .iter_mut()
            .find(|c| c.get("label").and_then(Value::as_str) == Some(label))
            .ok_or_else(|| bad(&format!("no controller labelled `{label}`")))?;
        let obj = c
            .as_object_mut()
            .ok_or_else(|| bad("a controller is not a map"))?;
        let params = obj
            .entry(table)
            .or_insert_with(|| Value::Object(Map::new()));
        params
            .as_object_mut()
            .ok_or_else(|| bad(&format!("`{table}` is not a map")))?
            .insert(param.to_string(), value);
        return Ok(());
    }
    let mut at = root;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let obj = at
            .as_object_mut()
            .ok_or_else(|| bad(&format!("`{}` is not a map", parts[..i].join("."))))?;
        if i + 1 == parts.len() {
            obj.insert(part.to_string(), value);
            return Ok(());
        }
        at = obj
            .entry(part.to_string())
            .or_insert_with(|| Value::Object(Map::new()));
    }
    Err(bad("empty key"))
}

/// Checks a declaration's fields, naming the path of the first wrong one.
pub fn check_decl(value: &Value, context: &str) -> Result<PointDecl, ExperimentError> {
    serde_path_to_error::deserialize::<_, PointDecl>(value.clone()).map_err(|e| {
        ExperimentError::Field {
            context: context.to_string(),
            path: e.path().to_string(),
            problem: e.inner().to_string(),
        }
    })
}

/// All points of the experiment in a deterministic order: the sweep grid (keys in name order, the
/// last key varying fastest), then the explicit points, then the controllers.
pub fn expand(decl_json: &Value) -> Result<Vec<Point>, ExperimentError> {
    let base = check_decl(decl_json, "experiment")?;
    if base.controllers.is_empty() {
        return Err(ExperimentError::Field {
            context: "experiment".into(),
            path: "controllers".into(),
            problem: "expected at least one controller".into(),
        });
    }
    check_point_count(&base)?;
    let grid = sweep_grid(&base)?;
    let mut points = Vec::new();
    for g in &grid {
        let mut json = decl_json.clone();
        for (k, v) in g {
            set_path(&mut json, k, v.clone())?;
        }
        let context = if g.is_empty() {
            "experiment".to_string()
        } else {
            format!("point {}", describe(g))
        };
        let decl = check_decl(&json, &context)?;
        for c in &decl.controllers {
            // A controller's own settings: the point's declaration with them applied, checked again.
            let own = if c.set.is_empty() {
                decl.clone()
            } else {
                let mut json = json.clone();
                for (k, v) in &c.set {
                    set_path(&mut json, k, v.clone())?;
                }
                check_decl(&json, &format!("{context} for controller `{}`", c.label))?
            };
            for r in 0..own.repeats.max(1) {
                let mut values = g.clone();
                values.insert("controller".into(), Value::String(c.label.clone()));
                values.extend(c.set.clone());
                let mut d = own.clone();
                if own.repeats > 1 {
                    values.insert("repeat".into(), Value::from(r));
                    d.seed = own.seed.wrapping_add(r);
                }
                points.push(Point {
                    index: points.len(),
                    values,
                    decl: d,
                    controller: c.clone(),
                });
            }
        }
    }
    Ok(points)
}

/// Refuses a declaration whose points (the grid, its points entries, the controllers and the
/// repeats multiplied) are more than its `max_points`, or whose `max_points` is not positive.
fn check_point_count(base: &PointDecl) -> Result<(), ExperimentError> {
    // Counted before anything is built: the grid, its points entries, the controllers, repeats.
    let sizes: Vec<String> = base
        .sweep
        .iter()
        .map(|(k, v)| format!("{} of {k}", v.len()))
        .collect();
    let count = base.sweep.values().map(|v| v.len() as f64).product::<f64>()
        * base.points.len().max(1) as f64
        * base.controllers.len() as f64
        * base.repeats.max(1) as f64;
    if !(base.max_points.is_finite() && base.max_points >= 1.0) {
        return Err(ExperimentError::Field {
            context: "experiment".into(),
            path: "max_points".into(),
            problem: format!(
                "expected a positive number of points, found {}",
                base.max_points
            ),
        });
    }
    if count > base.max_points {
        return Err(ExperimentError::Field {
            context: "experiment".into(),
            path: "sweep".into(),
            problem: format!(
                "{count:.0} points ({}, {} points entries, {} controllers, {} repeats) against the limit of {} (`max_points`): sweep fewer values, or raise max_points if you mean it",
                if sizes.is_empty() {
                    "no sweep".to_string()
                } else {
                    sizes.join(" x ")
                },
                base.points.len().max(1),
                base.controllers.len(),
                base.repeats.max(1),
                base.max_points
            ),
        });
    }
    Ok(())
}

/// The swept values of every point before the controllers: the sweep's grid (keys in name order,
/// the last key varying fastest), each combined with every explicit points entry.
fn sweep_grid(base: &PointDecl) -> Result<Vec<BTreeMap<String, Value>>, ExperimentError> {
    let mut grid: Vec<BTreeMap<String, Value>> = vec![BTreeMap::new()];
    for (key, values) in &base.sweep {
        if values.is_empty() {
            return Err(ExperimentError::Field {
                context: "experiment".into(),
                path: format!("sweep.{key}"),
                problem: "expected a non-empty list".into(),
            });
        }
        grid = grid
            .into_iter()
            .flat_map(|g| {
                values.iter().map(move |v| {
                    let mut g = g.clone();
                    g.insert(key.clone(), v.clone());
                    g
                })
            })
            .collect();
    }
    if !base.points.is_empty() {
        grid = grid
            .into_iter()
            .flat_map(|g| {
                base.points.iter().map(move |p| {
                    let mut g = g.clone();
                    g.extend(p.clone());
                    g
                })
            })
            .collect();
    }
    Ok(grid)
}

/// `key=value, key=value` of a point's swept values.
pub fn describe(values: &BTreeMap<String, Value>) -> String {
    values
        .iter()
        .map(|(k, v)| match v {
            Value::String(s) => format!("{k}={s}"),
            other => format!("{k}={other}"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn decl() -> Value {
        json!({
            "name": "t",
            "motion": { "axis": "z", "amplitude_mm": 10.0, "frequency_hz": 0.5, "cycles": 1.0 },
            "controllers": [ { "label": "PID", "script": "pid" }, { "label": "FF", "script": "feedforward" } ],
            "sweep": { "motion.amplitude_mm": [10, 20, 40] },
        })
    }

    #[test]
    fn a_sweep_of_three_amplitudes_and_two_controllers_is_six_points_in_order() {
        let points = expand(&decl()).expect("valid");
        assert_eq!(points.len(), 6);
        let amps: Vec<_> = points.iter().map(|p| p.decl.motion.amplitude_mm).collect();
        assert_eq!(amps, [10.0, 10.0, 20.0, 20.0, 40.0, 40.0].map(Some));
        assert_eq!(points[3].controller.label, "FF");
        assert_eq!(points[3].values["controller"], json!("FF"));
        assert_eq!(points[5].index, 5);
    }

    #[test]
    fn set_edits_a_dotted_path_and_a_typo_names_the_field() {
        let mut d = decl();
        set_path(&mut d, "motion.cycles", parse_value("3")).expect("set");
        set_path(&mut d, "sweep.motion.amplitude_mm", parse_value("[60]")).expect("set");
        set_path(
            &mut d,
            "controllers.FF.params.mode",
            parse_value("full_rate"),
        )
        .expect("set");
        let points = expand(&d).expect("valid");
        assert_eq!(points.len(), 2);
        assert_eq!(points[0].decl.motion.cycles, 3.0);
        assert_eq!(points[1].controller.params["mode"], json!("full_rate"));
        set_path(&mut d, "motion.amplitud_mm", parse_value("1")).expect("set");
        let e = expand(&d).expect_err("typo");
        let text = e.to_string();
        assert!(
            text.contains("motion") && text.contains("amplitud_mm"),
            "{text}"
        );
        assert!(set_path(&mut decl(), "sweep.seed", parse_value("3")).is_err());
    }
}
