//! `sim exp`: run an experiment script; `sim merge`: combine shard outputs.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use sim_lab::experiment::{
    Block, Experiment, Metric, Progress, ReportKind, Results, RunOptions, Shard, Table,
    calibration_report, describe, merge, paper_table2_report, parse_value, read_results,
    values_match,
};

/// Runs an experiment: every point checked first, then run in parallel; results.json, summary.csv
/// and report.md in the output folder.
///
/// Example: sim exp experiments/feedforward.rhai --set motion.cycles=1
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The experiment script (experiments/*.rhai).
    pub file: PathBuf,
    /// Override a declared value, KEY=VALUE with a dotted key (motion.cycles=1, seed=3,
    /// sweep.motion.amplitude_mm=[10,60], params.kp_n_per_m=2e5, controllers.PID.params.ki_n_per_m_s=0).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Platform description (TOML) of every point, as the other commands take it: the same as
    /// `--set platform=FILE`.
    #[arg(long, value_name = "FILE")]
    pub platform: Option<PathBuf>,
    /// Check every point (reach, limits, controllers and parameters) and print the plan; run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Output folder; out/<experiment name>/ when omitted.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run only shard K of N (points with index mod N = K - 1), e.g. 2/4; `sim merge` joins them.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Keep the finished points of an interrupted run in the output folder and run the rest.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Also write every point's time series (points/pNNNN/timeseries.csv, summary.json).
    #[arg(long)]
    pub series: bool,
    /// Draw no figures (they go to DIR/figures/ otherwise).
    #[arg(long)]
    pub no_figures: bool,
    /// Also write a rerun recording of the points (each under points/pNNNN), e.g. out/ff.rrd.
    #[arg(long, value_name = "FILE.rrd")]
    pub rerun: Option<PathBuf>,
    /// Record only the points with this value, KEY=VALUE (repeatable), e.g. motion.amplitude_mm=60.
    #[arg(long = "rerun-where", value_name = "KEY=VALUE", requires = "rerun")]
    pub rerun_where: Vec<String>,
    /// What the points run on, replacing the declaration's `backend`: sim, emulated, or ethercat
    /// (the rig, with --interface; every point must have passed in simulation, and nothing moves
    /// without --arm). A simulated run at a cycle the drives accept writes the gate records.
    #[arg(long, value_parser = crate::hardware::BackendArg::parse)]
    pub backend: Option<crate::hardware::BackendArg>,
    #[command(flatten)]
    pub rig: crate::hardware::RigArgs,
}

pub fn run(args: &Args) -> Result<()> {
    use crate::hardware::BackendArg;
    let sets = declaration_sets(args);
    args.rig
        .refuse_off_rig(args.backend == Some(BackendArg::Ethercat))?;
    let exp = Experiment::load(&args.file, &sets)?;
    say_controller_files(&exp);
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let rig_runner = if args.backend == Some(BackendArg::Ethercat) {
        match crate::hardware::experiment(&exp, shard, &args.rig, &rehearsal(args))? {
            Some(r) => Some(r),
            // The dry run ends at the gate.
            None => return Ok(()),
        }
    } else {
        None
    };
    if args.dry_run {
        return dry_run(&exp, shard);
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&exp.base.name));
    // Held until the report and the figures are written: one run per folder.
    let _lock = sim_lab::lock::OutputLock::acquire(&out, &command_line())?;
    let on_rig = rig_runner.is_some();
    let opts = RunOptions {
        out: out.clone(),
        shard,
        resume: args.resume,
        // The rig runs one point at a time.
        jobs: if on_rig { Some(1) } else { args.jobs },
        series: args.series,
    };
    let gates = std::sync::atomic::AtomicUsize::new(0);
    let bar = ProgressBar::hidden();
    let started = std::time::Instant::now();
    let progress = |p: Progress| show_progress(&exp, &bar, started, &p);
    let kept: crate::figures::Kept = Default::default();
    let rerun_filter = rerun_filter(args, &exp)?;
    let recording = match &args.rerun {
        Some(path) => Some(sim_rerun::create_recording(path, &exp.base.name)?),
        None => None,
    };
    let recorded = std::sync::atomic::AtomicUsize::new(0);
    let sink = PointSink {
        args,
        exp: &exp,
        kept: &kept,
        on_rig,
        gates: &gates,
        recording: recording.as_ref(),
        rerun_filter: &rerun_filter,
        recorded: &recorded,
    };
    let sink = |p: &sim_lab::experiment::Point,
                spec: &sim_lab::RunSpec,
                record: &sim_lab::RunRecord| sink.take(p, spec, record);
    let results = match &rig_runner {
        Some(runner) => exp.run_on(&opts, &progress, &sink, runner.as_ref())?,
        None => exp.run_with(&opts, &progress, &sink)?,
    };
    bar.finish_and_clear();
    let gates = gates.load(std::sync::atomic::Ordering::SeqCst);
    if gates > 0 {
        say!(
            "wrote {gates} gate records to {} (the same points can then run on the rig: --backend ethercat)",
            args.rig.gate.display()
        );
    }
    if let (Some(rec), Some(path)) = (recording, &args.rerun) {
        sim_rerun::finish_recording(rec, path)?;
        say!(
            "wrote {} ({} points; open it with `rerun {}`)",
            path.display(),
            recorded.load(std::sync::atomic::Ordering::SeqCst),
            path.display()
        );
    }
    write_report(args, &exp, &results, &sets, kept, &out)?;
    say!(
        "{} points in {:.1} s; wrote {}",
        results.points.len(),
        started.elapsed().as_secs_f64(),
        out.display()
    );
    crate::emit_json(&serde_json::json!({ "out": out.display().to_string(), "results": &results }));
    let failed: Vec<_> = results
        .points
        .iter()
        .filter(|p| !p.status.is_completed())
        .collect();
    if !failed.is_empty() {
        bail!(
            "{} failed (the errors are in results.json)",
            count(failed.len(), "point", "points")
        );
    }
    Ok(())
}

/// The command that rehearses the rig's points on the emulated drives, as the gate's refusal
/// prints it.
fn rehearsal(args: &Args) -> String {
    std::iter::once(format!("sim exp {}", args.file.display()))
        .chain(args.set.iter().map(|s| format!("--set '{s}'")))
        .chain(std::iter::once("--backend emulated".to_string()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Which file each named controller is (the shipped-file rule: a local copy wins).
fn say_controller_files(exp: &Experiment) {
    let files: Vec<String> = exp
        .controller_files()
        .into_iter()
        .map(|(spec, file)| format!("{spec} = {file}"))
        .collect();
    say!("controllers: {}", files.join(", "));
}

/// What happens to each point's record as it finishes: kept for the figures, written as a gate
/// record (a simulated run at a drives' cycle), logged into the recording.
struct PointSink<'a> {
    args: &'a Args,
    exp: &'a Experiment,
    kept: &'a crate::figures::Kept,
    on_rig: bool,
    gates: &'a std::sync::atomic::AtomicUsize,
    recording: Option<&'a sim_rerun::RecordingStream>,
    rerun_filter: &'a std::collections::BTreeMap<String, serde_json::Value>,
    recorded: &'a std::sync::atomic::AtomicUsize,
}

impl PointSink<'_> {
    fn take(
        &self,
        p: &sim_lab::experiment::Point,
        spec: &sim_lab::RunSpec,
        record: &sim_lab::RunRecord,
    ) -> Result<(), sim_lab::experiment::PointFailure> {
        if !self.args.no_figures && crate::figures::wants_record(self.exp, p) {
            self.kept
                .lock()
                .map_err(|_| "a worker panicked")?
                .insert(p.index, record.clone());
        }
        if !self.on_rig
            && record.summary.status.is_completed()
            && sim_lab::rig::write_point_gate(
                spec,
                &p.controller.script,
                record,
                &self.args.rig.gate,
            )?
            .is_some()
        {
            self.gates.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        }
        if let Some(rec) = self.recording
            && values_match(&p.values, self.rerun_filter)
        {
            let opts = crate::run::recording_options(spec);
            sim_rerun::log_run(
                rec,
                &format!("points/p{:04}", p.index),
                &spec.platform,
                record,
                &opts,
            )?;
            self.recorded
                .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        }
        Ok(())
    }
}

/// The results' table (printed), the figures, report.md and, for a calibration, the
/// certificate and its budget, all into `out`.
fn write_report(
    args: &Args,
    exp: &Experiment,
    results: &Results,
    sets: &[String],
    kept: crate::figures::Kept,
    out: &std::path::Path,
) -> Result<()> {
    let blocks = report(exp, results);
    say!("{}", sim_lab::experiment::table::text(&blocks));
    let figures = if args.no_figures {
        crate::figures::Written::default()
    } else {
        let records = kept.into_inner().unwrap_or_default();
        let (figures, notes) = crate::figures::experiment_figures(exp, results, &records);
        let mut w = crate::figures::write(&figures, out);
        w.notes = notes;
        w
    };
    crate::figures::report(&figures);
    let mut md = report_md(
        exp,
        results,
        sets,
        &sim_lab::experiment::table::markdown(&blocks),
    )?;
    if !args.no_figures {
        md.push('\n');
        md.push_str(&crate::figures::markdown(&figures, out));
    }
    std::fs::write(out.join("report.md"), md)
        .with_context(|| format!("writing {}", out.join("report.md").display()))?;
    write_certificate(exp, results, &figures, args.no_figures, out)
}

/// The `--set` edits with `--platform` and `--backend` folded in: the rig's points are rehearsed
/// on the emulated drives, so the declaration is loaded as that.
fn declaration_sets(args: &Args) -> Vec<String> {
    let mut sets = args.set.clone();
    if let Some(p) = &args.platform {
        // As text, whatever the file's name looks like.
        sets.push(format!(
            "platform={}",
            serde_json::Value::from(p.display().to_string())
        ));
    }
    if let Some(b) = args.backend {
        let name = match b.lab() {
            sim_lab::BackendChoice::Sim => "sim",
            sim_lab::BackendChoice::EmulatedDrives => "emulated",
        };
        sets.push(format!("backend={name}"));
    }
    sets
}

/// `--dry-run`: every point (of the shard) checked without running, one line each; an error
/// when any cannot run.
fn dry_run(exp: &Experiment, shard: Option<Shard>) -> Result<()> {
    say!(
        "{}: {} points ({}), declaration {}",
        exp.source,
        exp.points.len(),
        exp.base.title,
        exp.hash
    );
    let mut failed = 0;
    for (p, check) in exp.points.iter().zip(exp.check()) {
        if shard.is_some_and(|s| !s.contains(p.index)) {
            continue;
        }
        match check {
            Ok(line) => say!("ok   {line}   [{}]", describe(&p.values)),
            Err(e) => {
                failed += 1;
                say!("FAIL {e}");
            }
        }
    }
    if failed > 0 {
        bail!("{failed} of {} points cannot run", exp.points.len());
    }
    say!("all points can run");
    Ok(())
}

/// One line or one step of the progress bar per event of the run.
fn show_progress(exp: &Experiment, bar: &ProgressBar, started: std::time::Instant, p: &Progress) {
    match *p {
        Progress::Planned {
            total,
            to_run,
            kept,
        } => {
            let (ticks, simulated_s) = exp.work();
            eprintln!(
                "{}: {total} points ({ticks:.3e} servo ticks, {simulated_s:.0} s simulated in all), {to_run} to run{}",
                exp.source,
                if kept > 0 {
                    format!(", {kept} kept from the previous run")
                } else {
                    String::new()
                }
            );
            bar.set_length(to_run as u64);
            bar.set_style(
                ProgressStyle::with_template("{bar:30} {pos}/{len} points, ETA {eta}  {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        Progress::Started { point } => {
            bar.set_message(format!(
                "running point {}: {}",
                point.index,
                describe(&point.values)
            ));
        }
        Progress::Finished { result, .. } => {
            bar.inc(1);
            // Without a terminal (CI, Slurm, nohup) the bar draws nothing: one plain line per
            // finished point instead, so a log shows the run advancing.
            if bar.is_hidden() && result.status.is_completed() {
                eprintln!(
                    "point {} done ({}/{}, {:.1} s): {}",
                    result.index,
                    bar.position(),
                    bar.length().unwrap_or(0),
                    started.elapsed().as_secs_f64(),
                    describe(&result.values)
                );
            }
            if !result.status.is_completed() {
                let line = format!(
                    "point {} failed: {}",
                    result.index,
                    result.error.clone().unwrap_or_default()
                );
                // A bar on a terminal prints above itself; without a terminal it draws nothing,
                // and the line goes straight to stderr.
                if bar.is_hidden() {
                    eprintln!("{line}");
                } else {
                    bar.println(line);
                }
            }
        }
    }
}

/// `--rerun-where KEY=VALUE`s: the points whose runs go into the recording; an error when no
/// point matches.
fn rerun_filter(
    args: &Args,
    exp: &Experiment,
) -> Result<std::collections::BTreeMap<String, serde_json::Value>> {
    let mut rerun_filter = std::collections::BTreeMap::new();
    for w in &args.rerun_where {
        let (k, v) = w
            .split_once('=')
            .with_context(|| format!("--rerun-where {w}: expected KEY=VALUE"))?;
        rerun_filter.insert(k.trim().to_string(), parse_value(v.trim()));
    }
    if !rerun_filter.is_empty()
        && !exp
            .points
            .iter()
            .any(|p| values_match(&p.values, &rerun_filter))
    {
        bail!("--rerun-where: no point has {}", describe(&rerun_filter));
    }
    Ok(rerun_filter)
}

/// A calibration experiment's certificate and uncertainty budget, next to its report.
fn write_certificate(
    exp: &Experiment,
    results: &Results,
    figures: &crate::figures::Written,
    no_figures: bool,
    out: &std::path::Path,
) -> Result<()> {
    if let Some(report) = exp
        .base
        .report
        .as_ref()
        .filter(|r| r.kind == ReportKind::Calibration)
        && let Some(first) = exp.points.first()
    {
        let spec = exp.run_spec(first)?;
        let figures_md = if no_figures {
            String::new()
        } else {
            crate::figures::markdown(figures, out)
        };
        let certificate = sim_lab::experiment::calibration_certificate(
            results,
            report,
            &exp.points,
            &spec,
            &figures_md,
        );
        for (name, text) in [
            ("certificate.md", certificate),
            ("budget.csv", budget_csv(results, &exp.points)),
        ] {
            std::fs::write(out.join(name), text)
                .with_context(|| format!("writing {}", out.join(name).display()))?;
        }
        say!(
            "wrote {} and {} (the uncertainty budget of every point)",
            out.join("certificate.md").display(),
            out.join("budget.csv").display()
        );
    }
    Ok(())
}

/// Every calibration point's budget: one row per point and source group, its contribution to the
/// relative standard uncertainty of |S| and to the phase's (k = 1), in SI.
fn budget_csv(r: &Results, points: &[sim_lab::experiment::Point]) -> String {
    let mut out = String::from("axis,frequency_hz,source,u_relative,u_phase_rad\n");
    for row in sim_lab::experiment::calibration_rows(r, points) {
        for (g, rel, phase) in &row.contributions {
            out.push_str(&format!(
                "{},{},{},{:e},{:e}\n",
                row.axis,
                row.freq_hz,
                g.name(),
                rel,
                phase
            ));
        }
    }
    out
}

/// `report.md`: what was run and how to run it again (version, file, `--set`, declaration hash and
/// the declaration itself, seeds), then the tables.
fn report_md(exp: &Experiment, r: &Results, sets: &[String], results_md: &str) -> Result<String> {
    let mut seeds: Vec<u64> = exp.points.iter().map(|p| p.decl.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let rerun = std::iter::once(format!("sim exp {}", exp.source))
        .chain(sets.iter().map(|s| format!("--set '{s}'")))
        .collect::<Vec<_>>()
        .join(" ");
    let declaration = serde_json::to_string_pretty(&exp.declaration)?;
    Ok(format!(
        "# {}: {}\n\n\
         - simulator: sim {}\n\
         - experiment file: `{}`; declaration hash `{}`\n\
         - noise seeds: {:?}\n\
         - points: {} of {}{}\n\
         - to reproduce: `{rerun}`\n\n\
         ## Results\n\n{results_md}\n\n\
         ## Declaration (after --set)\n\n```json\n{declaration}\n```\n",
        r.experiment,
        r.title,
        r.sim_version,
        r.source,
        r.declaration_hash,
        seeds,
        r.points.len(),
        r.points_total,
        r.shard
            .as_ref()
            .map(|s| format!(" (shard {s})"))
            .unwrap_or_default(),
    ))
}

/// The summary table of every point, then the experiment's named comparison.
fn report(exp: &Experiment, r: &Results) -> Vec<Block> {
    let title = if r.title.is_empty() {
        String::new()
    } else {
        format!(" ({})", r.title)
    };
    let mut points = Table::new(
        format!(
            "{}{title}, {}{}",
            r.experiment,
            count(r.points.len(), "point", "points"),
            r.shard
                .as_ref()
                .map(|s| format!(", shard {s}"))
                .unwrap_or_default(),
        ),
        &["point", "peak (um)", "RMS (um)", "HD %", "TR %", "values"],
    );
    for p in &r.points {
        let m = |k: Metric, scale: f64| {
            k.of(p)
                .map(|v| format!("{:.4}", v * scale))
                .unwrap_or_else(|| "-".into())
        };
        points.row(vec![
            p.index.to_string(),
            m(Metric::PeakErrorMax, 1e6),
            m(Metric::RmsErrorMax, 1e6),
            m(Metric::HarmonicDistortion, 100.0),
            m(Metric::Transverse, 100.0),
            format!(
                "{}{}",
                describe(&p.values),
                p.error
                    .as_ref()
                    .map(|e| format!("  FAILED: {e}"))
                    .unwrap_or_default()
            ),
        ]);
    }
    let mut blocks = vec![Block::Table(points)];
    // The kind is checked when the experiment loads.
    if let Some(spec) = &exp.base.report {
        if spec.kind == ReportKind::Calibration {
            blocks.extend(calibration_report(r, spec, &exp.points));
        } else if spec.kind == ReportKind::Ablation {
            blocks.extend(sim_lab::experiment::ablation_report(r));
        } else {
            blocks.extend(paper_table2_report(r, spec));
        }
    }
    blocks
}

/// Merges the outputs of `sim exp --shard K/N` runs into one results.json, as an unsharded run.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Shard output folders (each with a results.json).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Folder for the merged results.json and summary.csv.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

pub fn merge_run(args: &MergeArgs) -> Result<()> {
    let parts = args
        .dirs
        .iter()
        .map(|d| read_results(&d.join("results.json")))
        .collect::<Result<Vec<_>, _>>()?;
    let merged = merge(&parts)?;
    let _lock = sim_lab::lock::OutputLock::acquire(&args.out, &command_line())?;
    merged.write(&args.out)?;
    let missing = merged.points_total - merged.points.len();
    say!(
        "merged {}: {} of {} points into {}",
        count(parts.len(), "shard", "shards"),
        merged.points.len(),
        merged.points_total,
        args.out.display()
    );
    if missing > 0 {
        bail!("{missing} points are missing: a shard did not finish (rerun it with --resume)");
    }
    Ok(())
}

/// This process's command line, for the lock file (who holds an output folder).
pub(crate) fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

/// `1 point`, `2 points`.
fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}
