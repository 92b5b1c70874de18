//! Rerun recordings of runs: the mechanism in 3D and the time series, on a simulated-time timeline.
//!
//! Owns turning a finished run ([`sim_lab::RunRecord`]) into an `.rrd` file the rerun viewer
//! (0.36.x) opens, and reading such a file back ([`read_back`]) to check what it holds. It knows
//! the platform description (for the geometry) and the rig's instrument configuration (where the
//! interferometer and the accelerometer sit); it runs nothing and parses no command line.
//!
//! One file can hold several runs, each under its own root entity (`run` for `sim run`,
//! `points/p0003` for an experiment point). Under a root:
//!
//! - `world`: view coordinates (right-handed, z up); `world/base` is the base frame (NOTATION.md),
//!   with the static `outline`, `rails` and `interferometer` (beam and +s axis) below it;
//! - `world/base/sliders/<i>` and `world/base/legs/<i>` (i = 1..6): each slider's box on its rail
//!   and each leg from the slider's ball joint to the platform's, in the base frame, per decimated
//!   tick;
//! - `world/base/platform`: the platform pose (a `Transform3D`, platform frame to base) per
//!   decimated tick, with the static `outline`, `joints` and `accelerometer` (box and x/y/z arrows)
//!   in the platform frame;
//! - `series/...`: the time series with the unit in each name
//!   (`series/slider_1/following_error_um`);
//! - `summary` (a markdown document) and `events` (when the motion starts; when a failed run
//!   failed).
//!
//! Time is the run's simulated time on the timeline [`SIM_TIME`] (a duration in s). The servo runs
//! at 2500 Hz: the 3D scene is decimated to [`RecordingOptions::pose_rate_hz`] and the series to
//! [`RecordingOptions::series_rate_hz`] by [`decimate`]. Distances in the scene are in metres, as
//! in the model; rerun stores the scene's positions and transforms as f32 (0.06 um steps at
//! 0.6 m), the series as f64.
//!
//! ```no_run
//! /// Writes the run `record` made on `platform` to `out/run.rrd`.
//! fn record_run(
//!     platform: &sim_model::Platform,
//!     record: &sim_lab::RunRecord,
//! ) -> Result<(), sim_rerun::RerunError> {
//!     let path = std::path::Path::new("out/run.rrd");
//!     let rec = sim_rerun::create_recording(path, "sim run")?;
//!     let opts = sim_rerun::RecordingOptions::default();
//!     let logged = sim_rerun::log_run(&rec, "run", platform, record, &opts)?;
//!     sim_rerun::finish_recording(rec, path)?;
//!     println!("{} poses, {} series rows", logged.pose_rows, logged.series_rows);
//!     Ok(())
//! }
//! ```

#![warn(missing_docs)]

mod decimate;
mod error;
mod read;
mod scene;
mod series;

use std::path::Path;

use sim_lab::RunRecord;
use sim_model::Platform;
use sim_plant::instruments::InstrumentsConfig;

pub use decimate::decimate;
pub use error::RerunError;
pub use read::{Contents, EntityRows, read_back};
/// The recording that [`create_recording`] opens and [`log_run`] writes into.
pub use rerun::RecordingStream;

/// The application id recordings are written under: the viewer groups recordings by it.
pub const APPLICATION_ID: &str = "sixdof-sim";

/// The timeline everything temporal is logged on: the run's simulated time, a duration in s.
pub const SIM_TIME: &str = "sim_time";

/// How a run is decimated and where its instruments are drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordingOptions {
    /// Rate of the 3D scene (platform pose, sliders, legs) in Hz; default 50, which the viewer
    /// plays smoothly and which samples a 5 Hz motion 10 times a period.
    pub pose_rate_hz: f64,
    /// Rate of the time series in Hz; default 500, 100 samples per period of a 5 Hz motion.
    pub series_rate_hz: f64,
    /// The rig's instruments, for the interferometer beam and the accelerometer mount; `None` draws
    /// the built-in configuration (assets/instruments.toml).
    pub instruments: Option<InstrumentsConfig>,
}

impl Default for RecordingOptions {
    fn default() -> Self {
        RecordingOptions {
            pose_rate_hz: 50.0,
            series_rate_hz: 500.0,
            instruments: None,
        }
    }
}

/// What [`log_run`] wrote under its root.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunLogged {
    /// Decimated ticks in the 3D scene: rows of the platform transform, each slider and each leg.
    pub pose_rows: usize,
    /// Decimated ticks in the time series: rows of each `series/...` entity.
    pub series_rows: usize,
    /// Entries in `<root>/events`: the motion's start, and the failure of a failed run.
    pub events: usize,
    /// Every entity path written, static or temporal, e.g. `run/world/base/platform`.
    pub entities: Vec<String>,
}

/// Creates `path` (and its folder) and a recording writing to it, application id
/// [`APPLICATION_ID`], named `recording_name` (shown by the viewer, e.g. `sim run`).
///
/// The file is written while logging; [`finish_recording`] completes it. Recording is enabled even
/// under `RERUN=off` (which would otherwise silently write nothing): the file was asked for.
pub fn create_recording(
    path: &Path,
    recording_name: &str,
) -> Result<rerun::RecordingStream, RerunError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| RerunError::CreateFolder {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    rerun::RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_name(recording_name)
        .enabled(true)
        .save(path)
        .map_err(|source| RerunError::Create {
            path: path.to_path_buf(),
            source,
        })
}

/// Writes out everything logged to `rec` and closes its file `path` (the name is for the error).
///
/// `rec` should be the last handle to the recording: its file gets its footer (the index of its
/// chunks) when the last handle goes.
pub fn finish_recording(rec: rerun::RecordingStream, path: &Path) -> Result<(), RerunError> {
    rec.flush_blocking().map_err(|source| RerunError::Flush {
        path: path.to_path_buf(),
        source,
    })?;
    drop(rec);
    Ok(())
}

/// Logs a whole run under the entity path `root` (e.g. `run`, `points/p0003`): the static scene,
/// the decimated 3D motion, the decimated time series, the summary and the events.
///
/// A failed run (`summary.status.is_failed()`) is logged like any other, every tick up to where it
/// stopped (its ramp-down included), with an `ERROR` entry in `<root>/events` where the ramp-down
/// began.
pub fn log_run(
    rec: &rerun::RecordingStream,
    root: &str,
    platform: &Platform,
    record: &RunRecord,
    opts: &RecordingOptions,
) -> Result<RunLogged, RerunError> {
    for (what, rate) in [
        ("pose_rate_hz", opts.pose_rate_hz),
        ("series_rate_hz", opts.series_rate_hz),
    ] {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(RerunError::Rate {
                what,
                found_hz: rate,
            });
        }
    }
    let built_in;
    let instruments = match &opts.instruments {
        Some(i) => i,
        None => {
            built_in = InstrumentsConfig::shipped()?.0;
            &built_in
        }
    };
    let root = root.trim_matches('/');
    let times_s: Vec<f64> = record.samples.iter().map(|s| s.time_s).collect();
    let pose_ticks = decimate(&times_s, opts.pose_rate_hz);
    let series_ticks = decimate(&times_s, opts.series_rate_hz);

    let mut entities = scene::log_static_scene(rec, root, platform, instruments)?;
    entities.extend(scene::log_motion(
        rec,
        root,
        platform,
        &record.samples,
        &pose_ticks,
    )?);
    entities.extend(series::log_series(
        rec,
        root,
        &record.samples,
        &series_ticks,
    )?);
    entities.push(series::log_summary(rec, root, &record.summary)?);
    let (events_entity, events) = series::log_events(rec, root, record)?;
    entities.push(events_entity);
    entities.sort();
    entities.dedup();
    Ok(RunLogged {
        pose_rows: pose_ticks.len(),
        series_rows: series_ticks.len(),
        events,
        entities,
    })
}
