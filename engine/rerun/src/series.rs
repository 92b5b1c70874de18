//! The time series, the run's summary and its events. Units are spelled in each entity's name and
//! in each line's name.

use rerun::components::TextLogLevel;
use rerun::{RecordingStream, Scalars, SeriesLines, TextDocument, TextLog, TimeColumn};
use sim_control::run::Phase;
use sim_lab::{RunRecord, Sample, Summary};

use crate::SIM_TIME;
use crate::error::{RerunError, at};

/// Reads line `c` of a series off a sample, in the unit of the series' name.
type ValueOf = Box<dyn Fn(&Sample, usize) -> f64>;

/// One series entity: its path below `<root>/series`, the names of its lines, and how the value of
/// line `c` is read off a sample (in the unit of the name).
struct Series {
    path: String,
    names: Vec<String>,
    value: ValueOf,
}

/// The series of a run: per slider position (reference, measured; mm), following error (um),
/// command (feedback, feedforward; N) and current (A); the accelerometer (x, y, z; V) and the
/// interferometer (mm).
fn all_series() -> Vec<Series> {
    let mut all = Vec::new();
    for i in 0..6 {
        let n = i + 1;
        let slider = |what: &str| format!("slider_{n}/{what}");
        all.push(Series {
            path: slider("position_mm"),
            names: vec![
                format!("slider {n} reference (mm)"),
                format!("slider {n} measured (mm)"),
            ],
            value: Box::new(move |s: &Sample, c: usize| [s.q_ref_m[i], s.q_m[i]][c] * 1e3),
        });
        all.push(Series {
            path: slider("following_error_um"),
            names: vec![format!("slider {n} following error (µm)")],
            value: Box::new(move |s: &Sample, _: usize| s.error_m[i] * 1e6),
        });
        all.push(Series {
            path: slider("command_n"),
            names: vec![
                format!("slider {n} feedback (N)"),
                format!("slider {n} feedforward (N)"),
            ],
            value: Box::new(move |s: &Sample, c: usize| [s.feedback_n[i], s.feedforward_n[i]][c]),
        });
        all.push(Series {
            path: slider("current_a"),
            names: vec![format!("slider {n} current (A)")],
            value: Box::new(move |s: &Sample, _: usize| s.current_a[i]),
        });
    }
    all.push(Series {
        path: "accelerometer_v".into(),
        names: ["x", "y", "z"]
            .map(|a| format!("accelerometer {a} (V)"))
            .into(),
        value: Box::new(|s: &Sample, c: usize| s.accelerometer_v[c]),
    });
    all.push(Series {
        path: "interferometer_mm".into(),
        names: vec!["interferometer displacement (mm)".into()],
        value: Box::new(|s: &Sample, _: usize| s.interferometer_m * 1e3),
    });
    all
}

/// Logs every series at the decimated `ticks` under `<root>/series`, with its static line names.
/// Returns the entity paths.
pub(crate) fn log_series(
    rec: &RecordingStream,
    root: &str,
    samples: &[Sample],
    ticks: &[usize],
) -> Result<Vec<String>, RerunError> {
    let time = || TimeColumn::new_duration_secs(SIM_TIME, ticks.iter().map(|&k| samples[k].time_s));
    let mut entities = Vec::new();
    for series in all_series() {
        let entity = format!("{root}/series/{}", series.path);
        let lines = series.names.len();
        at(
            &entity,
            rec.log_static(
                entity.as_str(),
                &SeriesLines::new().with_names(series.names.iter().map(String::as_str)),
            ),
        )?;
        if !ticks.is_empty() {
            let values = ticks
                .iter()
                .flat_map(|&k| (0..lines).map(move |c| (k, c)))
                .map(|(k, c)| (series.value)(&samples[k], c));
            let columns = at(
                &entity,
                Scalars::new(values).columns(std::iter::repeat_n(lines, ticks.len())),
            )?;
            at(
                &entity,
                rec.send_columns(entity.as_str(), [time()], columns),
            )?;
        }
        entities.push(entity);
    }
    Ok(entities)
}

/// The summary as markdown: what ran, how it ended, and the figures per slider.
fn summary_markdown(s: &Summary) -> String {
    let mut md = format!(
        "# {} on {}\n\n\
         - motion: {}\n- platform: {}\n- status: **{}**\n",
        s.controller, s.backend.name, s.motion.label, s.platform, s.status
    );
    if let Some(e) = &s.error {
        md += &format!("- error: {e}\n");
    }
    md += &format!(
        "- servo period {} ms, hold {} s, motion {} s, {} ticks under control\n\
         - figures over {} s to {} s\n\n\
         | slider | RMS error (µm) | peak error (µm) | peak current (A) | current-limit ticks |\n\
         |---:|---:|---:|---:|---:|\n",
        s.servo_period_s * 1e3,
        s.hold_s,
        s.duration_s,
        s.ticks,
        s.window_s[0],
        s.window_s[1]
    );
    for sl in &s.sliders {
        md += &format!(
            "| {} | {:.3} | {:.3} | {:.3} | {} |\n",
            sl.slider,
            sl.rms_error_m * 1e6,
            sl.peak_error_m * 1e6,
            sl.peak_current_a,
            sl.current_limit_ticks
        );
    }
    md
}

/// Logs the summary as a static markdown document at `<root>/summary`; returns its path.
pub(crate) fn log_summary(
    rec: &RecordingStream,
    root: &str,
    summary: &Summary,
) -> Result<String, RerunError> {
    let entity = format!("{root}/summary");
    at(
        &entity,
        rec.log_static(
            entity.as_str(),
            &TextDocument::from_markdown(summary_markdown(summary)),
        ),
    )?;
    Ok(entity)
}

/// Logs the events at `<root>/events`: the motion's start (after the hold), and for a failed run
/// an `ERROR` with the error where the ramp-down began (the first ramp-down tick; the last tick if
/// there was none). Returns the path and the number of entries.
pub(crate) fn log_events(
    rec: &RecordingStream,
    root: &str,
    record: &RunRecord,
) -> Result<(String, usize), RerunError> {
    let s = &record.summary;
    let mut events: Vec<(f64, &str, String)> = vec![(
        s.hold_s,
        TextLogLevel::INFO,
        format!("motion starts: {}", s.motion.label),
    )];
    if s.status.is_failed() {
        let failed_at_s = record
            .samples
            .iter()
            .find(|x| x.phase == Phase::RampDown)
            .or(record.samples.last())
            .map_or(0.0, |x| x.time_s);
        let error = s.error.as_deref().unwrap_or("no error given");
        events.push((
            failed_at_s,
            TextLogLevel::ERROR,
            format!("run failed, commands ramped to zero: {error}"),
        ));
    }
    let entity = format!("{root}/events");
    let columns = at(
        &entity,
        TextLog::update_fields()
            .with_many_text(events.iter().map(|e| e.2.as_str()))
            .with_many_level(events.iter().map(|e| e.1))
            .columns_of_unit_batches(),
    )?;
    let time = TimeColumn::new_duration_secs(SIM_TIME, events.iter().map(|e| e.0));
    at(&entity, rec.send_columns(entity.as_str(), [time], columns))?;
    Ok((entity, events.len()))
}
