//! `sim run`: one motion under one controller on the simulated rig; a CSV time series, a JSON
//! summary and a printed table.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use sim_lab::{ControllerChoice, RunRecord, RunSpec, run_motion};
use sim_plant::{PlantKind, RigConfig};

use crate::hardware::BackendArg;
use crate::options::{MotionArgs, PlatformArgs};
use crate::units::{Kind, Measure};

/// Runs a controller along a sinusoid about home and reports the following errors.
///
/// Example: sim run --controller feedforward --axis z --amplitude 10mm --frequency 0.5Hz --duration 4s --out out/ff
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub platform: PlatformArgs,
    #[command(flatten)]
    pub motion: MotionArgs,
    /// The controller: a shipped script by name (pid, feedforward, fuzzy_smc, computed_torque), a
    /// .rhai file, or a native twin (native:pid, native:feedforward, native:fuzzy_smc,
    /// native:computed_torque), or the PMAC servo (pmac, native:pmac).
    #[arg(long, default_value = "pid")]
    pub controller: String,
    /// Override a controller parameter, NAME=VALUE (repeatable); `--list-params` shows them.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Print the controller's parameters and their defaults, and stop.
    #[arg(long)]
    pub list_params: bool,
    /// The machine as built: a shipped rig (ideal, zhai2024) or a rig file (assets/rigs/ideal.toml
    /// documents the format). The plant moves it; the controller's model stays the drawing.
    #[arg(long, default_value = "ideal")]
    pub rig: String,
    /// Switch these imperfections of the rig off, e.g. friction,cogging (moving_mass,
    /// force_constant, friction, cogging, cable, command_chain, feedforward_path, encoder, geometry).
    #[arg(long, value_name = "KIND,...", value_delimiter = ',', value_parser = parse_imperfection)]
    pub rig_off: Vec<sim_plant::Imperfection>,
    /// Keep only these imperfections of the rig, the others as drawn.
    #[arg(long, value_name = "KIND,...", value_delimiter = ',', value_parser = parse_imperfection)]
    pub rig_only: Option<Vec<sim_plant::Imperfection>>,
    /// The servo's reference: the motion exactly, or as a Turbo PMAC SPLINE1 move through its poses
    /// every --segment (spline1).
    #[arg(long, default_value = "exact", value_parser = ["exact", "spline1"])]
    pub trajectory: String,
    /// SPLINE1 segment time, e.g. 50ms (with --trajectory spline1).
    #[arg(long, default_value = "50ms")]
    pub segment: Measure,
    /// The plant: rapier (the multibody, default) or reduced (the task-space equations).
    #[arg(long, default_value = "rapier", value_parser = parse_plant)]
    pub plant: PlantKind,
    /// Time the start pose is held before the motion, for the servo to settle, e.g. 1s.
    #[arg(long, default_value = "1s")]
    pub hold: Measure,
    /// Seed of the instruments' noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// What the controller drives: sim (the rig directly), emulated (the drive adapter over six
    /// emulated CiA 402 drives moving the rig, behind the safety supervisor) or ethercat (the real
    /// drives, with --interface; a dry run unless --arm). EtherCAT needs a period that is a multiple
    /// of 62.5 us, e.g. --period 0.5ms.
    #[arg(long, default_value = "sim", value_parser = parse_backend)]
    pub backend: BackendArg,
    /// Servo period with unit, e.g. 0.4ms (the paper's) or 0.5ms.
    #[arg(long, default_value = "0.4ms")]
    pub period: Measure,
    /// The most servo ticks (hold and motion) the run may take; a longer run is refused before it
    /// starts, with the memory its record would need. Raise it for a long run you mean.
    #[arg(long, value_name = "N", default_value_t = sim_lab::run::MAX_TICKS)]
    pub max_ticks: usize,
    /// Folder for timeseries.csv, summary.json and figures/; nothing is written when omitted.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Draw no figures into DIR/figures/.
    #[arg(long)]
    pub no_figures: bool,
    /// Also write a rerun recording of the run (the mechanism in 3D, the time series), e.g. run.rrd.
    #[arg(long, value_name = "FILE.rrd")]
    pub rerun: Option<PathBuf>,
    #[command(flatten)]
    pub rig_args: crate::hardware::RigArgs,
}

fn parse_backend(s: &str) -> Result<BackendArg, String> {
    BackendArg::parse(s)
}

fn parse_imperfection(s: &str) -> Result<sim_plant::Imperfection, String> {
    sim_plant::Imperfection::parse(s.trim()).map_err(|e| e.to_string())
}

fn parse_plant(s: &str) -> Result<PlantKind, String> {
    PlantKind::parse(s).ok_or_else(|| format!("expected rapier or reduced, found `{s}`"))
}

pub fn run(args: &Args) -> Result<()> {
    let controller = ControllerChoice::parse(&args.controller)?;
    if args.list_params {
        let mut params = controller.defaults()?;
        params.apply(&args.set)?;
        say!("parameters of {}:", controller.name());
        for (k, v) in &params.0 {
            say!("  {k} = {v}");
        }
        return Ok(());
    }
    let spec = run_spec(args, controller)?;
    let outputs = Outputs {
        out: args.out.clone(),
        no_figures: args.no_figures,
        rerun: args.rerun.clone(),
    };
    args.rig_args
        .refuse_off_rig(args.backend == BackendArg::Ethercat)?;
    // One run per output folder, held from before the run until its files are written.
    let _lock = match &outputs.out {
        Some(dir) => Some(sim_lab::lock::OutputLock::acquire(
            dir,
            &crate::exp::command_line(),
        )?),
        None => None,
    };
    // Which file of each kind this run reads (the shipped-file rule: a local copy wins).
    say!(
        "files: controller {}, platform {}, rig {}, instruments {}",
        spec.controller.name(),
        spec.platform.source(),
        spec.rig.machine.source,
        spec.rig.instruments_source
    );
    if args.backend == BackendArg::Ethercat {
        return crate::hardware::run(&spec, &args.controller, &args.rig_args, &outputs);
    }
    let record = run_motion(&spec)?;
    let s = &record.summary;
    say!(
        "{} on {}, {} plant, {}, {} s after a {} s hold ({} ticks of {} ms)",
        s.controller,
        s.backend.name,
        args.plant.name(),
        spec.motion_label,
        spec.duration_s,
        spec.hold_s,
        s.ticks,
        s.servo_period_s * 1e3
    );
    print_sliders(&s.sliders);
    warn_saturation(&record, spec.platform.actuation().force_limit_n());
    write_outputs(&record, &spec, &outputs)?;
    crate::hardware::write_gate_record(&spec, &args.controller, &record, &args.rig_args)?;
    emit_record_json(&record, &outputs);
    if let Some(e) = &s.error {
        let kept = match &outputs.out {
            Some(dir) => format!("the record up to then is in {}", dir.display()),
            None => "--out DIR keeps the record up to such a stop".into(),
        };
        bail!("the run stopped: {e} (the commands were ramped to zero; {kept})");
    }
    Ok(())
}

/// The run the command line describes: the rig selected, the platform (the machine's drawing),
/// the motion, the hold, the servo period (a drives' cycle when the back end has drives), the
/// controller with its overrides and the reference's trajectory.
fn run_spec(args: &Args, controller: ControllerChoice) -> Result<RunSpec> {
    let selection = sim_lab::machine::RigSelection {
        rig: args.rig.clone(),
        off: args.rig_off.clone(),
        only: args.rig_only.clone(),
        ..Default::default()
    };
    let machine = selection.machine()?;
    let platform = args.platform.load_for(&machine)?;
    let (motion, duration_s) = args.motion.motion(&platform)?;
    let hold_s = args
        .hold
        .expect(Kind::Time, "--hold")
        .map_err(anyhow::Error::msg)?;
    let mut rig = RigConfig::default_for(&platform)?;
    rig.plant = args.plant;
    rig.seed = args.seed;
    rig.machine = std::sync::Arc::new(machine);
    let period_s = args
        .period
        .expect(Kind::Time, "--period")
        .map_err(anyhow::Error::msg)?;
    rig.settings =
        sim_lab::run::servo_settings(period_s).map_err(|e| anyhow::anyhow!("--period: {e}"))?;
    // The drives run only at their own cycles: refused here, before anything starts (it stopped
    // the run at t = 0 before).
    if args.backend != BackendArg::Lab(sim_lab::BackendChoice::Sim) {
        sim_drive::cycle::cycle_ns(period_s).map_err(|e| {
            let backend = if args.backend == BackendArg::Ethercat {
                "ethercat"
            } else {
                "emulated"
            };
            anyhow::anyhow!("--period: {e}, as the drives of --backend {backend} need")
        })?;
    }
    Ok(RunSpec {
        platform: platform.into(),
        motion,
        motion_label: args.motion.label(),
        duration_s,
        hold_s,
        discard_s: 0.0,
        controller,
        overrides: sim_control::Override::parse_all(&args.set)?,
        trajectory: match args.trajectory.as_str() {
            // Its time is checked with the rest of the run (a positive time).
            "spline1" => sim_control::plan::Trajectory::Spline1 {
                segment_s: args
                    .segment
                    .expect(Kind::Time, "--segment")
                    .map_err(anyhow::Error::msg)?,
            },
            _ => sim_control::plan::Trajectory::Exact,
        },
        rig,
        backend: args.backend.lab(),
        max_ticks: args.max_ticks,
    })
}

/// Where a run's record goes: files in a folder, figures, a recording.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub out: Option<PathBuf>,
    pub no_figures: bool,
    pub rerun: Option<PathBuf>,
}

/// The recording's options for a run of `spec`: the default rates, the instruments where its rig
/// has them.
pub fn recording_options(spec: &RunSpec) -> sim_rerun::RecordingOptions {
    sim_rerun::RecordingOptions {
        instruments: Some(spec.rig.instruments.clone()),
        ..Default::default()
    }
}

/// With `--json`, the run's document: its summary and the folder it was written to.
pub fn emit_record_json(record: &RunRecord, outputs: &Outputs) {
    crate::emit_json(&serde_json::json!({
        "summary": &record.summary,
        "out": outputs.out.as_ref().map(|d| d.display().to_string()),
    }));
}

/// Writes `record` as `outputs` asks: timeseries.csv, summary.json and figures/ into the folder, and
/// the recording. The same for a simulated run and a rig run.
pub fn write_outputs(record: &RunRecord, spec: &RunSpec, outputs: &Outputs) -> Result<()> {
    if let Some(dir) = &outputs.out {
        record
            .write(dir)
            .with_context(|| format!("writing {}", dir.display()))?;
        say!(
            "wrote {} and {}",
            dir.join("timeseries.csv").display(),
            dir.join("summary.json").display()
        );
        if !outputs.no_figures {
            let w = crate::figures::write(&crate::figures::run_figures(record), dir);
            crate::figures::report(&w);
        }
    }
    if let Some(path) = &outputs.rerun {
        let rec = sim_rerun::create_recording(path, "sim run")?;
        let opts = recording_options(spec);
        let logged = sim_rerun::log_run(&rec, "run", &spec.platform, record, &opts)?;
        sim_rerun::finish_recording(rec, path)?;
        say!(
            "wrote {} ({} poses, {} series rows; open it with `rerun {}`)",
            path.display(),
            logged.pose_rows,
            logged.series_rows,
            path.display()
        );
    }
    Ok(())
}

/// The share of the measured ticks past which a drive's current limit is worth a warning: 10 %.
/// Beyond it the run shows the drive's limit more than the controller's law.
const SATURATION_WARNING_SHARE: f64 = 0.1;

/// Warns on stderr of each slider whose drive limited its current on more than
/// [`SATURATION_WARNING_SHARE`] of the measured ticks (a run that saturates exits 0 otherwise).
pub fn warn_saturation(record: &RunRecord, force_limit_n: f64) {
    let measured = sim_lab::record::measured(&record.samples, record.summary.window_s[0]).count();
    if measured == 0 {
        return;
    }
    for sl in &record.summary.sliders {
        let share = sl.current_limit_ticks as f64 / measured as f64;
        if share > SATURATION_WARNING_SHARE {
            eprintln!(
                "warning: slider {}'s drive limited its current on {:.0} % of the measured ticks ({} of {measured}): the command asks for more than the chain's {force_limit_n} N, so the run shows the drive's limit more than the controller's law",
                sl.slider,
                share * 100.0,
                sl.current_limit_ticks
            );
        }
    }
}

/// The per-slider table of a run (µm and A), as `sim run` prints it for a simulation and a rig.
pub fn print_sliders(sliders: &[sim_lab::SliderSummary]) {
    if sliders.is_empty() {
        say!("no figures: the run stopped before its measured window began");
        return;
    }
    say!("slider  peak |e| (um)  RMS e (um)  peak current (A)  current-limit ticks");
    for sl in sliders {
        say!(
            "{:>6}  {:>13.3}  {:>10.3}  {:>16.3}  {:>19}",
            sl.slider,
            sl.peak_error_m * 1e6,
            sl.rms_error_m * 1e6,
            sl.peak_current_a,
            sl.current_limit_ticks
        );
    }
}
