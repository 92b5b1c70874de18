//! What a run leaves behind: the time series, the summary (eq. 28's RMS and the peak following error
//! per slider, current limit hits), and writing both to files.

use crate::metrics::{peak_abs, rms};
use nalgebra::Vector6;
use serde::Serialize;
use sim_control::run::{Phase, Tick};
use std::io::Write;
use std::path::Path;

/// Version of the summary's JSON layout; bumped when a field changes meaning or goes away.
/// 2: `backend`, `plant` and `motion` are structured, `rig` and `instruments` added.
pub const SUMMARY_SCHEMA_VERSION: u32 = 2;

/// One servo tick of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Time of the drives' reading (s), from the start of the hold.
    pub time_s: f64,
    /// Whether the tick ran the controller or ramped the command down after a failure or a trip.
    pub phase: Phase,
    /// Planned slider positions (m).
    pub q_ref_m: Vector6<f64>,
    /// Encoder positions (m).
    pub q_m: Vector6<f64>,
    /// The servo's velocity estimates (m/s).
    pub q_dot_m_per_s: Vector6<f64>,
    /// Following error q_ref - q (m), as the servo sees it.
    pub error_m: Vector6<f64>,
    /// The servo law's force command written at this tick (N).
    pub feedback_n: Vector6<f64>,
    /// The model's force feedforward written at this tick, added at the current loop (N).
    pub feedforward_n: Vector6<f64>,
    /// Motor currents over the period before this tick (A).
    pub current_a: Vector6<f64>,
    /// Which drives limited their current (DAC, peak or continuous rating) over the period
    /// before this tick; index 0 to 5 for sliders 1 to 6.
    pub current_limited: [bool; 6],
    /// The interferometer's displacement along its beam (m), read with the encoders. During a
    /// ramp-down it is the reading of the tick before (the instruments are read once per tick).
    pub interferometer_m: f64,
    /// The accelerometer's channels x, y, z (V).
    pub accelerometer_v: [f64; 3],
    /// The platform's true pose [x, y, z (m), alpha, beta, gamma (rad)] at this tick, from the
    /// plant (for pictures of the motion; the controller never sees it).
    pub pose: Vector6<f64>,
}

/// What the instruments and the plant show at a tick's instant, beside the encoders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seen {
    /// The interferometer's displacement along its beam (m).
    pub interferometer_m: f64,
    /// The accelerometer's channels x, y, z (V).
    pub accelerometer_v: [f64; 3],
    /// The platform's true pose (m, rad).
    pub pose: Vector6<f64>,
}

impl Seen {
    /// A back end with no instruments and no true pose (a rig's drives): NaN throughout.
    pub fn unmeasured() -> Seen {
        Seen {
            interferometer_m: f64::NAN,
            accelerometer_v: [f64::NAN; 3],
            pose: Vector6::repeat(f64::NAN),
        }
    }
}

impl Sample {
    /// The sample of tick `t`, with the instruments and the pose `seen` at the same instant.
    pub fn from_tick(t: &Tick, seen: &Seen) -> Sample {
        let r = &t.observation.reference;
        Sample {
            time_s: t.state.time_s,
            phase: t.phase,
            q_ref_m: r.q_m,
            q_m: t.state.q_m,
            q_dot_m_per_s: t.state.q_dot_m_per_s,
            error_m: r.q_m - t.state.q_m,
            feedback_n: t.command.feedback_n,
            feedforward_n: t.command.feedforward_n,
            current_a: t.state.current_a,
            current_limited: t.state.current_limited,
            interferometer_m: seen.interferometer_m,
            accelerometer_v: seen.accelerometer_v,
            pose: seen.pose,
        }
    }
}

/// One slider's figures over the measurement window.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct SliderSummary {
    /// Slider number, 1-6.
    pub slider: usize,
    /// Largest absolute following error q_ref - q over the window (m).
    pub peak_error_m: f64,
    /// RMS following error, eq. (28): sqrt(sum e^2 / N).
    pub rms_error_m: f64,
    /// Largest absolute motor current over the window (A).
    pub peak_current_a: f64,
    /// Ticks on which the drive limited its current (DAC, peak or continuous rating).
    pub current_limit_ticks: usize,
}

/// What a run ran on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BackendSummary {
    /// `sim` (the simulated rig), `emulated` (the drive adapter over emulated drives) or `rig`
    /// (a back end outside the lab: the EtherCAT drives).
    pub kind: &'static str,
    /// The back end's own name, e.g. `sim (rapier)`.
    pub name: String,
}

/// One sine of a run's motion: `A cos(2 pi f t + phase)` on `axis`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SineSummary {
    /// `x`, `y`, `z`, `alpha`, `beta` or `gamma`.
    pub axis: &'static str,
    /// In `unit`.
    pub amplitude: f64,
    /// `m` for x, y, z; `rad` for alpha, beta, gamma.
    pub unit: &'static str,
    /// The sine's frequency f (Hz).
    pub frequency_hz: f64,
    /// The sine's phase at t = 0 of the motion (rad).
    pub phase_rad: f64,
}

/// A run's motion: its centre pose and sines, and the label the tables print.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MotionSummary {
    /// e.g. `z 10 mm 0.5 Hz phase 0 deg`.
    pub label: String,
    /// x, y, z (m), alpha, beta, gamma (rad).
    pub centre: [f64; 6],
    /// The sines added to the centre pose, in the motion's order.
    pub sines: Vec<SineSummary>,
}

impl MotionSummary {
    /// The summary of `motion`, labelled `label`.
    pub fn of(motion: &sim_model::Motion, label: &str) -> MotionSummary {
        MotionSummary {
            label: label.to_string(),
            centre: motion.centre.into(),
            sines: motion
                .sines
                .iter()
                .map(|s| SineSummary {
                    axis: s.axis.name(),
                    amplitude: s.amplitude,
                    unit: if s.axis.is_rotation() { "rad" } else { "m" },
                    frequency_hz: s.freq_hz,
                    phase_rad: s.phase_rad,
                })
                .collect(),
        }
    }
}

/// The summary of one run, as written to `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// The layout's version, [`SUMMARY_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The controller's name: `native:NAME`, or the script's file as given
    /// (`scripts/pid.rhai (built in)` for a built-in one).
    pub controller: String,
    /// What the run ran on.
    pub backend: BackendSummary,
    /// `rapier` or `reduced`; none on a back end outside the lab.
    pub plant: Option<&'static str>,
    /// Where the platform description came from (its file, or the built-in copy).
    pub platform: String,
    /// The machine as built: the rig file's name (`assets/rigs/ideal.toml (built in)`).
    pub rig: String,
    /// The instruments' file.
    pub instruments: String,
    /// The motion the run followed.
    pub motion: MotionSummary,
    /// The controller's parameters as run (its defaults with the run's overrides), by name.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// The back end's servo period (s).
    pub servo_period_s: f64,
    /// Time the start pose was held before the motion (s).
    pub hold_s: f64,
    /// Duration of the motion after the hold (s).
    pub duration_s: f64,
    /// Ticks run under control (not counting a ramp-down).
    pub ticks: usize,
    /// Whether the motion ran to its end.
    pub status: RunStatus,
    /// Why the run failed, the error's message; none when it completed.
    pub error: Option<String>,
    /// The window the figures cover: the motion, after the hold (s).
    pub window_s: [f64; 2],
    /// Sliders 1 to 6 over the window; empty when the run stopped before the window began.
    pub sliders: Vec<SliderSummary>,
    /// The drives' current limits as the run modelled them.
    pub current_limits_a: CurrentLimits,
}

/// How a run or an experiment's point ended: written `"completed"` or `"failed"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// The motion ran to its end.
    Completed,
    /// It stopped early (a script error, a trip, a plant failure): the record holds it up to
    /// then, its error says why.
    Failed,
}

impl RunStatus {
    /// The motion ran to its end.
    pub fn is_completed(self) -> bool {
        self == RunStatus::Completed
    }

    /// The run stopped early.
    pub fn is_failed(self) -> bool {
        self == RunStatus::Failed
    }

    /// As records write it.
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::Failed => "failed",
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A drive chain's current limits (A): where `current_limit_ticks` count from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CurrentLimits {
    /// How the command reached the drives: `analogue` (the paper's DAC and +-10 V input) or
    /// `fieldbus` (EtherCAT cyclic synchronous torque, per mille of the rated current).
    pub command_input: sim_plant::drive::CommandInput,
    /// The command chain's full scale: the DAC's +-full-scale volts times the drive's A/V; none
    /// (null) on a fieldbus, whose number range lies far beyond the peak current.
    pub command_full_scale: Option<f64>,
    /// The lower of the motor's and the drive's peak current.
    pub peak: f64,
    /// The continuous rating the I^2 t fold-back drops to.
    pub continuous: f64,
}

/// A run's time series and summary.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRecord {
    /// Every tick in order: the hold, the motion, and a ramp-down if there was one.
    pub samples: Vec<Sample>,
    /// What the run was and how it went, as `summary.json` holds it.
    pub summary: Summary,
}

/// Tolerance on "at or after" a window's start (s): far below a servo period, far above the
/// rounding of a time accumulated over 10^5 periods (~1e-12 s).
pub const WINDOW_TOLERANCE_S: f64 = 1e-9;

/// The measured ticks of a record: those under control at or after `from_s` (a window's start).
pub fn measured(samples: &[Sample], from_s: f64) -> impl Iterator<Item = &Sample> {
    samples
        .iter()
        .filter(move |s| s.phase == Phase::Control && s.time_s >= from_s - WINDOW_TOLERANCE_S)
}

/// The per-slider figures over the control ticks at or after `from_s`; none when no tick is (a run
/// that stopped before its window measured nothing, and must not report zeros).
pub fn slider_figures(samples: &[Sample], from_s: f64) -> Vec<SliderSummary> {
    let window: Vec<&Sample> = measured(samples, from_s).collect();
    if window.is_empty() {
        return Vec::new();
    }
    let errors: Vec<Vector6<f64>> = window.iter().map(|s| s.error_m).collect();
    let currents: Vec<Vector6<f64>> = window.iter().map(|s| s.current_a).collect();
    let (peak, rms_e, peak_i) = (peak_abs(&errors), rms(&errors), peak_abs(&currents));
    (0..6)
        .map(|i| SliderSummary {
            slider: i + 1,
            peak_error_m: peak[i],
            rms_error_m: rms_e[i],
            peak_current_a: peak_i[i],
            current_limit_ticks: window.iter().filter(|s| s.current_limited[i]).count(),
        })
        .collect()
}

/// Writes `contents` to `path` atomically: a temporary file in the same folder, then a rename, so a
/// reader never sees half a file and an interrupted write leaves the old one.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension(format!(
        "{}.part",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    // On failure (a full disk, a folder that vanished) nothing is left behind but what was there
    // before; the caller names the file.
    written.inspect_err(|_| {
        std::fs::remove_file(&tmp).ok();
    })
}

fn push_vec(line: &mut String, v: &Vector6<f64>, digits: usize) {
    for x in v.iter() {
        line.push_str(&format!(",{x:.digits$}"));
    }
}

impl RunRecord {
    /// Which part of the run a sample is in, as `timeseries.csv`'s `phase` column says it
    /// ([`crate::schema::PHASES`]): the hold, the discarded motion, the measured window, or the
    /// ramp-down after a failure.
    pub fn phase_of(&self, s: &Sample) -> &'static str {
        let [hold, discard, measure, ramp] = crate::schema::PHASES;
        if s.phase == Phase::RampDown {
            ramp
        } else if s.time_s < self.summary.hold_s - WINDOW_TOLERANCE_S {
            hold
        } else if s.time_s < self.summary.window_s[0] - WINDOW_TOLERANCE_S {
            discard
        } else {
            measure
        }
    }

    /// The time series as CSV: one row per tick, the columns of [`crate::schema::timeseries`].
    pub fn csv(&self) -> String {
        let mut out = String::with_capacity(self.samples.len() * 400 + 512);
        out.push_str(&crate::schema::names(&crate::schema::timeseries()).join(","));
        out.push('\n');
        for s in &self.samples {
            let phase = self.phase_of(s);
            let mut line = format!("{:.6},{phase}", s.time_s);
            for v in [&s.q_ref_m, &s.q_m, &s.q_dot_m_per_s, &s.error_m] {
                push_vec(&mut line, v, 9);
            }
            for v in [&s.feedback_n, &s.feedforward_n, &s.current_a] {
                push_vec(&mut line, v, 6);
            }
            for l in s.current_limited {
                line.push_str(if l { ",1" } else { ",0" });
            }
            line.push_str(&format!(",{:.12}", s.interferometer_m));
            for v in s.accelerometer_v {
                line.push_str(&format!(",{v:.9}"));
            }
            line.push('\n');
            out.push_str(&line);
        }
        out
    }

    /// Writes `timeseries.csv` and `summary.json` into `dir` (created if missing).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        write_atomic(&dir.join("timeseries.csv"), self.csv().as_bytes())?;
        let json = serde_json::to_string_pretty(&self.summary).map_err(std::io::Error::other)?;
        write_atomic(&dir.join("summary.json"), format!("{json}\n").as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::write_atomic;

    #[test]
    fn a_failed_atomic_write_leaves_the_old_file_and_no_part_file() {
        let dir = std::env::temp_dir().join(format!("sim-atomic-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        std::fs::create_dir_all(&dir).expect("temp dir");
        // A write that works replaces the file whole.
        let file = dir.join("a.csv");
        write_atomic(&file, b"old\n").expect("writes");
        write_atomic(&file, b"new\n").expect("replaces");
        assert_eq!(std::fs::read(&file).expect("reads"), b"new\n");
        // One that fails after its temporary file was written (the rename onto a folder that is
        // not empty): the error comes back, and no `.part` file stays behind.
        let blocked = dir.join("b.csv");
        std::fs::create_dir_all(blocked.join("inside")).expect("a folder in the way");
        assert!(write_atomic(&blocked, b"data\n").is_err());
        assert!(!dir.join("b.csv.part").exists());
        assert!(blocked.join("inside").exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
