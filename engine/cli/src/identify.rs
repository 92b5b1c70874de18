//! `sim identify`: the machine as built fitted to what was measured on it, written as a rig file
//! with the uncertainties beside the values and a report. Two routes: a record of a run
//! (`--from timeseries.csv`, regressor least squares) or summary tables (`--tables`, fits through
//! simulation).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use sim_identify::tables::{
    Arm, Cell, CellFit, FitOptions, Kind, ParamSpec, Progress, Simulation, TableFit, Tables,
    default_params, fit_tables, predict_cells,
};

/// Identifies a rig from a record of a run (slider positions and motor currents, any trajectory;
/// `experiments/excitation.rhai` is made for it) by regressor least squares, or from summary tables
/// (peak and RMS following errors) by fits through simulation.
///
/// Examples: sim identify --from out/excitation/points/p0000/timeseries.csv --rig ideal --out out/id
///   sim identify --tables experiments/data/paper_table2_peak_error.csv
///   --tables experiments/data/paper_rms_error_slider1.csv --experiment experiments/feedforward.rhai --out out/identify
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("data").required(true).args(["from", "tables"])))]
pub struct Args {
    /// A record of a run: a `timeseries.csv` of `sim run --out` or `sim exp --series`, or of the
    /// real rig in the same columns (time_s, q_i_m, current_i_a).
    #[arg(long, value_name = "FILE.csv", conflicts_with_all = ["tables", "experiment", "set", "leave_out", "no_global_start", "viscous"])]
    pub from: Option<PathBuf>,
    /// With --from: the cutoff of the zero-phase filter applied to the regressor and the forces (Hz).
    #[arg(long, value_name = "HZ", requires = "from")]
    pub cutoff_hz: Option<f64>,
    /// With --from: the record is the simulator's, whose slider loads (friction, cable, cogging) are
    /// evaluated at the start of each servo period and held over it; a real rig's act continuously.
    #[arg(long, requires = "from")]
    pub simulated: bool,
    /// With --from: hold what the record cannot identify at the rig's values (and list them) instead
    /// of refusing the record.
    #[arg(long, requires = "from")]
    pub partial: bool,
    /// A table of measured errors (repeatable): peak errors per slider and amplitude, or slider 1's
    /// RMS errors (experiments/data/*.csv shows the columns).
    #[arg(long = "tables", value_name = "FILE.csv")]
    pub tables: Vec<PathBuf>,
    /// The experiment that made the tables: its motion, servo and the two controllers its
    /// paper_table2 report compares.
    #[arg(
        long,
        value_name = "FILE.rhai",
        default_value = "experiments/feedforward.rhai"
    )]
    pub experiment: PathBuf,
    /// The rig to start from and keep for everything not fitted (a shipped rig or a rig file). With
    /// --from, what is known of the machine (geometry, force constants; ideal when omitted); with
    /// --tables, the one the experiment's compared controllers run on when omitted.
    #[arg(long)]
    pub rig: Option<String>,
    /// Edit the experiment first, KEY=VALUE (as sim exp --set).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Leave cells out of the fit and predict them afterwards: an amplitude (`40mm`) or `rms`
    /// (repeatable).
    #[arg(long = "leave-out", value_name = "40mm|rms")]
    pub leave_out: Vec<String>,
    /// Fit viscous friction too (a sixth of the parameters more): from tables at one frequency it
    /// trades against the moving mass, and only the priors decide between them.
    #[arg(long)]
    pub viscous: bool,
    /// Start the local fit from the rig's values: no quasi-static global start, no branch search.
    #[arg(long)]
    pub no_global_start: bool,
    /// Folder for rig.toml (the identified rig) and report.md; nothing is written on failure.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// The cells a `--leave-out` word selects.
fn leave_out_filter(words: &[String]) -> Result<impl Fn(&sim_identify::tables::Cell) -> bool> {
    let mut amps = Vec::new();
    let mut rms = false;
    for w in words {
        if w == "rms" {
            rms = true;
        } else if let Some(a) = w
            .strip_suffix("mm")
            .and_then(|a| a.trim().parse::<f64>().ok())
        {
            amps.push(a);
        } else {
            bail!("--leave-out {w}: expected an amplitude with its unit (40mm) or rms");
        }
    }
    Ok(move |c: &sim_identify::tables::Cell| {
        (rms && c.figure == sim_identify::tables::Figure::Rms)
            || amps.iter().any(|a| (a - c.amplitude_mm).abs() < 1e-9)
    })
}

/// The rig's text as `--rig` resolves it (the shipped-file rule).
fn rig_text(rig: &str) -> Result<sim_plant::as_built::RigText> {
    sim_plant::as_built::RigText::resolve(rig).with_context(|| format!("reading the rig {rig}"))
}

pub fn run(args: &Args) -> Result<()> {
    if let Some(from) = &args.from {
        return from_record(from, args);
    }
    let paths: Vec<&Path> = args.tables.iter().map(PathBuf::as_path).collect();
    let all = Tables::read(&paths)?;
    let drop = leave_out_filter(&args.leave_out)?;
    let tables = all.without(&drop);
    if tables.cells.is_empty() {
        bail!("--leave-out left no cell to fit");
    }
    let sim = Simulation::new(
        &args.experiment,
        &args.set,
        args.rig.as_deref(),
        &all.amplitudes_mm(),
    )?;
    let drawing = sim_lab::machine::drawing(None, &sim.base_rig, None)?;
    let mut kinds = Kind::DEFAULT.to_vec();
    if args.viscous {
        kinds.push(Kind::Viscous);
    }
    let params = default_params(
        drawing.actuation().force_constant_n_per_a,
        drawing.joints()[0].slider_mass_kg,
        &kinds,
    );
    say!(
        "fitting {} parameters of {} to {} cells of {} ({} left out), through {} on the reduced plant",
        params.len(),
        sim.rig,
        tables.cells.len(),
        all.sources.join(", "),
        all.cells.len() - tables.cells.len(),
        args.experiment.display()
    );
    let bar = indicatif::ProgressBar::new_spinner();
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let opts = FitOptions {
        global_start: !args.no_global_start,
        branch_search: !args.no_global_start,
        ..FitOptions::default()
    };
    let fit = fit_tables(&tables, &sim, &drawing, &params, &opts, &mut |p| {
        show_progress(&bar, &p);
    })?;
    bar.finish_and_clear();
    let title = format!("The rig identified from {}", all.sources.join(", "));
    let mut report = fit.report_markdown(&title);
    let predicted = if tables.cells.len() < all.cells.len() {
        held_out(&all, &drop, &sim, &drawing, &params, &fit, &mut report)?
    } else {
        Vec::new()
    };
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let rig = fit.rig_toml(&rig_text(&sim.rig)?.text, &all.sources, &command);
    let figures = table_figures(&fit, &predicted, &title);
    write_outputs(&args.out, &rig, &report, &figures)?;
    let worst = fit
        .cells
        .iter()
        .map(|c| c.residual().abs())
        .fold(0.0, f64::max);
    let cuts_ok = fit
        .cells
        .iter()
        .filter(|c| c.cell.arm == Arm::Feedforward)
        .count();
    say!(
        "{} cells fitted, the largest deviation {:.1} % ({} feedforward cells); {} iterations, {} simulations, {:.0} s",
        fit.cells.len(),
        worst * 100.0,
        cuts_ok,
        fit.iterations,
        fit.evaluations,
        fit.elapsed_s
    );
    Ok(())
}

/// One line of the fit's progress: on the spinner, and on stderr without a terminal.
fn show_progress(bar: &indicatif::ProgressBar, p: &Progress) {
    match p {
        Progress::Stage(s) => {
            bar.set_message(s.to_string());
            if bar.is_hidden() {
                eprintln!("{s}");
            }
        }
        Progress::Iteration { k, cost } => {
            bar.set_message(format!(
                "Levenberg-Marquardt: iteration {k}, cost {cost:.3}"
            ));
            if !bar.is_hidden() {
                return;
            }
            eprintln!("iteration {k}: cost {cost:.3}");
        }
    }
}

/// The cells `--leave-out` kept out of the fit, predicted by it: appended to the report as a
/// table and said in one line; the predictions.
fn held_out(
    all: &Tables,
    drop: &impl Fn(&Cell) -> bool,
    sim: &Simulation,
    drawing: &sim_model::Platform,
    params: &[ParamSpec],
    fit: &TableFit,
    report: &mut String,
) -> Result<Vec<CellFit>> {
    let held: Vec<_> = all.cells.iter().filter(|c| drop(c)).copied().collect();
    let held = Tables {
        cells: held,
        sources: all.sources.clone(),
    };
    let predicted = predict_cells(&held, sim, drawing, params, &fit.estimate)?;
    let worst = predicted
        .iter()
        .map(|c| c.residual().abs())
        .fold(0.0, f64::max);
    report.push_str(&format!(
        "\n## Held out\n\n{} cells left out of the fit and predicted by it: the largest deviation {:.1} %.\n\n\
         | cell | measured (um) | predicted (um) | predicted / measured - 1 |\n|---|---|---|---|\n",
        predicted.len(),
        worst * 100.0
    ));
    for c in &predicted {
        report.push_str(&format!(
            "| {} | {:.1} | {:.1} | {:+.1} % |\n",
            c.cell.name(),
            c.cell.value_m * 1e6,
            c.fitted_m * 1e6,
            c.residual() * 100.0
        ));
    }
    say!(
        "held out: {} cells predicted within {:.1} %",
        predicted.len(),
        worst * 100.0
    );
    Ok(predicted)
}

/// Writes the identified rig, the figures and the report into `out`, after checking that the rig
/// loads back as any rig does; nothing is written when it does not. Without a graphics adapter the
/// report says that the figures were skipped and why.
fn write_outputs(
    out: &Path,
    rig: &str,
    report: &str,
    figures: &[sim_figures::Figure],
) -> Result<()> {
    sim_plant::MachineAsBuilt::from_toml_str(rig, "the identified rig", None, &Default::default())
        .context("the identified rig does not load back")?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut report = report.to_string();
    if !figures.is_empty() {
        let written = crate::figures::write(figures, out);
        report.push_str("\n## Figures\n\n");
        for (title, file) in &written.files {
            let rel = file.strip_prefix(out).unwrap_or(file);
            report.push_str(&format!("![{title}]({})\n\n", rel.display()));
        }
        if let Some(why) = &written.skipped {
            report.push_str(&format!("Figures skipped: {why}\n"));
            say!("figures skipped: {why}");
        }
    }
    for (name, text) in [("rig.toml", rig), ("report.md", report.as_str())] {
        let path = out.join(name);
        sim_lab::record::write_atomic(&path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    say!(
        "wrote {} and {}",
        out.join("rig.toml").display(),
        out.join("report.md").display()
    );
    Ok(())
}

/// The time-series route: a record, what is known of the machine, regressor least squares.
fn from_record(from: &Path, args: &Args) -> Result<()> {
    use sim_identify::timeseries::{LoadTiming, Options, Status, TimeSeries, identify};
    let t0 = std::time::Instant::now();
    let rig = args.rig.as_deref().unwrap_or("ideal");
    let known = sim_plant::MachineAsBuilt::load_with(rig, &Default::default())?;
    let drawing = sim_lab::machine::drawing(None, &known, None)?;
    let record = TimeSeries::read(from)?;
    let mut opts = Options {
        require_all: !args.partial,
        load_timing: if args.simulated {
            LoadTiming::HeldOverPeriod
        } else {
            LoadTiming::Continuous
        },
        ..Options::default()
    };
    if let Some(c) = args.cutoff_hz {
        opts.cutoff_hz = c;
    }
    say!(
        "identifying from {} ({} samples, {:.1} s at {:.0} Hz), knowing {}",
        from.display(),
        record.len(),
        record.len() as f64 * record.dt_s,
        1.0 / record.dt_s,
        known.source
    );
    let fit = identify(&record, &drawing, &known, &opts)?;
    let text = rig_text(rig)?;
    let text = (!text.builtin).then_some(text.text);
    let rig_out = fit.rig_toml(text.as_deref());
    write_outputs(&args.out, &rig_out, &fit.report_markdown(), &[])?;
    let count = |st: Status| fit.estimates.iter().filter(|e| e.status == st).count();
    say!(
        "{} parameters: {} identified, {} only in combination, {} held at the rig's values ({} structural, {} not excited); base condition number {:.1}; {:.2} s",
        fit.estimates.len(),
        count(Status::Identified),
        count(Status::InCombination),
        count(Status::HeldAtKnown) + count(Status::Structural) + count(Status::NotExcited),
        count(Status::Structural),
        count(Status::NotExcited),
        fit.condition_number,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The table fit's figures: measured beside fitted per cell, and the residuals, a panel for each
/// of the tables' groups (peaks without and with feedforward, the RMS values); cells held out of
/// the fit appear as predicted.
fn table_figures(
    fit: &sim_identify::tables::TableFit,
    held: &[sim_identify::tables::CellFit],
    title: &str,
) -> Vec<sim_figures::Figure> {
    use sim_figures::Figure;
    use sim_identify::tables::Figure as Kind;
    let groups = [
        (
            Kind::Peak,
            Some(Arm::Baseline),
            "peak error, the servo alone",
        ),
        (
            Kind::Peak,
            Some(Arm::Feedforward),
            "peak error, with feedforward",
        ),
        (Kind::Rms, None, "RMS error"),
    ];
    let (values, residuals): (Vec<_>, Vec<_>) = groups
        .into_iter()
        .filter_map(|(kind, arm, name)| group_panels(fit, held, kind, arm, name))
        .unzip();
    vec![
        Figure {
            title: "Measured and fitted following errors".into(),
            subtitle: title.into(),
            panels: values,
            columns: 1,
        },
        Figure {
            title: "Residuals of the fit".into(),
            subtitle: title.into(),
            panels: residuals,
            columns: 1,
        },
    ]
}

/// The panels of one group of the tables' cells (one figure kind, one arm or both): measured
/// beside fitted (and held-out predictions), and the residuals. None when the group has no cell.
fn group_panels(
    fit: &sim_identify::tables::TableFit,
    held: &[sim_identify::tables::CellFit],
    kind: sim_identify::tables::Figure,
    arm: Option<Arm>,
    name: &str,
) -> Option<(sim_figures::Panel, sim_figures::Panel)> {
    use sim_figures::{Panel, Series, Style};
    use sim_identify::tables::Figure as Kind;
    let mut cells: Vec<(&sim_identify::tables::CellFit, bool)> = fit
        .cells
        .iter()
        .map(|c| (c, false))
        .chain(held.iter().map(|c| (c, true)))
        .filter(|(c, _)| c.cell.figure == kind && arm.is_none_or(|a| c.cell.arm == a))
        .collect();
    if cells.is_empty() {
        return None;
    }
    cells.sort_by(|a, b| {
        (a.0.cell.arm, a.0.cell.slider)
            .cmp(&(b.0.cell.arm, b.0.cell.slider))
            .then(a.0.cell.amplitude_mm.total_cmp(&b.0.cell.amplitude_mm))
    });
    let categories: Vec<String> = cells
        .iter()
        .map(|(c, _)| match (kind, c.cell.arm) {
            (Kind::Peak, _) => format!("s{} {}", c.cell.slider, c.cell.amplitude_mm),
            (Kind::Rms, Arm::Baseline) => format!("{}", c.cell.amplitude_mm),
            (Kind::Rms, Arm::Feedforward) => format!("{} FF", c.cell.amplitude_mm),
        })
        .collect();
    let series =
        |name: &str,
         color: usize,
         style: Style,
         f: &dyn Fn(&sim_identify::tables::CellFit, bool) -> Option<f64>| Series {
            name: name.into(),
            points: cells
                .iter()
                .enumerate()
                .filter_map(|(i, (c, h))| f(c, *h).map(|y| [i as f64, y]))
                .collect(),
            error: Vec::new(),
            style,
            color,
        };
    // A cell is fitted or held out, never both: the two share one slot beside the measured.
    let mut v = vec![
        series("measured", 6, Style::Bars, &|c, _| {
            Some(c.cell.value_m * 1e6)
        }),
        series("fitted", 0, Style::Bars, &|c, h| {
            (!h).then_some(c.fitted_m * 1e6)
        }),
    ];
    let mut r = vec![series("fitted", 0, Style::Bars, &|c, h| {
        (!h).then_some(c.residual() * 100.0)
    })];
    if !held.is_empty() {
        v.push(series(
            "predicted (held out)",
            1,
            Style::BarsSharedSlot,
            &|c, h| h.then_some(c.fitted_m * 1e6),
        ));
        r.push(series(
            "predicted (held out)",
            1,
            Style::BarsSharedSlot,
            &|c, h| h.then_some(c.residual() * 100.0),
        ));
    }
    let n = categories.len() as f64;
    for sign in [1.0, -1.0] {
        r.push(Series {
            name: "+-5 %".into(),
            points: vec![[-0.5, 5.0 * sign], [n - 0.5, 5.0 * sign]],
            error: Vec::new(),
            style: Style::Dashed,
            color: 6,
        });
    }
    let x_label = if kind == Kind::Peak {
        "slider and amplitude (mm)"
    } else {
        "slider 1, amplitude (mm); FF: with feedforward"
    };
    Some((
        Panel {
            title: name.into(),
            x_label: x_label.into(),
            y_label: "following error (um)".into(),
            log_x: false,
            log_y: false,
            x_categories: categories.clone(),
            series: v,
        },
        Panel {
            title: name.into(),
            x_label: x_label.into(),
            y_label: "fitted / measured - 1 (%)".into(),
            log_x: false,
            log_y: false,
            x_categories: categories,
            series: r,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_identify::tables::{CellFit, TableFit};

    /// A fit of the paper's tables with made-up residuals (+-8 %), a quarter of them held out.
    fn made_up() -> (TableFit, Vec<CellFit>) {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let t = Tables::read(&[
            root.join("experiments/data/paper_table2_peak_error.csv")
                .as_path(),
            root.join("experiments/data/paper_rms_error_slider1.csv")
                .as_path(),
        ])
        .expect("the paper's tables");
        let fits: Vec<CellFit> = t
            .cells
            .iter()
            .enumerate()
            .map(|(i, c)| CellFit {
                cell: *c,
                start_m: c.value_m,
                fitted_m: c.value_m * (1.0 + 0.065 * ((i as f64) * 0.7).sin()),
            })
            .collect();
        let (held, fitted): (Vec<_>, Vec<_>) =
            fits.into_iter().partition(|c| c.cell.amplitude_mm == 40.0);
        let params = default_params(75.0, 2.0, &Kind::ALL);
        let n = params.len();
        let fit = TableFit {
            start: params.iter().map(|p| p.prior).collect(),
            estimate: params.iter().map(|p| p.prior).collect(),
            uncertainty: params.iter().map(|p| p.prior_sigma).collect(),
            correlation: nalgebra::DMatrix::identity(n, n),
            params,
            cells: fitted,
            scale: 1.0,
            costs: vec![1.0],
            iterations: 1,
            evaluations: 1,
            elapsed_s: 0.0,
            rig: "zhai2024".into(),
            static_load_n: vec![9.463; 6],
        };
        (fit, held)
    }

    #[test]
    fn the_table_figures_have_every_cell_once_in_its_group() {
        let (fit, held) = made_up();
        let figs = table_figures(&fit, &held, "made up");
        assert_eq!(figs.len(), 2);
        for f in &figs {
            assert_eq!(f.panels.len(), 3, "{}", f.title);
            let cats: usize = f.panels.iter().map(|p| p.x_categories.len()).sum();
            assert_eq!(cats, 56, "{}", f.title);
        }
        // Measured: one bar per cell; fitted and predicted share the cells between them.
        let values = &figs[0];
        let count = |name: &str| -> usize {
            values
                .panels
                .iter()
                .flat_map(|p| p.series.iter().filter(|s| s.name == name))
                .map(|s| s.points.len())
                .sum()
        };
        assert_eq!(count("measured"), 56);
        assert_eq!(count("fitted") + count("predicted (held out)"), 56);
        assert_eq!(count("predicted (held out)"), held.len());
        // A residual bar is fitted / measured - 1 in percent.
        let r = &figs[1].panels[0].series[0];
        let c = fit
            .cells
            .iter()
            .find(|c| {
                c.cell.figure == sim_identify::tables::Figure::Peak
                    && c.cell.arm == Arm::Baseline
                    && c.cell.slider == 1
                    && c.cell.amplitude_mm == 10.0
            })
            .expect("the cell");
        assert!((r.points[0][1] - c.residual() * 100.0).abs() < 1e-12);
        if let Ok(dir) = std::env::var("SIM_FIGURE_OUT") {
            let w = crate::figures::write(&figs, Path::new(&dir));
            assert!(w.skipped.is_none(), "{:?}", w.skipped);
        }
    }
}
