//! The results of an experiment as written to `results.json` and `summary.csv`, and merging shards.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

use super::ExperimentError;
use crate::record::{SliderSummary, write_atomic};

/// Version of `results.json`'s layout (README: "Experiment results").
/// 2: the dimensionless metrics end in `_ratio` (`harmonic_distortion_ratio`,
/// `raw_transverse_ratio`; schema 1 wrote `harmonic_distortion` and `transverse_ratio_raw`).
pub const RESULTS_SCHEMA_VERSION: u32 = 2;

/// One point's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// The point's position in the experiment's order (0-based).
    pub index: usize,
    /// The swept values that made the point, by dotted key; the controller's label under "controller".
    pub values: BTreeMap<String, Value>,
    /// Whether the point's run completed.
    pub status: crate::record::RunStatus,
    /// Why the point failed (its run could not be built or started, or it stopped early); none
    /// when completed.
    pub error: Option<String>,
    /// The window the figures cover (s of run time).
    pub window_s: [f64; 2],
    /// Following error and currents per slider over the window.
    pub sliders: Vec<SliderSummary>,
    /// Scalar metrics by name (SI or a fraction; the name carries the unit, `_ratio` or `_relative` for a fraction).
    pub metrics: BTreeMap<String, f64>,
}

/// Everything an experiment produced; the same for a run and for its merged shards.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// The layout's version, [`RESULTS_SCHEMA_VERSION`] when written.
    pub schema_version: u32,
    /// The experiment's name (its declaration's `name`).
    pub experiment: String,
    /// The experiment's title; empty when it declares none.
    pub title: String,
    /// The experiment file as given.
    pub source: String,
    /// Version of the simulator that produced it.
    pub sim_version: String,
    /// Hash of the declaration after `--set` (FNV-1a of its canonical JSON): shards and resumed runs
    /// must share it.
    pub declaration_hash: String,
    /// Points of the whole experiment, every shard's together.
    pub points_total: usize,
    /// `K/N` for a shard's results, absent for a whole (or merged) run.
    pub shard: Option<String>,
    /// The results of the points finished so far (run now, or completed and kept by `--resume`),
    /// sorted by index.
    pub points: Vec<PointResult>,
}

/// FNV-1a, 64 bits, of `bytes`, as 16 hex digits: stable across builds and machines.
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn output_error(path: &Path, problem: impl Into<super::PointFailure>) -> ExperimentError {
    ExperimentError::Output {
        file: path.display().to_string(),
        problem: problem.into(),
    }
}

/// Reads a `results.json`.
pub fn read_results(path: &Path) -> Result<Results, ExperimentError> {
    let text = sim_model::files::read_bounded(path, sim_model::files::MAX_RECORD_BYTES)
        .map_err(|e| output_error(path, e))?;
    // The version first, so that an older file is named as such rather than failing on a field.
    #[derive(Deserialize)]
    struct Version {
        schema_version: u32,
    }
    let version: Version = serde_json::from_str(&text).map_err(|e| output_error(path, e))?;
    if version.schema_version != RESULTS_SCHEMA_VERSION {
        return Err(output_error(
            path,
            format!(
                "expected results of schema {RESULTS_SCHEMA_VERSION}, found schema {}; run the experiment again with this sim (schema 2 renamed harmonic_distortion to harmonic_distortion_ratio and transverse_ratio_raw to raw_transverse_ratio)",
                version.schema_version
            ),
        ));
    }
    serde_json::from_str(&text).map_err(|e| output_error(path, e))
}

impl Results {
    /// Writes `results.json` and `summary.csv` into `dir`, each atomically.
    pub fn write(&self, dir: &Path) -> Result<(), ExperimentError> {
        std::fs::create_dir_all(dir).map_err(|e| output_error(dir, e))?;
        let json = serde_json::to_string_pretty(self).map_err(|e| output_error(dir, e))?;
        let path = dir.join("results.json");
        write_atomic(&path, format!("{json}\n").as_bytes()).map_err(|e| output_error(&path, e))?;
        let path = dir.join("summary.csv");
        write_atomic(&path, self.summary_csv().as_bytes()).map_err(|e| output_error(&path, e))
    }

    /// One row per point, the columns of [`crate::schema::summary_csv`]: its swept values,
    /// status, each slider's peak and RMS error, peak current and current-limit ticks, the
    /// metrics and the error; quoted where a label or a message needs it (RFC 4180).
    pub fn summary_csv(&self) -> String {
        let sorted = |names: Vec<String>| {
            let mut k = names;
            k.sort();
            k.dedup();
            k
        };
        let keys = sorted(
            self.points
                .iter()
                .flat_map(|p| p.values.keys().cloned())
                .collect(),
        );
        let metrics = sorted(
            self.points
                .iter()
                .flat_map(|p| p.metrics.keys().cloned())
                .collect(),
        );
        let mut header = Vec::new();
        for c in crate::schema::summary_csv() {
            match c.name {
                "<swept keys>" => header.extend(keys.iter().cloned()),
                "<metrics>" => header.extend(metrics.iter().cloned()),
                _ => header.extend(crate::schema::names(std::slice::from_ref(&c))),
            }
        }
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut rows = vec![header];
        for p in &self.points {
            let mut row = vec![p.index.to_string()];
            for k in &keys {
                row.push(match p.values.get(k) {
                    Some(Value::String(s)) => s.clone(),
                    Some(v) => v.to_string(),
                    None => String::new(),
                });
            }
            row.push(p.status.to_string());
            let per_slider = |f: &dyn Fn(&SliderSummary) -> String| -> Vec<String> {
                (0..6)
                    .map(|i| p.sliders.get(i).map(f).unwrap_or_default())
                    .collect()
            };
            row.extend(per_slider(&|s| format!("{:.6e}", s.peak_error_m)));
            row.extend(per_slider(&|s| format!("{:.6e}", s.rms_error_m)));
            row.extend(per_slider(&|s| format!("{:.6e}", s.peak_current_a)));
            row.extend(per_slider(&|s| s.current_limit_ticks.to_string()));
            for m in &metrics {
                row.push(
                    p.metrics
                        .get(m)
                        .map(|v| format!("{v:.9e}"))
                        .unwrap_or_default(),
                );
            }
            row.push(p.error.clone().unwrap_or_default());
            rows.push(row);
        }
        for row in rows {
            // Writing into memory cannot fail but for a row of another length, which the loop
            // above cannot make.
            w.write_record(&row).expect("a row of the header's length");
        }
        String::from_utf8(w.into_inner().expect("in memory")).expect("UTF-8 fields")
    }
}

/// Merges shard results into the results of the whole run: same declaration, every point once
/// (a point in two shards must agree), sorted by index, no shard mark.
pub fn merge(parts: &[Results]) -> Result<Results, ExperimentError> {
    let Some(first) = parts.first() else {
        return Err(ExperimentError::Options {
            problem: "merge: no results given".into(),
        });
    };
    let mut points: BTreeMap<usize, PointResult> = BTreeMap::new();
    for r in parts {
        if r.declaration_hash != first.declaration_hash || r.experiment != first.experiment {
            return Err(ExperimentError::Options {
                problem: format!(
                    "merge: `{}` (declaration {}) and `{}` (declaration {}) are not the same experiment",
                    first.experiment, first.declaration_hash, r.experiment, r.declaration_hash
                ),
            });
        }
        for p in &r.points {
            if points.get(&p.index).is_some_and(|old| old != p) {
                return Err(ExperimentError::Options {
                    problem: format!("merge: point {} differs between shards", p.index),
                });
            }
            points.insert(p.index, p.clone());
        }
    }
    let mut merged = first.clone();
    merged.shard = None;
    merged.points = points.into_values().collect();
    Ok(merged)
}
