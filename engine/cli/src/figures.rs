//! Figures written by `sim run` and `sim exp` into `DIR/figures/`. Without a graphics adapter the
//! numbers are still all written, and the run says plainly that figures were skipped and why.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use sim_figures::{
    Figure, Offscreen, bar_figure, default_figure_spec, metric_figure, series_figure, slug,
};
use sim_lab::RunRecord;
use sim_lab::experiment::{
    Experiment, FigureKind, FigureSpec, FigureY, Point, Results, SeriesKind, describe,
};

/// What became of the figures.
#[derive(Debug, Default)]
pub struct Written {
    /// (title, file) of every figure written.
    pub files: Vec<(String, PathBuf)>,
    /// Each figure's data (`NN-<slug>.csv`), written whether or not the figures could be drawn.
    pub data: Vec<PathBuf>,
    /// Why figures were not drawn (no adapter, a write failing), if they were not.
    pub skipped: Option<String>,
    /// The adapter that drew them.
    pub adapter: Option<String>,
    /// Figures left out, and why (no point selected, no time series kept).
    pub notes: Vec<String>,
}

/// Renders `figures` into `dir/figures/NN-<slug>.png`, each with its data beside it as
/// `NN-<slug>.csv` (written first: the data need no graphics adapter).
pub fn write(figures: &[Figure], dir: &Path) -> Written {
    let mut out = Written::default();
    if figures.is_empty() {
        return out;
    }
    let folder = dir.join("figures");
    if let Err(e) = std::fs::create_dir_all(&folder) {
        out.skipped = Some(format!("{}: {e}", folder.display()));
        return out;
    }
    let stem = |i: usize, fig: &Figure| folder.join(format!("{:02}-{}", i + 1, slug(&fig.title)));
    for (i, fig) in figures.iter().enumerate() {
        let file = stem(i, fig).with_extension("csv");
        if let Err(e) = sim_lab::record::write_atomic(&file, fig.csv().as_bytes()) {
            out.skipped = Some(format!("{}: {e}", file.display()));
            return out;
        }
        out.data.push(file);
    }
    let mut off = match Offscreen::new() {
        Ok(o) => o,
        Err(e) => {
            out.skipped = Some(e.to_string());
            return out;
        }
    };
    out.adapter = Some(off.adapter.clone());
    for (i, fig) in figures.iter().enumerate() {
        let file = stem(i, fig).with_extension("png");
        match sim_figures::save_figure(&mut off, fig, &file) {
            Ok(_) => out.files.push((fig.title.clone(), file)),
            Err(e) => {
                out.skipped = Some(e.to_string());
                return out;
            }
        }
    }
    out
}

/// The figures an experiment declares (or its default one), with the series figures' records
/// taken from `records`; and a note for each figure left out.
pub fn experiment_figures(
    exp: &Experiment,
    results: &Results,
    records: &BTreeMap<usize, RunRecord>,
) -> (Vec<Figure>, Vec<String>) {
    let specs: Vec<FigureSpec> = if exp.base.figures.is_empty() {
        default_figure_spec(results).into_iter().collect()
    } else {
        exp.base.figures.clone()
    };
    let mut notes = Vec::new();
    let figures = specs
        .iter()
        .filter_map(|spec| match spec.y {
            FigureY::Series(kind) if spec.kind == FigureKind::Series => {
                let runs: Vec<(String, &RunRecord)> = results
                    .points
                    .iter()
                    .filter(|p| spec.selects(&p.values))
                    .filter_map(|p| {
                        let label = sim_figures::build::series_label(&spec.series, &p.values);
                        Some((label, records.get(&p.index)?))
                    })
                    .collect();
                // Points kept by --resume have no time series in memory.
                (!runs.is_empty()).then(|| {
                    let subtitle = format!(
                        "{}: {}",
                        results.experiment,
                        describe(&spec.filter)
                    );
                    series_figure(&spec.title, &subtitle, kind, &runs)
                })
            }
            _ if spec.kind == FigureKind::Bars => Some(bar_figure(spec, results)),
            _ => Some(metric_figure(spec, results)),
        }
        .filter(Figure::has_data)
        .or_else(|| {
            notes.push(format!(
                "\"{}\": no point with {} (completed, with its time series in memory for a series figure)",
                spec.title,
                if spec.filter.is_empty() { "data".to_string() } else { describe(&spec.filter) }
            ));
            None
        }))
        .collect();
    (figures, notes)
}

/// Whether any series figure of `exp` shows point `p` (its record is then kept for drawing).
pub fn wants_record(exp: &Experiment, p: &Point) -> bool {
    exp.base
        .figures
        .iter()
        .any(|f| f.kind == FigureKind::Series && f.selects(&p.values))
}

/// The records kept for series figures, by point index.
pub type Kept = Mutex<BTreeMap<usize, RunRecord>>;

/// The figures of one `sim run`: following error, commands and currents (with the limit) per
/// slider, and the instruments' spectra.
pub fn run_figures(record: &RunRecord) -> Vec<Figure> {
    let s = &record.summary;
    let subtitle = format!(
        "{} on {}, {}, period {} ms{}",
        s.controller,
        s.backend.name,
        s.motion.label,
        s.servo_period_s * 1e3,
        if s.status.is_completed() {
            String::new()
        } else {
            format!("; FAILED: {}", s.error.clone().unwrap_or_default())
        }
    );
    let runs = [(s.controller.clone(), record)];
    let mut figures = vec![
        series_figure(
            "Following error per slider",
            &subtitle,
            SeriesKind::FollowingError,
            &runs,
        ),
        series_figure(
            "Force command and its feedforward part",
            &subtitle,
            SeriesKind::Command,
            &runs,
        ),
        series_figure(
            "Motor current per slider with the drive chain's limit",
            &subtitle,
            SeriesKind::Current,
            &runs,
        ),
    ];
    // The instruments' spectra, where they were simulated (they read NaN on the rig).
    let spectra = series_figure(
        "Spectra of the interferometer and the accelerometer",
        &subtitle,
        SeriesKind::Spectrum,
        &runs,
    );
    if spectra.has_data() {
        figures.push(spectra);
    }
    figures
}

/// The markdown that shows written figures (paths relative to `dir`).
pub fn markdown(w: &Written, dir: &Path) -> String {
    let mut md = String::from("## Figures\n\n");
    if let Some(why) = &w.skipped {
        md.push_str(&format!("Figures were skipped: {why}.\n\n"));
    }
    for n in &w.notes {
        md.push_str(&format!("Left out: {n}.\n\n"));
    }
    for (title, file) in &w.files {
        let rel = file.strip_prefix(dir).unwrap_or(file);
        let data = rel.with_extension("csv");
        md.push_str(&format!(
            "![{title}]({})\n\nData: [{}]({})\n\n",
            rel.display(),
            data.display(),
            data.display()
        ));
    }
    if w.files.is_empty() && !w.data.is_empty() {
        md.push_str("Each figure's data: ");
        let links: Vec<String> = w
            .data
            .iter()
            .map(|f| {
                let rel = f.strip_prefix(dir).unwrap_or(f);
                format!("[{}]({})", rel.display(), rel.display())
            })
            .collect();
        md.push_str(&links.join(", "));
        md.push_str("\n\n");
    }
    if let Some(a) = &w.adapter {
        md.push_str(&format!("Rendered offscreen with wgpu on {a}.\n"));
    }
    md
}

/// Prints what became of the figures.
pub fn report(w: &Written) {
    for n in &w.notes {
        eprintln!("figure left out: {n}");
    }
    if let Some(why) = &w.skipped {
        eprintln!(
            "figures skipped: {why}; the numbers are all written{}",
            if w.data.is_empty() {
                ""
            } else {
                ", each figure's data too (figures/*.csv)"
            }
        );
    } else if !w.files.is_empty() {
        say!(
            "wrote {} figures with their data beside them as CSV ({})",
            w.files.len(),
            w.adapter.clone().unwrap_or_default()
        );
    }
}
