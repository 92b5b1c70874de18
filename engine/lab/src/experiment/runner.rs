//! Checking and running an experiment's points.

use rayon::prelude::*;
use serde_json::{Map, Value};
use sim_model::{Axis, Motion};
use sim_plant::RigConfig;
use sim_plant::drive::DriveConfig;
use sim_plant::instruments::InstrumentsConfig;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use super::results::{PointResult, RESULTS_SCHEMA_VERSION, Results, fnv1a_hex, read_results};
use super::spec::{
    FigureKind, Point, PointDecl, TrajectoryKind, check_decl, describe, expand, parse_value,
    set_path,
};
use super::{ExperimentError, FigureY, Plotted, SeriesKind, report};
use crate::choice::ControllerChoice;
use crate::machine::RigSelection;
use crate::record::RunRecord;
use crate::run::{RunSpec, run_motion};
use sim_control::plan::Trajectory;

/// `K/N`: the K-th of N shards (1-based); a point belongs to shard (index mod N) + 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, 1 to `n`.
    pub k: usize,
    /// How many shards the experiment is split into.
    pub n: usize,
}

impl Shard {
    /// Reads `K/N` (`--shard`), with 1 <= K <= N.
    pub fn parse(text: &str) -> Result<Shard, ExperimentError> {
        let bad = || ExperimentError::Options {
            problem: format!("--shard: expected K/N with 1 <= K <= N, found `{text}`"),
        };
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (k, n) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || n == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// Whether the point of position `index` (0-based) belongs to this shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}

/// How to run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The output folder: `results.json`, `summary.csv` and, with `series`, `points/`.
    pub out: PathBuf,
    /// Only the points of this shard; all points when None.
    pub shard: Option<Shard>,
    /// Keep the finished points of a previous run of the same declaration in `out` and skip them.
    pub resume: bool,
    /// Worker threads; all cores when None.
    pub jobs: Option<usize>,
    /// Also write each point's time series to `out/points/pNNNN/`.
    pub series: bool,
}

/// What the runner tells its caller as it goes.
pub enum Progress<'a> {
    /// Before any point runs: what this run will do.
    Planned {
        /// Points of the whole experiment.
        total: usize,
        /// Points this run will run: those of its shard, less those kept.
        to_run: usize,
        /// Completed points of the shard kept from a previous run (`resume`).
        kept: usize,
    },
    /// A worker starts a point.
    Started {
        /// The point about to run.
        point: &'a Point,
    },
    /// A point has finished (completed or failed) and `results.json` has been rewritten with it.
    Finished {
        /// Points this run has finished so far, this one included.
        done: usize,
        /// Points this run runs in all.
        to_run: usize,
        /// The point's result, as written.
        result: &'a PointResult,
    },
}

/// Why a point's runner or its record's sink failed: their own error, kept whole (the point's
/// result and the experiment's error then say it in words).
pub type PointFailure = Box<dyn std::error::Error + Send + Sync>;

/// What is wrong with a point's declaration where no other part's error says it: the point's
/// failure ([`ExperimentError::Point`]) keeps it as its source.
#[derive(Debug, thiserror::Error)]
pub enum DeclError {
    /// A sine whose amplitude fields do not fit its axis (a translation's are in mm, a rotation's
    /// in degrees).
    #[error(
        "{path}: a {} (and no {})",
        if *rotation { "rotation takes amplitude_deg" } else { "translation takes amplitude_mm" },
        if *rotation { "amplitude_mm" } else { "amplitude_deg" }
    )]
    Amplitude {
        /// The sine's path: `motion` or `motion.extra_sines[k]`.
        path: String,
        /// Whether its axis is a rotation.
        rotation: bool,
    },
    /// A motion whose duration cannot be counted in its cycles.
    #[error(
        "motion: expected frequency_hz > 0 (the duration is counted in its cycles), cycles > 0 and discard_cycles >= 0, found frequency_hz = {frequency_hz}, cycles = {cycles}, discard_cycles = {discard_cycles}"
    )]
    Duration {
        /// The declared frequency (Hz).
        frequency_hz: f64,
        /// The declared cycles measured.
        cycles: f64,
        /// The declared cycles run first and left out.
        discard_cycles: f64,
    },
    /// A tick limit that is not a whole number from 1 to 1e15.
    #[error("max_ticks: expected a whole number of ticks from 1 to 1e15, found {0}")]
    MaxTicks(f64),
    /// A table of overrides (`drive`, `instruments`, `rig_overrides`) that does not fit the
    /// fields it overrides.
    #[error("{path}: {source}")]
    Overrides {
        /// The field's dotted path, e.g. `drive.current_peak_a`.
        path: String,
        /// The JSON error, as serde gives it.
        #[source]
        source: serde_json::Error,
    },
    /// A setting whose own check refused it (`servo_period_s`).
    #[error("{path}: {source}")]
    Setting {
        /// The declaration's field.
        path: &'static str,
        /// The check's error.
        #[source]
        source: crate::LabError,
    },
    /// A point naming a controller the experiment did not compile (a bug: every point's is).
    #[error("controller `{0}` was not compiled with the experiment")]
    NotCompiled(String),
}

/// What makes a point's run from its spec in [`Experiment::run_on`].
pub type PointRunner<'a> = dyn Fn(&RunSpec) -> Result<RunRecord, PointFailure> + Sync + 'a;

/// What [`Experiment::run_with`] hands each point's record to.
pub type RecordSink<'a> =
    dyn Fn(&Point, &RunSpec, &RunRecord) -> Result<(), PointFailure> + Sync + 'a;

/// A loaded experiment: its declaration (after `--set`), its points, its controllers compiled once.
pub struct Experiment {
    /// Where the declaration came from (the script's path as given to [`Experiment::load`]), for
    /// messages and `results.json`.
    pub source: String,
    /// The declaration (the JSON of `experiment()`) with the `--set` edits applied.
    pub declaration: Value,
    /// The declaration checked, before the sweep: the fields every point starts from.
    pub base: PointDecl,
    /// Every point, in the experiment's deterministic order ([`expand`]).
    pub points: Vec<Point>,
    /// FNV-1a of the declaration's JSON text: the `declaration_hash` that `--resume` and `merge`
    /// compare.
    pub hash: String,
    controllers: BTreeMap<String, ControllerChoice>,
}

impl Experiment {
    /// Each controller the experiment names, with the file it was compiled from (a path, or
    /// `scripts/NAME.rhai (built in)`; the shipped-file rule: [`sim_model::files::local_copy`]).
    pub fn controller_files(&self) -> Vec<(String, String)> {
        self.controllers
            .iter()
            .map(|(spec, c)| (spec.clone(), c.name()))
            .collect()
    }
}

/// Most Monte Carlo trials a point's budget may ask for: a million (GUM S1's figure for two
/// significant digits) take about a second per point.
const MAX_TRIALS: usize = 1_000_000;

/// A declaration's tick limit as a count: a positive whole number.
fn max_ticks(v: f64) -> Result<usize, DeclError> {
    if v.is_finite() && v >= 1.0 && v.fract() == 0.0 && v <= 1e15 {
        Ok(v as usize)
    } else {
        Err(DeclError::MaxTicks(v))
    }
}

/// `params.NAME` (from `--set` or a sweep) goes to every controller that declares NAME: a name
/// that none of the experiment's controllers declares is a mistake (a misspelling would
/// otherwise change nothing, silently), refused with the names they do declare.
fn check_shared_params(
    points: &[Point],
    controllers: &BTreeMap<String, ControllerChoice>,
    sets: &[String],
    source: &str,
) -> Result<(), ExperimentError> {
    let mut declared = std::collections::BTreeSet::new();
    for choice in controllers.values() {
        declared.extend(choice.defaults()?.0.into_keys());
    }
    let shared = points
        .iter()
        .flat_map(|p| p.controller.params.keys())
        .filter_map(|k| k.strip_prefix('?'));
    for name in shared {
        if declared.contains(name) {
            continue;
        }
        let key = format!("params.{name}");
        let problem = format!(
            "no controller of this experiment declares a parameter `{name}`; theirs are: {}",
            declared.iter().cloned().collect::<Vec<_>>().join(", ")
        );
        let from_set = sets
            .iter()
            .any(|s| s.split_once('=').is_some_and(|(k, _)| k.trim() == key));
        return Err(if from_set {
            ExperimentError::Set { key, problem }
        } else {
            ExperimentError::Field {
                context: source.to_string(),
                path: format!("sweep.{key}"),
                problem,
            }
        });
    }
    Ok(())
}

/// Checks a declaration's report: the Monte Carlo trials in range, the conditions' limits
/// positive, and every controller label a paper_table2 report names among `controllers`.
/// A calibration's certificate reads each point's axis and frequency from its swept values
/// ([`super::calibration_rows`]): a point without them would be left out of the certificate
/// silently, so such a declaration is refused, naming the key and the point.
fn check_calibration_points(points: &[Point], source: &str) -> Result<(), ExperimentError> {
    for key in ["motion.axis", "motion.frequency_hz"] {
        if let Some(p) = points.iter().find(|p| !p.values.contains_key(key)) {
            return Err(ExperimentError::Field {
                context: source.to_string(),
                path: "sweep".into(),
                problem: format!(
                    "a calibration report reads each point's `{key}` from the sweep or the points, and point {} has none: sweep it (a list of one value will do)",
                    p.index
                ),
            });
        }
    }
    Ok(())
}

fn check_report(
    r: &super::spec::ReportSpec,
    controllers: &[super::spec::ControllerSpec],
    source: &str,
) -> Result<(), ExperimentError> {
    let field = |path: &str, problem: String| ExperimentError::Field {
        context: source.to_string(),
        path: path.to_string(),
        problem,
    };
    if let Some(n) = r.trials
        && !(1..=MAX_TRIALS).contains(&n)
    {
        return Err(field(
            "report.trials",
            format!("expected 1 to {MAX_TRIALS} Monte Carlo trials per point, found {n}"),
        ));
    }
    let c = &r.conditions;
    for (name, v) in [
        ("max_distortion", c.max_distortion),
        ("max_transverse", c.max_transverse),
        ("max_noise", c.max_noise),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(field(
                &format!("report.conditions.{name}"),
                format!("expected a positive fraction, found {v}"),
            ));
        }
    }
    let labels: Vec<&str> = controllers.iter().map(|c| c.label.as_str()).collect();
    let named: Vec<&String> = if r.kind == super::spec::ReportKind::PaperTable2 {
        let contrast = r
            .contrast
            .iter()
            .flat_map(|c| std::iter::once(&c.baseline).chain(&c.compare));
        std::iter::once(&r.baseline)
            .chain(&r.compare)
            .chain(contrast)
            .collect()
    } else {
        Vec::new()
    };
    for l in named {
        if !labels.contains(&l.as_str()) {
            return Err(field(
                "report",
                format!(
                    "no controller labelled `{l}`; the labels are: {}",
                    labels.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

fn point_error(p: &Point, problem: impl Into<PointFailure>) -> ExperimentError {
    ExperimentError::Point {
        context: format!("point {} ({})", p.index, describe(&p.values)),
        problem: problem.into(),
    }
}

/// A parameter value of the declaration as an override: a JSON number or boolean keeps its type;
/// a string is read as the parameter's kind, as a `--set` value is (`"paper"`, or `"2e5"` for a
/// number); anything else is written out and refused by the kind it does not match.
fn param_override(name: &str, v: &Value) -> sim_control::Override {
    use sim_control::{Override, OverrideValue, Param};
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) => Override::typed(name, Param::Number(x)),
            None => Override {
                name: name.to_string(),
                value: OverrideValue::Written(n.to_string()),
            },
        },
        Value::Bool(b) => Override::typed(name, Param::Bool(*b)),
        Value::String(s) => Override {
            name: name.to_string(),
            value: OverrideValue::Written(s.clone()),
        },
        other => Override {
            name: name.to_string(),
            value: OverrideValue::Written(other.to_string()),
        },
    }
}

/// `base` with `overrides` merged in, recursively (maps merge, anything else replaces).
fn merge_json(base: &mut Value, overrides: &Map<String, Value>) {
    if let Value::Object(b) = base {
        for (k, v) in overrides {
            match (b.get_mut(k), v) {
                (Some(old @ Value::Object(_)), Value::Object(o)) => merge_json(old, o),
                _ => {
                    b.insert(k.clone(), v.clone());
                }
            }
        }
    }
}

/// `base` (a configuration) with the declaration's table `overrides` of field `what` merged in.
fn merged<T: serde::Serialize + serde::de::DeserializeOwned>(
    base: &T,
    overrides: &Map<String, Value>,
    what: &str,
) -> Result<T, DeclError> {
    let mut v = serde_json::to_value(base).map_err(|source| DeclError::Overrides {
        path: what.to_string(),
        source,
    })?;
    merge_json(&mut v, overrides);
    serde_path_to_error::deserialize(v).map_err(|e| DeclError::Overrides {
        path: format!("{what}.{}", e.path()),
        source: e.into_inner(),
    })
}

impl Experiment {
    /// Monte Carlo trials per point of the calibration budget.
    pub fn trials(&self) -> usize {
        self.base
            .report
            .as_ref()
            .and_then(|r| r.trials)
            .unwrap_or(crate::calibration::DEFAULT_TRIALS)
    }

    /// Loads an experiment script and applies `--set key=value` edits.
    pub fn load(path: &Path, sets: &[String]) -> Result<Experiment, ExperimentError> {
        let json = sim_script::load_experiment(path)?;
        Experiment::from_declaration(&path.display().to_string(), json, sets)
    }

    /// An experiment from its declaration (the JSON of `experiment()`).
    pub fn from_declaration(
        source: &str,
        mut declaration: Value,
        sets: &[String],
    ) -> Result<Experiment, ExperimentError> {
        for s in sets {
            let (k, v) = s.split_once('=').ok_or_else(|| ExperimentError::Set {
                key: s.clone(),
                problem: "expected key=value".into(),
            })?;
            set_path(&mut declaration, k.trim(), parse_value(v.trim()))?;
        }
        for s in sets {
            let key = s.split_once('=').map_or(s.as_str(), |(k, _)| k).trim();
            overridden_set(&declaration, key)?;
        }
        let base = check_decl(&declaration, source)?;
        let field = |path: &str, problem: String| ExperimentError::Field {
            context: source.to_string(),
            path: path.to_string(),
            problem,
        };
        // The name is the output folder under out/: one plain component, never a path out of it.
        let name_ok = !base.name.is_empty()
            && base.name != "."
            && base.name != ".."
            && base
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
        if !name_ok {
            return Err(field(
                "name",
                format!(
                    "expected a folder name of letters, digits, '-', '_' and '.' (it names out/<name>/), found {:?}",
                    base.name
                ),
            ));
        }
        // Labels name the points, their series and the report's columns: one controller each.
        for (i, c) in base.controllers.iter().enumerate() {
            if let Some(j) = base.controllers[..i]
                .iter()
                .position(|d| d.label == c.label)
            {
                return Err(field(
                    &format!("controllers[{i}].label"),
                    format!(
                        "`{}` is the label of controllers[{j}] too: each controller needs its own",
                        c.label
                    ),
                ));
            }
        }
        if let Some(r) = &base.report {
            check_report(r, &base.controllers, source)?;
        }
        let points = expand(&declaration)?;
        if base
            .report
            .as_ref()
            .is_some_and(|r| r.kind == super::spec::ReportKind::Calibration)
        {
            check_calibration_points(&points, source)?;
        }
        check_figures(&base.figures, &points, source)?;
        let mut controllers = BTreeMap::new();
        for c in &base.controllers {
            if !controllers.contains_key(&c.script) {
                controllers.insert(c.script.clone(), ControllerChoice::parse(&c.script)?);
            }
        }
        check_shared_params(&points, &controllers, sets, source)?;
        let hash = fnv1a_hex(declaration.to_string().as_bytes());
        Ok(Experiment {
            source: source.to_string(),
            declaration,
            base,
            points,
            hash,
            controllers,
        })
    }

    /// The complete run of point `p`, checked: platform, motion (reach and limits), controller and
    /// parameters, drive and instruments.
    pub fn run_spec(&self, p: &Point) -> Result<RunSpec, ExperimentError> {
        let d = &p.decl;
        let err = |e: PointFailure| point_error(p, e);
        let selection = RigSelection {
            rig: d.rig.clone(),
            off: d.rig_off.clone(),
            only: d.rig_only.clone(),
            overrides: serde_json::from_value(Value::Object(d.rig_overrides.clone())).map_err(
                |source| {
                    err(DeclError::Overrides {
                        path: "rig_overrides".into(),
                        source,
                    }
                    .into())
                },
            )?,
        };
        let machine = selection.machine().map_err(|e| err(e.into()))?;
        let platform =
            crate::machine::drawing(d.platform.as_deref().map(Path::new), &machine, d.payload_kg)
                .map_err(|e| err(e.into()))?;
        let m = &d.motion;
        let axis = m.axis;
        let amplitude = main_amplitude(m).map_err(|e| err(e.into()))?;
        // A duration given in cycles needs a frequency: this is the declaration's rule, not the
        // motion's (which `check_motion` applies to every run, 0 Hz included).
        if !(m.frequency_hz > 0.0 && m.cycles > 0.0 && m.discard_cycles >= 0.0) {
            return Err(err(DeclError::Duration {
                frequency_hz: m.frequency_hz,
                cycles: m.cycles,
                discard_cycles: m.discard_cycles,
            }
            .into()));
        }
        let mut motion = Motion::sine(
            platform.home(),
            axis,
            amplitude,
            m.frequency_hz,
            m.phase_deg.to_radians(),
        );
        for (k, x) in m.extra_sines.iter().enumerate() {
            motion
                .sines
                .push(extra_sine(x, k).map_err(|e| err(e.into()))?);
        }
        let duration_s = (m.cycles + m.discard_cycles) / m.frequency_hz;
        let mut rig = RigConfig::default_for(&platform).map_err(|e| err(e.into()))?;
        rig.plant = d.plant;
        rig.seed = d.seed;
        rig.machine = Arc::new(machine);
        rig.calibration_instruments = d.calibration_instruments;
        rig.settings = crate::run::servo_settings(d.servo_period_s).map_err(|source| {
            err(DeclError::Setting {
                path: "servo_period_s",
                source,
            }
            .into())
        })?;
        let backend = d.backend;
        rig.drive = merged(&DriveConfig::from_platform(&platform), &d.drive, "drive")
            .map_err(|e| err(e.into()))?;
        rig.drive.validate().map_err(|e| err(e.into()))?;
        if let Some(file) = &d.instruments_file {
            rig.instruments =
                InstrumentsConfig::load(Path::new(file)).map_err(|e| err(e.into()))?;
            rig.instruments_source = file.clone();
        }
        rig.instruments = instruments_for(&rig.instruments, d, axis).map_err(err)?;
        let choice = self
            .controllers
            .get(&p.controller.script)
            .cloned()
            .ok_or_else(|| err(DeclError::NotCompiled(p.controller.script.clone()).into()))?;
        let declared = choice.defaults().map_err(|e| err(e.into()))?;
        let mut overrides = Vec::new();
        for (k, v) in &p.controller.params {
            match k.strip_prefix('?') {
                // `params.NAME` from a sweep or --set: for the controllers that declare it.
                Some(name) if !declared.0.contains_key(name) => {}
                Some(name) => overrides.push(param_override(name, v)),
                None => overrides.push(param_override(k, v)),
            }
        }
        let spec = RunSpec {
            motion_label: format!(
                "{} {} {} Hz",
                m.axis.name(),
                amplitude_label(m),
                m.frequency_hz
            ),
            platform: platform.into(),
            motion,
            duration_s,
            hold_s: d.hold_s,
            discard_s: m.discard_cycles / m.frequency_hz,
            controller: choice,
            overrides,
            trajectory: point_trajectory(d),
            rig,
            backend,
            max_ticks: max_ticks(d.max_ticks).map_err(|e| err(e.into()))?,
        };
        Ok(spec)
    }

    /// The work of the points: how many servo ticks they take in all and the simulated time (s),
    /// from their declarations (hold and motion over the servo period), as an estimate before
    /// anything runs.
    pub fn work(&self) -> (f64, f64) {
        self.points.iter().fold((0.0, 0.0), |(ticks, seconds), p| {
            let d = &p.decl;
            let s = d.hold_s + (d.motion.cycles + d.motion.discard_cycles) / d.motion.frequency_hz;
            (ticks + s / d.servo_period_s, seconds + s)
        })
    }

    /// Checks every point without running it: the run's spec, the motion against the platform's
    /// limits, the controller with its parameters (compiled and initialised). One line per point.
    pub fn check(&self) -> Vec<Result<String, ExperimentError>> {
        self.points
            .par_iter()
            .map(|p| {
                let spec = self.run_spec(p)?;
                let dt = spec.rig.settings.rapier.dt_s;
                // What every run does before it starts: the checks, the controller built.
                crate::run::Prepared::new(&spec, dt).map_err(|e| point_error(p, e))?;
                Ok(format!(
                    "{:>4}  {:<24} {:<28} {} s (hold {} s, discard {:.3} s)",
                    p.index,
                    p.controller.label,
                    spec.motion_label,
                    // Rounded to the nanosecond: 0.1 + 0.2 s is 0.3 s, not 0.30000000000000004.
                    ((spec.hold_s + spec.duration_s) * 1e9).round() / 1e9,
                    spec.hold_s,
                    spec.discard_s
                ))
            })
            .collect()
    }

    /// Runs the points (of the shard, if any; not those kept from a previous run with `resume`),
    /// in parallel, writing `results.json` and `summary.csv` after every point.
    pub fn run(
        &self,
        opts: &RunOptions,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<Results, ExperimentError> {
        self.run_with(opts, progress, &|_, _, _| Ok(()))
    }

    /// As [`Experiment::run`], handing each point's whole record to `on_record` as soon as the
    /// point has run (from the worker thread that ran it), for outputs that need the time series:
    /// recordings, time-series figures. An error from `on_record` stops the run like a failed write.
    pub fn run_with(
        &self,
        opts: &RunOptions,
        progress: &(dyn Fn(Progress) + Sync),
        on_record: &RecordSink<'_>,
    ) -> Result<Results, ExperimentError> {
        self.run_on(opts, progress, on_record, &|spec| {
            run_motion(spec).map_err(PointFailure::from)
        })
    }

    /// As [`Experiment::run_with`], with each point's run made by `runner` instead of the
    /// simulated rig: the EtherCAT rig's runs (`sim exp --backend ethercat --arm`), one at a time
    /// (`jobs` 1). An error from `runner` is the point's failure.
    pub fn run_on(
        &self,
        opts: &RunOptions,
        progress: &(dyn Fn(Progress) + Sync),
        on_record: &RecordSink<'_>,
        runner: &PointRunner<'_>,
    ) -> Result<Results, ExperimentError> {
        let failures: Vec<String> = self
            .check()
            .into_iter()
            .filter_map(|r| r.err().map(|e| e.to_string()))
            .collect();
        if !failures.is_empty() {
            return Err(ExperimentError::Options {
                problem: format!(
                    "{} of {} points cannot run, nothing was run:\n  {}",
                    failures.len(),
                    self.points.len(),
                    failures.join("\n  ")
                ),
            });
        }
        let mut kept = Vec::new();
        let previous = opts.out.join("results.json");
        if opts.resume && previous.exists() {
            let old = read_results(&previous)?;
            if old.declaration_hash != self.hash {
                return Err(ExperimentError::Options {
                    problem: format!(
                        "--resume: {} is from another declaration ({} here, {} there); drop --resume or use another --out",
                        previous.display(),
                        self.hash,
                        old.declaration_hash
                    ),
                });
            }
            kept = old
                .points
                .into_iter()
                .filter(|p| p.status.is_completed())
                .collect();
        }
        let selected: Vec<&Point> = self
            .points
            .iter()
            .filter(|p| opts.shard.is_none_or(|s| s.contains(p.index)))
            .filter(|p| !kept.iter().any(|k| k.index == p.index))
            .collect();
        kept.retain(|k| opts.shard.is_none_or(|s| s.contains(k.index)));
        progress(Progress::Planned {
            total: self.points.len(),
            to_run: selected.len(),
            kept: kept.len(),
        });
        let results = Mutex::new(Results {
            schema_version: RESULTS_SCHEMA_VERSION,
            experiment: self.base.name.clone(),
            title: self.base.title.clone(),
            source: self.source.clone(),
            sim_version: env!("CARGO_PKG_VERSION").to_string(),
            declaration_hash: self.hash.clone(),
            points_total: self.points.len(),
            shard: opts.shard.map(|s| format!("{}/{}", s.k, s.n)),
            points: kept,
        });
        results.lock().map_err(|_| poisoned())?.write(&opts.out)?;
        let done = std::sync::atomic::AtomicUsize::new(0);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(opts.jobs.unwrap_or(0))
            .build()
            .map_err(|e| ExperimentError::Options {
                problem: e.to_string(),
            })?;
        let outcome: Result<(), ExperimentError> = pool.install(|| {
            selected.par_iter().try_for_each(|p| {
                progress(Progress::Started { point: p });
                let result = self.run_point(p, opts, on_record, runner)?;
                let mut r = results.lock().map_err(|_| poisoned())?;
                r.points.push(result.clone());
                r.points.sort_by_key(|x| x.index);
                r.write(&opts.out)?;
                let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                progress(Progress::Finished {
                    done: n,
                    to_run: selected.len(),
                    result: &result,
                });
                Ok(())
            })
        });
        outcome?;
        results.into_inner().map_err(|_| poisoned())
    }

    /// Runs one point; a point that fails while running is a failed result, not an error.
    fn run_point(
        &self,
        p: &Point,
        opts: &RunOptions,
        on_record: &RecordSink<'_>,
        runner: &PointRunner<'_>,
    ) -> Result<PointResult, ExperimentError> {
        let failed = |e: String| PointResult {
            index: p.index,
            values: p.values.clone(),
            status: crate::RunStatus::Failed,
            error: Some(e),
            window_s: [0.0, 0.0],
            sliders: Vec::new(),
            metrics: BTreeMap::new(),
        };
        let spec = match self.run_spec(p) {
            Ok(s) => s,
            Err(e) => return Ok(failed(e.to_string())),
        };
        let record = match runner(&spec) {
            Ok(r) => r,
            Err(e) => return Ok(failed(e.to_string())),
        };
        if opts.series {
            let dir = opts.out.join("points").join(format!("p{:04}", p.index));
            record.write(&dir).map_err(|e| ExperimentError::Output {
                file: dir.display().to_string(),
                problem: e.into(),
            })?;
        }
        on_record(p, &spec, &record).map_err(|problem| ExperimentError::Output {
            file: format!("the outputs of point {}", p.index),
            problem,
        })?;
        let s = &record.summary;
        Ok(PointResult {
            index: p.index,
            values: p.values.clone(),
            status: s.status,
            error: s.error.clone(),
            window_s: s.window_s,
            sliders: s.sliders.clone(),
            metrics: report::point_metrics(&spec, &record, self.trials()),
        })
    }
}

/// A declared figure's fields against the points: the keys the points have, and the path an
/// error names (`figures[i].<field>` of the declaration in `source`).
struct FigureFields<'a> {
    source: &'a str,
    /// The figure's position in the declaration's `figures`.
    index: usize,
    /// The keys the points have values for.
    keys: &'a std::collections::BTreeSet<&'a str>,
    /// The same keys as a comma-separated list, for the error messages.
    known: &'a str,
}

impl FigureFields<'_> {
    /// The error of the figure's field `name`.
    fn field(&self, name: &str, problem: String) -> ExperimentError {
        ExperimentError::Field {
            context: self.source.to_string(),
            path: format!("figures[{}].{name}", self.index),
            problem,
        }
    }

    /// Refuses a field `name` whose key `k` no point has a value for.
    fn key(&self, name: &str, k: &str) -> Result<(), ExperimentError> {
        let known = self.known;
        if self.keys.contains(k) {
            Ok(())
        } else {
            Err(self.field(
                name,
                format!("no point has a value `{k}`; the swept keys are: {known}"),
            ))
        }
    }

    /// Refuses a field `name` plotting a cross-axis term when the points do not sweep the excited
    /// axis `motion.axis`, which the term is relative to.
    fn plotted(&self, name: &str, q: &Plotted) -> Result<(), ExperimentError> {
        if q.is_cross_axis() && !self.keys.contains("motion.axis") {
            let known = self.known;
            return Err(self.field(
                name,
                format!(
                    "`{q}` is a cross-axis term relative to the excited axis, so the points must sweep `motion.axis`; the swept keys are: {known}"
                ),
            ));
        }
        Ok(())
    }

    /// The quantity of each point a metric or bars figure `f` plots; a time series is refused.
    fn point_y<'f>(&self, f: &'f super::spec::FigureSpec) -> Result<&'f Plotted, ExperimentError> {
        match &f.y {
            FigureY::Point(q) => Ok(q),
            FigureY::Series(k) => Err(self.field(
                "y",
                format!(
                    "a \"{}\" figure plots a quantity of each point; `{}` is a time series, which a figure of kind \"series\" draws",
                    f.kind.name(),
                    k.name()
                ),
            )),
        }
    }

    /// Refuses what only a metric figure draws (`error`, `reference`, `paper`) in a figure of
    /// another kind.
    fn metric_only(&self, f: &super::spec::FigureSpec) -> Result<(), ExperimentError> {
        let set = [
            ("error", f.error.is_some()),
            ("reference", f.reference.is_some()),
            ("paper", f.paper.is_some()),
        ];
        match set.iter().find(|(_, on)| *on) {
            Some((name, _)) if f.kind != FigureKind::Metric => Err(self.field(
                name,
                format!(
                    "only a \"metric\" figure draws `{name}`, not \"{}\"",
                    f.kind.name()
                ),
            )),
            _ => Ok(()),
        }
    }

    /// A metric figure's `y`, `error`, `reference` and `paper` against each other: a quantity
    /// per channel beside a `y` per channel only, the paper's data of the quantity and keys they
    /// are of.
    fn metric_figure(&self, f: &super::spec::FigureSpec) -> Result<(), ExperimentError> {
        let y = self.point_y(f)?;
        self.plotted("y", y)?;
        for (name, m) in [("error", &f.error), ("reference", &f.reference)] {
            if let Some(m) = m {
                if m.is_per_channel() && !y.is_per_channel() {
                    return Err(self.field(
                        name,
                        format!(
                            "`{m}` is a quantity per channel (`<c>`), which needs a `y` per channel; `y` is `{y}`"
                        ),
                    ));
                }
                self.plotted(name, m)?;
            }
        }
        let Some(paper) = f.paper else {
            return Ok(());
        };
        let (q, x, panel) = paper.axes();
        if (y, f.x.as_str(), f.panel.as_deref()) == (&Plotted::One(q), x, panel) {
            return Ok(());
        }
        let per = |p: Option<&str>| p.map(|p| format!(" per {p}")).unwrap_or_default();
        Err(self.field(
            "paper",
            format!(
                "the paper's {paper:?} is {q} against {x}{}; this figure plots {y} against {}{}",
                per(panel),
                f.x,
                per(f.panel.as_deref())
            ),
        ))
    }
}

/// Checks the declared figures against the points: known kinds and metrics, keys that the points
/// have. A figure whose `where` selects no point is not an error (a `--set` may have narrowed the
/// sweep): `sim exp` skips it and says so.
fn check_figures(
    figures: &[super::spec::FigureSpec],
    points: &[Point],
    source: &str,
) -> Result<(), ExperimentError> {
    let keys: std::collections::BTreeSet<&str> = points
        .iter()
        .flat_map(|p| p.values.keys().map(String::as_str))
        .collect();
    let known = keys.iter().copied().collect::<Vec<_>>().join(", ");
    for (i, f) in figures.iter().enumerate() {
        let check = FigureFields {
            source,
            index: i,
            keys: &keys,
            known: &known,
        };
        match f.kind {
            FigureKind::Bars => {
                check.key("x", &f.x)?;
                let y = check.point_y(f)?;
                if y.is_per_channel() {
                    return Err(check.field(
                        "y",
                        "only a \"metric\" figure draws a series per channel (`<c>`)".into(),
                    ));
                }
                check.plotted("y", y)?;
            }
            FigureKind::Metric => {
                check.key("x", &f.x)?;
                check.metric_figure(f)?;
            }
            FigureKind::Series => {
                if let FigureY::Point(q) = &f.y {
                    return Err(check.field(
                        "y",
                        format!(
                            "a \"series\" figure draws a time series of each slider ({}); `{q}` is a quantity of each point, which a figure of kind \"metric\" or \"bars\" plots",
                            SeriesKind::names().join(", ")
                        ),
                    ));
                }
            }
        }
        check.metric_only(f)?;
        for k in &f.series {
            check.key("series", k)?;
        }
        if let Some(k) = &f.panel {
            check.key("panel", k)?;
        }
        for k in f.filter.keys() {
            check.key("where", k)?;
        }
    }
    Ok(())
}

fn poisoned() -> ExperimentError {
    ExperimentError::Options {
        problem: "a worker panicked while recording a result".into(),
    }
}

/// The amplitude in SI of a sine on `axis` from its declared fields, or why they do not fit its
/// axis (`path` names the sine).
fn amplitude_si(
    axis: Axis,
    mm: Option<f64>,
    deg: Option<f64>,
    path: impl FnOnce() -> String,
) -> Result<f64, DeclError> {
    match (axis.is_rotation(), mm, deg) {
        (false, Some(mm), None) => Ok(mm * 1e-3),
        (true, None, Some(deg)) => Ok(deg.to_radians()),
        (rotation, _, _) => Err(DeclError::Amplitude {
            path: path(),
            rotation,
        }),
    }
}

/// Extra sine `k` of a motion, its amplitude in SI.
fn extra_sine(x: &super::spec::SineSpec, k: usize) -> Result<sim_model::motion::Sine, DeclError> {
    let axis = x.axis;
    let amplitude = amplitude_si(axis, x.amplitude_mm, x.amplitude_deg, || {
        format!("motion.extra_sines[{k}]")
    })?;
    // Its values are checked with the whole motion's (`check_motion`), as any motion's are.
    Ok(sim_model::motion::Sine {
        axis,
        amplitude,
        freq_hz: x.frequency_hz,
        phase_rad: x.phase_deg.to_radians(),
    })
}

/// The amplitude of a motion's main sine in SI (m for a translation, rad for a rotation), or why
/// the declaration's amplitude fields do not fit its axis.
fn main_amplitude(m: &super::spec::MotionSpec) -> Result<f64, DeclError> {
    amplitude_si(m.axis, m.amplitude_mm, m.amplitude_deg, || "motion".into())
}

/// The servo's reference from a point's declaration: the motion itself, or splines over segments
/// of `segment_ms`, whose time is checked with the rest of the run ([`crate::run::Prepared::new`]).
fn point_trajectory(d: &PointDecl) -> Trajectory {
    match d.trajectory {
        TrajectoryKind::Exact => Trajectory::Exact,
        TrajectoryKind::Spline1 => Trajectory::Spline1 {
            segment_s: d.segment_ms * 1e-3,
        },
    }
}

fn amplitude_label(m: &super::spec::MotionSpec) -> String {
    if !m.extra_sines.is_empty() {
        return format!("multisine of {} sines", m.extra_sines.len() + 1);
    }
    match (m.amplitude_mm, m.amplitude_deg) {
        (Some(mm), _) => format!("{mm} mm"),
        (_, Some(deg)) => format!("{deg} deg"),
        _ => "?".into(),
    }
}

/// The instruments of a point: the file's, with the declaration's overrides, the noise switched off
/// when asked, and the interferometer's beam along the excitation axis for a translation (a
/// calibration lab aims its laser along the axis it calibrates).
fn instruments_for(
    base: &InstrumentsConfig,
    d: &PointDecl,
    axis: Axis,
) -> Result<InstrumentsConfig, PointFailure> {
    let mut cfg = base.clone();
    if !axis.is_rotation() {
        let mut beam = [0.0; 3];
        beam[axis.index()] = 1.0;
        cfg.interferometer.axis_in_base = beam;
    }
    let mut cfg: InstrumentsConfig = merged(&cfg, &d.instruments, "instruments")?;
    if !d.noise {
        cfg.accelerometer.noise_std_v = 0.0;
        cfg.interferometer.quadrature_noise_std = 0.0;
    }
    cfg.validate("experiment instruments")?;
    Ok(cfg)
}

/// Refuses a `--set` of a key that the experiment's sweep, its points or a controller's own `set`
/// replace at every point they cover: the set would be silently lost there (`--set payload_kg=5`
/// on an experiment sweeping payload_kg over [0, 5] still ran both).
fn overridden_set(declaration: &Value, key: &str) -> Result<(), ExperimentError> {
    if key == "sweep" || key == "points" || key.starts_with("sweep.") || key.starts_with("points") {
        return Ok(());
    }
    let refuse = |by: String, fix: String| {
        Err(ExperimentError::Set {
            key: key.to_string(),
            problem: format!("{by} replaces it at its points, so this --set would be lost; {fix}"),
        })
    };
    if let Some(v) = declaration.get("sweep").and_then(|s| s.get(key)) {
        return refuse(
            format!("the experiment's sweep (sweep.{key} = {v})"),
            format!("set sweep.{key}=[...] to sweep other values"),
        );
    }
    if let Some(points) = declaration.get("points").and_then(Value::as_array)
        && let Some(i) = points.iter().position(|p| p.get(key).is_some())
    {
        return refuse(
            format!("the experiment's point {i} (points[{i}].{key})"),
            "set points=[...] to run other points".into(),
        );
    }
    if let Some(cs) = declaration.get("controllers").and_then(Value::as_array) {
        for c in cs {
            if let Some(v) = c.get("set").and_then(|s| s.get(key)) {
                let label = c.get("label").and_then(Value::as_str).unwrap_or("?");
                return refuse(
                    format!("controller `{label}`'s own set ({key} = {v})"),
                    format!("set controllers.{label}.set.{key}=... to change it there"),
                );
            }
        }
    }
    Ok(())
}
