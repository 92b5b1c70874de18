//! Figures from what runs leave: an experiment's results (a metric against a swept value) and runs'
//! time series (following error and commands per slider, the paper's Figs. 6-7). Units are chosen
//! here, at the edge: micrometres, per cent, degrees, mV/(m/s^2).

use std::collections::BTreeMap;

use serde_json::Value;
use sim_control::run::Phase;
use sim_lab::RunRecord;
use sim_lab::experiment::{
    Channel, CrossAxis, FigureSpec, FigureY, Metric, Plotted, PointResult, Quantity, Results,
    SeriesKind, Statistic,
};

use crate::figure::{Figure, Panel, Series, Style};

/// Most points a time series is drawn with; longer ones keep each bucket's minimum and maximum,
/// so peaks survive.
pub const MAX_SERIES_POINTS: usize = 4000;

/// How a quantity is shown: its axis label (with the unit) and the factor from its SI value. A
/// quantity per channel is labelled as any channel's.
pub fn metric_axis(q: Quantity) -> (String, f64) {
    let named = |label: &str, unit: &str, scale: f64| (format!("{label} ({unit})"), scale);
    let degrees = 180.0 / std::f64::consts::PI;
    let m = match q {
        Quantity::Slider { index, statistic } => {
            let what = match statistic {
                Statistic::Peak => "peak",
                Statistic::Rms => "RMS",
            };
            return named(
                &format!("{what} following error, slider {}", index + 1),
                "µm",
                1e6,
            );
        }
        Quantity::CrossAxis { which, .. } => {
            return match which {
                CrossAxis::Measured | CrossAxis::True => {
                    named("cross-axis sensitivity", "%", 100.0)
                }
                CrossAxis::ExpandedUncertainty => named("expanded uncertainty (k = 2)", "%", 100.0),
            };
        }
        Quantity::SensitivityDeviation => {
            return named("deviation from the configured sensor", "ppm", 1e6);
        }
        Quantity::RelativeExpandedUncertainty => {
            return named("expanded uncertainty (k = 2)", "ppm", 1e6);
        }
        Quantity::Metric(m) => m,
    };
    match m {
        Metric::PeakErrorMax => named("peak following error, worst slider", "µm", 1e6),
        Metric::RmsErrorMax => named("RMS following error, worst slider", "µm", 1e6),
        Metric::PeakErrorMean => named("peak following error, mean of the sliders", "µm", 1e6),
        Metric::RmsErrorMean => named("RMS following error, mean of the sliders", "µm", 1e6),
        Metric::HarmonicDistortion => named("harmonic distortion", "%", 100.0),
        Metric::Transverse => named("transverse vibration ratio", "%", 100.0),
        Metric::RawTransverse => named("transverse ratio of the raw channels", "%", 100.0),
        Metric::Sensitivity => named("sensitivity", "mV/(m/s²)", 1e3),
        Metric::SensitivityPhase => named("sensitivity phase", "degrees", degrees),
        // The rest by the unit their name ends in, the words before it as the label.
        _ => {
            let name = m.key();
            let (stem, unit, scale) = if let Some(s) = name.strip_suffix("_v_per_m_s2") {
                (s, "mV/(m/s²)", 1e3)
            } else if let Some(s) = name.strip_suffix("_m_s2") {
                (s, "m/s²", 1.0)
            } else if let Some(s) = name.strip_suffix("_rad") {
                (s, "degrees", degrees)
            } else if let Some(s) = name.strip_suffix("_m") {
                (s, "µm", 1e6)
            } else {
                (name.as_str(), "", 1.0)
            };
            let label = stem.replace('_', " ");
            if unit.is_empty() {
                (label, scale)
            } else {
                named(&label, unit, scale)
            }
        }
    }
}

/// How a swept key is shown on an axis: its label (with the unit) and the factor from its value
/// as declared.
pub fn key_axis(key: &str) -> (String, f64) {
    let (label, unit, scale) = key_parts(key);
    if unit.is_empty() {
        (label, scale)
    } else {
        (format!("{label} ({unit})"), scale)
    }
}

/// A panel's title for the points whose `key` is `value`: "payload 5 kg", "axis z".
pub fn panel_title(key: &str, value: &Value) -> String {
    let (label, unit, scale) = key_parts(key);
    let shown = match value.as_f64() {
        Some(x) => crate::figure::tick_label(x * scale),
        None => value_text(value),
    };
    if unit.is_empty() {
        format!("{label} {shown}")
    } else {
        format!("{label} {shown} {unit}")
    }
}

/// A key's words, its unit as shown and the factor to it.
fn key_parts(key: &str) -> (String, &'static str, f64) {
    match key {
        "rig_off" => return ("imperfection switched off".into(), "", 1.0),
        "rig_only" => return ("imperfection alone on the drawing".into(), "", 1.0),
        _ => {}
    }
    let stem = key.rsplit('.').next().unwrap_or(key);
    let (stem, unit, scale) = [
        ("_mm", "mm", 1.0),
        ("_deg", "degrees", 1.0),
        ("_hz", "Hz", 1.0),
        ("_kg", "kg", 1.0),
        ("_s", "s", 1.0),
    ]
    .iter()
    .find_map(|(suffix, unit, scale)| stem.strip_suffix(suffix).map(|s| (s, *unit, *scale)))
    .unwrap_or(if stem.ends_with("error") {
        // Fractions (a model's relative error) in per cent.
        (stem, "%", 100.0)
    } else {
        (stem, "", 1.0)
    });
    (stem.replace('_', " "), unit, scale)
}

/// A value as a label shows it.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => n
            .as_f64()
            .map(crate::figure::tick_label)
            .unwrap_or_default(),
        // A list of names (the imperfections switched off): the names, or "none".
        Value::Array(a) if a.is_empty() => "none".into(),
        Value::Array(a) if a.iter().all(Value::is_string) => a
            .iter()
            .filter_map(Value::as_str)
            .map(|s| s.replace('_', " "))
            .collect::<Vec<_>>()
            .join(", "),
        other => other.to_string(),
    }
}

/// The label of a point's series: the values of `keys`, the controller's label as it is and any
/// other key with its name and unit (`amplitude 10 mm`).
pub fn series_label(keys: &[String], values: &BTreeMap<String, Value>) -> String {
    keys.iter()
        .map(|k| match (k.as_str(), values.get(k)) {
            ("controller", v) => v.map(value_text).unwrap_or_default(),
            (_, Some(v)) => panel_title(k, v),
            (_, None) => key_axis(k).0,
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Colours by series label, in the order of first appearance, the same in every panel.
#[derive(Default)]
struct Colors(Vec<String>);

impl Colors {
    fn of(&mut self, label: &str) -> usize {
        match self.0.iter().position(|l| l == label) {
            Some(i) => i,
            None => {
                self.0.push(label.to_string());
                self.0.len() - 1
            }
        }
    }
}

/// What a metric figure's panels share: the declaration, the units' scales, and whether the
/// quantity is per channel (`<c>`) and the figure has one group of points.
struct MetricAxes<'a> {
    spec: &'a FigureSpec,
    /// What the figure plots of each point.
    y: &'a Plotted,
    x_scale: f64,
    y_scale: f64,
    c_mode: bool,
    one_group: bool,
}

impl MetricAxes<'_> {
    /// A point's x in the figure's unit.
    fn x_of(&self, p: &PointResult) -> Option<f64> {
        p.values
            .get(&self.spec.x)
            .and_then(Value::as_f64)
            .map(|x| x * self.x_scale)
    }

    /// `<c>` in the quantity: one series per channel (x, y, z) that has a value.
    fn channels(&self) -> Vec<Option<Channel>> {
        if self.c_mode {
            Channel::ALL.into_iter().map(Some).collect()
        } else {
            vec![None]
        }
    }

    /// The measured series of a panel's points: one per combination of `series` (and per
    /// channel), sorted by x, with error bars when the figure declares them.
    fn measured(&self, points: &[&PointResult], colors: &mut Colors) -> Vec<Series> {
        let spec = self.spec;
        let mut groups: Vec<(String, Vec<&PointResult>)> = Vec::new();
        for p in points.iter().copied() {
            let label = series_label(&spec.series, &p.values);
            match groups.iter_mut().find(|(l, _)| *l == label) {
                Some((_, ps)) => ps.push(p),
                None => groups.push((label, vec![p])),
            }
        }
        let mut series: Vec<Series> = Vec::new();
        for (label, mut ps) in groups {
            // With one series of points in the whole figure, the channel alone names a line.
            let label = if self.one_group && self.c_mode {
                String::new()
            } else {
                label
            };
            ps.sort_by(|a, b| {
                self.x_of(a)
                    .partial_cmp(&self.x_of(b))
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
            for c in self.channels() {
                let y = self.y.at(c);
                let mut points = Vec::new();
                let mut error = Vec::new();
                for p in &ps {
                    if let (Some(x), Some(v)) = (self.x_of(p), y.and_then(|y| y.of(p))) {
                        points.push([x, v * self.y_scale]);
                        let e = spec
                            .error
                            .as_ref()
                            .and_then(|e| e.at(c)?.of(p))
                            .map_or(0.0, |e| e * self.y_scale);
                        error.push(e);
                    }
                }
                if points.is_empty() && c.is_some() {
                    // The excited axis's own channel has no cross-axis term.
                    continue;
                }
                if spec.error.is_none() {
                    error.clear();
                }
                let name = match (c.map(Channel::name), label.is_empty()) {
                    (Some(c), true) => format!("channel {c}"),
                    (Some(c), false) => format!("{label}, channel {c}"),
                    (None, _) => label.clone(),
                };
                series.push(Series {
                    color: colors.of(&name),
                    name,
                    points,
                    error,
                    style: Style::LineMarkers,
                });
            }
        }
        series
    }

    /// The reference quantity `r` of a panel's points as dashed lines: per channel in the
    /// channel's colour (of the `measured` series), else in the paper's grey.
    fn reference(&self, points: &[&PointResult], r: &Plotted, measured: &[Series]) -> Vec<Series> {
        let mut series = Vec::new();
        for c in self.channels() {
            let Some(r) = r.at(c) else {
                continue;
            };
            let mut pts: Vec<[f64; 2]> = points
                .iter()
                .filter_map(|p| Some([self.x_of(p)?, r.of(p)? * self.y_scale]))
                .collect();
            if pts.is_empty() && c.is_some() {
                continue;
            }
            pts.sort_by(|a, b| a[0].partial_cmp(&b[0]).unwrap_or(std::cmp::Ordering::Equal));
            pts.dedup_by(|a, b| a[0] == b[0]);
            let (name, color) = match c {
                // Per channel, in the channel's colour, so each dashed line is read against its
                // own measured one.
                Some(c) => {
                    let c = c.name();
                    let name = format!("{}, channel {c}", reference_name(r));
                    let color = measured
                        .iter()
                        .find(|s| {
                            s.style == Style::LineMarkers
                                && s.name.ends_with(&format!("channel {c}"))
                        })
                        .map_or(6, |s| s.color);
                    (name, color)
                }
                None => (reference_name(r), 6),
            };
            series.push(Series {
                color,
                name,
                points: pts,
                error: Vec::new(),
                style: Style::Dashed,
            });
        }
        series
    }

    /// The paper's numbers of this panel (its axis), as open markers in the paper's grey.
    fn paper(&self, paper: sim_lab::experiment::PaperData, points: &[&PointResult]) -> Vec<Series> {
        let value = self
            .spec
            .panel
            .as_ref()
            .and_then(|k| points.first()?.values.get(k).map(value_text));
        sim_lab::experiment::paper_series(paper)
            .into_iter()
            .filter(|ps| ps.panel == value)
            .map(|ps| Series {
                color: 6,
                points: ps
                    .points
                    .iter()
                    .map(|p| [p[0] * self.x_scale, p[1] * self.y_scale])
                    .collect(),
                name: ps.name,
                error: Vec::new(),
                style: Style::Markers,
            })
            .collect()
    }
}

/// The figure `spec` (kind "metric") of `results`: one panel per value of `spec.panel`, one series
/// per combination of `spec.series`, the points sorted by x. Failed points are left out and
/// counted in the subtitle.
pub fn metric_figure(spec: &FigureSpec, results: &Results) -> Figure {
    let Some(y) = point_quantity(spec) else {
        return no_figure(spec, results);
    };
    let (y_label, y_scale) = metric_axis(y.first());
    let (x_label, x_scale) = key_axis(&spec.x);
    let selected: Vec<&PointResult> = results
        .points
        .iter()
        .filter(|p| spec.selects(&p.values))
        .collect();
    let failed = selected.iter().filter(|p| !p.status.is_completed()).count();
    let mut panels: Vec<(String, Vec<&PointResult>)> = Vec::new();
    for p in selected.iter().filter(|p| p.status.is_completed()) {
        let title = match &spec.panel {
            Some(k) => p
                .values
                .get(k)
                .map(|v| panel_title(k, v))
                .unwrap_or_default(),
            None => String::new(),
        };
        match panels.iter_mut().find(|(t, _)| *t == title) {
            Some((_, ps)) => ps.push(p),
            None => panels.push((title, vec![p])),
        }
    }
    let mut colors = Colors::default();
    let c_mode = y.is_per_channel();
    let one_group = {
        let mut labels: Vec<String> = panels
            .iter()
            .flat_map(|(_, ps)| ps.iter().map(|p| series_label(&spec.series, &p.values)))
            .collect();
        labels.sort();
        labels.dedup();
        labels.len() <= 1
    };
    if c_mode && one_group {
        // Each channel keeps its colour in every panel: x, y, z the palette's first three.
        for c in ["x", "y", "z"] {
            colors.of(&format!("channel {c}"));
        }
    }
    let m = MetricAxes {
        spec,
        y,
        x_scale,
        y_scale,
        c_mode,
        one_group,
    };
    let panels = panels
        .into_iter()
        .map(|(title, points)| {
            let mut series = m.measured(&points, &mut colors);
            if let Some(r) = &spec.reference {
                let reference = m.reference(&points, r, &series);
                series.extend(reference);
            }
            if let Some(paper) = spec.paper {
                series.extend(m.paper(paper, &points));
            }
            Panel {
                title,
                x_label: x_label.clone(),
                y_label: y_label.clone(),
                log_x: spec.log_x,
                log_y: spec.log_y,
                x_categories: Vec::new(),
                series,
            }
        })
        .collect::<Vec<_>>();
    let mut subtitle = format!("{}: {}", results.experiment, results.title);
    if let Some(e) = &spec.error {
        subtitle.push_str(&format!("; bars: {}", metric_axis(e.first()).0));
    }
    if failed > 0 {
        subtitle.push_str(&format!("; {failed} failed points not shown"));
    }
    let columns = if panels.len() > 3 {
        2
    } else {
        panels.len().max(1)
    };
    Figure {
        title: spec.title.clone(),
        subtitle,
        panels,
        columns,
    }
}

/// The figure `spec` (kind "bars") of `results`: one group of bars per value of `spec.x` (any
/// value, in the order the points have them), one bar per series in each group, the height the
/// metric `spec.y`. Failed points are left out and counted in the subtitle.
pub fn bar_figure(spec: &FigureSpec, results: &Results) -> Figure {
    let Some(y_quantity) = point_quantity(spec).and_then(|y| y.at(None)) else {
        return no_figure(spec, results);
    };
    let (y_label, y_scale) = metric_axis(y_quantity);
    let selected: Vec<&PointResult> = results
        .points
        .iter()
        .filter(|p| spec.selects(&p.values))
        .collect();
    let failed = selected.iter().filter(|p| !p.status.is_completed()).count();
    let mut categories: Vec<String> = Vec::new();
    let mut colors = Colors::default();
    let mut series: Vec<Series> = Vec::new();
    // A point without a value of x is not in this figure.
    for p in selected
        .iter()
        .filter(|p| p.status.is_completed() && p.values.contains_key(&spec.x))
    {
        let category = p.values.get(&spec.x).map(value_text).unwrap_or_default();
        let x = match categories.iter().position(|c| *c == category) {
            Some(i) => i,
            None => {
                categories.push(category);
                categories.len() - 1
            }
        };
        let Some(y) = y_quantity.of(p) else {
            continue;
        };
        let name = series_label(&spec.series, &p.values);
        let color = colors.of(&name);
        match series.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push([x as f64, y * y_scale]),
            None => series.push(Series {
                name,
                points: vec![[x as f64, y * y_scale]],
                error: Vec::new(),
                style: Style::Bars,
                color,
            }),
        }
    }
    let mut subtitle = format!("{}: {}", results.experiment, results.title);
    if failed > 0 {
        subtitle.push_str(&format!("; {failed} failed points not shown"));
    }
    Figure {
        title: spec.title.clone(),
        subtitle,
        // The category names stand where an axis title would hide the middle one: the panel's
        // title names them instead.
        panels: vec![Panel {
            title: key_axis(&spec.x).0,
            x_label: String::new(),
            y_label,
            log_x: false,
            log_y: spec.log_y,
            x_categories: categories,
            series,
        }],
        columns: 1,
    }
}

/// What the figure `spec` plots of each point; none for a time series.
fn point_quantity(spec: &FigureSpec) -> Option<&Plotted> {
    match &spec.y {
        FigureY::Point(y) => Some(y),
        FigureY::Series(_) => None,
    }
}

/// The figure without data of a declaration its builder cannot draw (a time series handed to a
/// metric or bars figure, which an experiment's checks refuse before it runs).
fn no_figure(spec: &FigureSpec, results: &Results) -> Figure {
    Figure {
        title: spec.title.clone(),
        subtitle: format!("{}: {}", results.experiment, results.title),
        panels: Vec::new(),
        columns: 1,
    }
}

/// A reference line's name: the configured sensor's for its true values, else the quantity's.
fn reference_name(r: Quantity) -> String {
    let configured = matches!(
        r,
        Quantity::Metric(
            Metric::TrueSensitivity
                | Metric::TruePhase
                | Metric::TrueColumnRe(_)
                | Metric::TrueColumnIm(_)
        ) | Quantity::CrossAxis {
            which: CrossAxis::True,
            ..
        }
    );
    if configured {
        "configured sensor".into()
    } else {
        metric_axis(r).0
    }
}

/// Keeps at most about `max` points of a series: each bucket's minimum and maximum, in time order.
pub fn decimate_min_max(points: &[[f64; 2]], max: usize) -> Vec<[f64; 2]> {
    if points.len() <= max || max < 4 {
        return points.to_vec();
    }
    let bucket = points.len().div_ceil(max / 2);
    let mut out = Vec::with_capacity(max + 2);
    for chunk in points.chunks(bucket) {
        let lo = chunk.iter().min_by(|a, b| a[1].total_cmp(&b[1]));
        let hi = chunk.iter().max_by(|a, b| a[1].total_cmp(&b[1]));
        if let (Some(lo), Some(hi)) = (lo, hi) {
            if lo[0] <= hi[0] {
                out.extend([*lo, *hi]);
            } else {
                out.extend([*hi, *lo]);
            }
        }
    }
    out
}

/// The single-sided amplitude spectrum of `x` sampled every `dt` s, at the record's own bins
/// `k / T` from 1 to `f_max` Hz: the mean taken off, a Hann window, each bin's DFT scaled by twice
/// the window's sum, so that a sine of amplitude A on a bin reads A. Computed bin by bin (a few
/// hundred bins of one record: no FFT needed).
pub fn amplitude_spectrum(x: &[f64], dt: f64, f_max: f64) -> Vec<[f64; 2]> {
    let n = x.len();
    if n < 8 || dt.is_nan() || dt <= 0.0 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        .collect();
    let gain: f64 = w.iter().sum();
    let t = n as f64 * dt;
    let top = ((f_max * t).floor() as usize).min(n / 2);
    (1..=top)
        .map(|k| {
            let step = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            let (mut re, mut im) = (0.0, 0.0);
            for (i, (xi, wi)) in x.iter().zip(&w).enumerate() {
                let v = (xi - mean) * wi;
                let a = step * i as f64;
                re += v * a.cos();
                im -= v * a.sin();
            }
            [k as f64 / t, 2.0 * (re * re + im * im).sqrt() / gain]
        })
        .collect()
}

/// The drive chain's current limits over the runs' windows, as dashed grey lines at + and -: the
/// instantaneous one (the lower of the command chain's full scale and the peak current) and the
/// continuous rating where it is lower.
fn current_limit_lines(runs: &[(String, &RunRecord)]) -> Vec<Series> {
    let Some((_, first)) = runs.first() else {
        return Vec::new();
    };
    let s = &first.summary;
    let (t0, t1) = (s.window_s[0] - s.hold_s, s.window_s[1] - s.hold_s);
    let l = s.current_limits_a;
    let instantaneous = l.command_full_scale.map_or(l.peak, |f| f.min(l.peak));
    let mut limits = vec![(
        format!("limit: {} A", crate::figure::tick_label(instantaneous)),
        instantaneous,
    )];
    if l.continuous < instantaneous {
        limits.push((
            format!(
                "continuous rating: {} A",
                crate::figure::tick_label(l.continuous)
            ),
            l.continuous,
        ));
    }
    limits
        .into_iter()
        .flat_map(|(name, a)| {
            [a, -a].map(|v| Series {
                name: name.clone(),
                points: vec![[t0, v], [t1, v]],
                error: Vec::new(),
                style: Style::Dashed,
                color: 6,
            })
        })
        .collect()
}

/// The amplitude spectra of each run's measured window: the interferometer's displacement (µm)
/// and the accelerometer's three channels (mV), up to 20 times the motion's highest frequency
/// (its harmonics; at most 250 Hz) on a logarithmic amplitude axis. Instruments that were not
/// simulated (NaN) give no line.
pub fn spectrum_figure(title: &str, subtitle: &str, runs: &[(String, &RunRecord)]) -> Figure {
    let mut colors = Colors::default();
    type Read = fn(&sim_lab::Sample) -> f64;
    let channels: [(&str, &str, Read); 4] = [
        ("interferometer", "displacement amplitude (µm)", |s| {
            s.interferometer_m * 1e6
        }),
        ("accelerometer x", "amplitude (mV)", |s| {
            s.accelerometer_v[0] * 1e3
        }),
        ("accelerometer y", "amplitude (mV)", |s| {
            s.accelerometer_v[1] * 1e3
        }),
        ("accelerometer z", "amplitude (mV)", |s| {
            s.accelerometer_v[2] * 1e3
        }),
    ];
    let panels = channels
        .iter()
        .map(|(name, y_label, read)| {
            let mut series = Vec::new();
            for (label, record) in runs {
                let window: Vec<f64> =
                    sim_lab::record::measured(&record.samples, record.summary.window_s[0])
                        .map(read)
                        .collect();
                if window.is_empty() || window.iter().any(|v| !v.is_finite()) {
                    continue;
                }
                let f0 = record
                    .summary
                    .motion
                    .sines
                    .iter()
                    .map(|s| s.frequency_hz)
                    .fold(0.0, f64::max);
                let f_max = if f0 > 0.0 {
                    (20.0 * f0).min(250.0)
                } else {
                    250.0
                };
                series.push(Series {
                    color: colors.of(label),
                    name: label.clone(),
                    points: amplitude_spectrum(&window, record.summary.servo_period_s, f_max),
                    error: Vec::new(),
                    style: Style::Line,
                });
            }
            Panel {
                title: (*name).into(),
                x_label: "frequency (Hz)".into(),
                y_label: (*y_label).into(),
                log_x: false,
                log_y: true,
                x_categories: Vec::new(),
                series,
            }
        })
        .collect();
    Figure {
        title: title.into(),
        subtitle: format!("{subtitle}; Hann window over the measured window"),
        panels,
        columns: 2,
    }
}

/// Six panels, one per slider, of `kind` over time for each labelled run: the measurement window
/// (the hold and the discarded cycles left out), with time from the start of the motion, and the
/// ramp-down of a failed run included. A spectrum is [`spectrum_figure`]'s.
pub fn series_figure(
    title: &str,
    subtitle: &str,
    kind: SeriesKind,
    runs: &[(String, &RunRecord)],
) -> Figure {
    if kind == SeriesKind::Spectrum {
        return spectrum_figure(title, subtitle, runs);
    }
    let mut colors = Colors::default();
    let panels = (0..6)
        .map(|i| {
            let mut series = Vec::new();
            for (label, record) in runs {
                slider_series(kind, i, label, record, &mut colors, &mut series);
            }
            if kind == SeriesKind::Current {
                series.extend(current_limit_lines(runs));
            }
            let y_label = match kind {
                SeriesKind::FollowingError => "following error (µm)",
                SeriesKind::Position => "slider position (mm)",
                SeriesKind::Current => "motor current (A)",
                SeriesKind::Command | SeriesKind::Spectrum => "slider force command (N)",
            };
            Panel {
                title: format!("slider {}", i + 1),
                x_label: "time since the motion started (s)".into(),
                y_label: y_label.into(),
                log_x: false,
                log_y: false,
                x_categories: Vec::new(),
                series,
            }
        })
        .collect();
    Figure {
        title: title.into(),
        subtitle: subtitle.into(),
        panels,
        columns: 2,
    }
}

/// The lines one labelled run adds to slider `i`'s panel of `kind` (appended to `series`), time
/// from the start of the motion (s).
fn slider_series(
    kind: SeriesKind,
    i: usize,
    label: &str,
    record: &RunRecord,
    colors: &mut Colors,
    series: &mut Vec<Series>,
) {
    // The measurement window (the discarded start transient left out), and a failed
    // run's ramp-down after it.
    let t0 = record.summary.hold_s;
    let from = record.summary.window_s[0];
    let shown = record
        .samples
        .iter()
        .filter(|s| s.time_s >= from - sim_lab::record::WINDOW_TOLERANCE_S);
    match kind {
        SeriesKind::FollowingError => {
            let pts: Vec<[f64; 2]> = shown.map(|s| [s.time_s - t0, s.error_m[i] * 1e6]).collect();
            series.push(line(label, colors, &pts));
        }
        SeriesKind::Command => command_series(shown, t0, i, label, colors, series),
        SeriesKind::Position => position_series(&shown, t0, i, label, colors, series),
        SeriesKind::Current => {
            let pts: Vec<[f64; 2]> = shown.map(|s| [s.time_s - t0, s.current_a[i]]).collect();
            series.push(line(label, colors, &pts));
        }
        // Drawn by spectrum_figure: series_figure returns it before any slider's lines.
        SeriesKind::Spectrum => {}
    }
}

/// A run's plain line named `label`, in its colour, thinned to what a figure shows.
fn line(label: &str, colors: &mut Colors, pts: &[[f64; 2]]) -> Series {
    Series {
        color: colors.of(label),
        name: label.to_string(),
        points: decimate_min_max(pts, MAX_SERIES_POINTS),
        error: Vec::new(),
        style: Style::Line,
    }
}

/// Slider `i`'s whole force command (N) over the `shown` samples of the control and ramp-down
/// phases, and its feedforward part dashed when there is one, time from `t0` (s).
fn command_series<'a>(
    shown: impl Iterator<Item = &'a sim_lab::Sample>,
    t0: f64,
    i: usize,
    label: &str,
    colors: &mut Colors,
    series: &mut Vec<Series>,
) {
    let samples: Vec<_> = shown
        .filter(|s| s.phase == Phase::Control || s.phase == Phase::RampDown)
        .collect();
    let total: Vec<[f64; 2]> = samples
        .iter()
        .map(|s| [s.time_s - t0, s.feedback_n[i] + s.feedforward_n[i]])
        .collect();
    let ff: Vec<[f64; 2]> = samples
        .iter()
        .map(|s| [s.time_s - t0, s.feedforward_n[i]])
        .collect();
    let c = colors.of(label);
    series.push(Series {
        color: c,
        name: format!("{label}: command"),
        points: decimate_min_max(&total, MAX_SERIES_POINTS),
        error: Vec::new(),
        style: Style::Line,
    });
    if ff.iter().any(|p| p[1] != 0.0) {
        series.push(Series {
            color: c,
            name: format!("{label}: feedforward part"),
            points: decimate_min_max(&ff, MAX_SERIES_POINTS),
            error: Vec::new(),
            style: Style::Dashed,
        });
    }
}

/// Slider `i`'s measured position and its reference dashed (mm) over the `shown` samples, time
/// from `t0` (s).
fn position_series<'a>(
    shown: &(impl Iterator<Item = &'a sim_lab::Sample> + Clone),
    t0: f64,
    i: usize,
    label: &str,
    colors: &mut Colors,
    series: &mut Vec<Series>,
) {
    let c = colors.of(label);
    // Two lines of the same shown window.
    let of = |f: &dyn Fn(&sim_lab::Sample) -> f64| -> Vec<[f64; 2]> {
        let pts: Vec<[f64; 2]> = shown.clone().map(|s| [s.time_s - t0, f(s) * 1e3]).collect();
        decimate_min_max(&pts, MAX_SERIES_POINTS)
    };
    series.push(Series {
        color: c,
        name: format!("{label}: measured"),
        points: of(&|s| s.q_m[i]),
        error: Vec::new(),
        style: Style::Line,
    });
    series.push(Series {
        color: c,
        name: format!("{label}: reference"),
        points: of(&|s| s.q_ref_m[i]),
        error: Vec::new(),
        style: Style::Dashed,
    });
}

/// The figure an experiment gets when it declares none: the worst slider's RMS following error
/// against the first numeric swept value, per controller; none without such a value.
pub fn default_figure_spec(results: &Results) -> Option<FigureSpec> {
    let keys: std::collections::BTreeSet<&String> = results
        .points
        .iter()
        .flat_map(|p| {
            p.values
                .iter()
                .filter(|(_, v)| v.is_number())
                .map(|(k, _)| k)
        })
        .collect();
    let x = keys
        .iter()
        .find(|k| !k.ends_with("cycles"))
        .map(|k| (*k).clone())?;
    Some(FigureSpec {
        kind: sim_lab::experiment::FigureKind::Metric,
        title: format!("RMS following error against {}", key_axis(&x).0),
        x: x.clone(),
        y: FigureY::Point(Plotted::One(Quantity::Metric(Metric::RmsErrorMax))),
        series: vec!["controller".into()],
        panel: None,
        filter: BTreeMap::new(),
        log_x: x.ends_with("frequency_hz"),
        log_y: false,
        error: None,
        reference: None,
        paper: None,
    })
}

/// A file name for a figure: its title in lower case, letters and digits, words joined by `-`.
pub fn slug(title: &str) -> String {
    let mut out = String::new();
    for c in title.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') && !out.is_empty() {
            out.push('-');
        }
    }
    let out = out.trim_end_matches('-').to_string();
    if out.is_empty() { "figure".into() } else { out }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn point(index: usize, ctrl: &str, amp: f64, y: f64) -> PointResult {
        PointResult {
            index,
            values: [
                ("controller".to_string(), json!(ctrl)),
                ("motion.amplitude_mm".to_string(), json!(amp)),
            ]
            .into_iter()
            .collect(),
            status: sim_lab::RunStatus::Completed,
            error: None,
            window_s: [0.0, 1.0],
            sliders: Vec::new(),
            metrics: [("rms_error_max_m".to_string(), y)].into_iter().collect(),
        }
    }

    fn results(points: Vec<PointResult>) -> Results {
        Results {
            schema_version: sim_lab::experiment::RESULTS_SCHEMA_VERSION,
            experiment: "e".into(),
            title: "t".into(),
            source: "s".into(),
            sim_version: "0".into(),
            declaration_hash: "h".into(),
            points_total: points.len(),
            shard: None,
            points,
        }
    }

    #[test]
    fn a_metric_figure_groups_by_controller_sorts_by_x_and_converts_units() {
        let r = results(vec![
            point(0, "PID", 20.0, 2e-6),
            point(1, "FF", 20.0, 1e-6),
            point(2, "PID", 10.0, 1e-6),
            point(3, "FF", 10.0, 0.5e-6),
        ]);
        let spec = default_figure_spec(&r).expect("a numeric key");
        let fig = metric_figure(&spec, &r);
        assert_eq!(fig.panels.len(), 1);
        let s = &fig.panels[0].series;
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].name, "PID");
        assert_eq!(s[0].points, vec![[10.0, 1.0], [20.0, 2.0]]);
        assert_eq!(s[1].points, vec![[10.0, 0.5], [20.0, 1.0]]);
        assert_eq!(fig.panels[0].x_label, "amplitude (mm)");
        assert_eq!(
            fig.panels[0].y_label,
            "RMS following error, worst slider (µm)"
        );
    }

    /// `<c>` draws one series per channel, the excited axis's own left out (it has no cross
    /// term), each with its reference in its own colour and bars from the per-channel U.
    #[test]
    fn a_cross_axis_figure_draws_one_series_per_channel() {
        let calibrated = |index: usize, axis: &str, f: f64| {
            let mut p = point(index, "FF", 10.0, 1e-6);
            p.values.insert("motion.axis".into(), json!(axis));
            p.values.insert("motion.frequency_hz".into(), json!(f));
            // Column of the excited axis: 0.1 on the diagonal, 3e-4 and 4e-4 (as re, im) off it.
            for (c, re, im) in [("x", 3e-4, 4e-4), ("y", 0.0, 1e-4), ("z", 2e-4, 0.0)] {
                let (re, im) = if c == axis { (0.06, 0.08) } else { (re, im) };
                for (prefix, scale) in [("", 1.0), ("true_", 0.5)] {
                    p.metrics
                        .insert(format!("{prefix}column_{c}_re_v_per_m_s2"), re * scale);
                    p.metrics
                        .insert(format!("{prefix}column_{c}_im_v_per_m_s2"), im * scale);
                }
                p.metrics
                    .insert(format!("column_{c}_expanded_uncertainty_v_per_m_s2"), 1e-5);
            }
            p
        };
        let r = results(vec![
            calibrated(0, "x", 2.0),
            calibrated(1, "x", 1.0),
            calibrated(2, "z", 1.0),
        ]);
        let spec: FigureSpec = serde_json::from_value(json!({
            "kind": "metric", "title": "cross", "x": "motion.frequency_hz",
            "y": "cross_axis_<c>_ratio", "panel": "motion.axis",
            "error": "cross_axis_<c>_expanded_uncertainty_ratio",
            "reference": "true_cross_axis_<c>_ratio",
        }))
        .expect("spec");
        let fig = metric_figure(&spec, &r);
        assert_eq!(fig.panels.len(), 2);
        let names = |i: usize| -> Vec<&str> {
            fig.panels[i]
                .series
                .iter()
                .map(|s| s.name.as_str())
                .collect()
        };
        assert_eq!(
            names(0),
            [
                "channel y",
                "channel z",
                "configured sensor, channel y",
                "configured sensor, channel z"
            ]
        );
        assert_eq!(names(1)[..2], ["channel x", "channel y"]);
        let y = &fig.panels[0].series[0];
        // |S_yx| / |S_xx| = 1e-4 / 0.1, in per cent; sorted by frequency; U = 1e-5 / 0.1.
        assert_eq!(y.points.len(), 2);
        assert!((y.points[0][0] - 1.0).abs() < 1e-12);
        assert!((y.points[0][1] - 0.1).abs() < 1e-12, "{:?}", y.points);
        assert!((y.error[0] - 0.01).abs() < 1e-12, "{:?}", y.error);
        // The configured sensor's is its own ratio (both halved: the same), dashed, in y's colour.
        let truth = &fig.panels[0].series[2];
        assert!((truth.points[0][1] - 0.1).abs() < 1e-12);
        assert_eq!((truth.style, truth.color), (Style::Dashed, y.color));
        // Each channel keeps its colour across panels, and the label has no unit-less stem.
        assert_eq!(fig.panels[1].series[1].color, y.color);
        assert_eq!(fig.panels[0].y_label, "cross-axis sensitivity (%)");
    }

    /// A bar figure reads a point's quantity as a metric figure does: a slider's own error is
    /// read off the point's sliders, not looked up among its metrics.
    #[test]
    fn a_bar_figure_of_a_slider_s_error_reads_the_slider() {
        let with_slider = |index: usize, off: &str, rms_m: f64| {
            let mut p = point(index, "PID", 10.0, 0.0);
            p.values.insert("rig_off".into(), json!([off]));
            p.sliders = (1..=6)
                .map(|slider| sim_lab::record::SliderSummary {
                    slider,
                    peak_error_m: 0.0,
                    rms_error_m: if slider == 2 { rms_m } else { 0.0 },
                    peak_current_a: 0.0,
                    current_limit_ticks: 0,
                })
                .collect();
            p
        };
        let r = results(vec![
            with_slider(0, "friction", 3e-6),
            with_slider(1, "backlash", 5e-6),
        ]);
        let spec: FigureSpec = serde_json::from_value(json!({
            "kind": "bars", "title": "slider 2", "x": "rig_off", "y": "rms_error_2_m",
        }))
        .expect("spec");
        let fig = bar_figure(&spec, &r);
        let s = &fig.panels[0].series;
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].points, vec![[0.0, 3.0], [1.0, 5.0]]);
        assert_eq!(fig.panels[0].x_categories, ["friction", "backlash"]);
        assert_eq!(fig.panels[0].y_label, "RMS following error, slider 2 (µm)");
    }

    #[test]
    fn failed_points_are_left_out_and_counted() {
        let mut bad = point(1, "PID", 20.0, 0.0);
        bad.status = sim_lab::RunStatus::Failed;
        bad.metrics.clear();
        let r = results(vec![point(0, "PID", 10.0, 1e-6), bad]);
        let spec = default_figure_spec(&r).expect("a numeric key");
        let fig = metric_figure(&spec, &r);
        assert_eq!(fig.panels[0].series[0].points.len(), 1);
        assert!(fig.subtitle.contains("1 failed"), "{}", fig.subtitle);
    }

    #[test]
    fn min_max_decimation_keeps_the_extremes() {
        let pts: Vec<[f64; 2]> = (0..100_000)
            .map(|i| {
                let t = f64::from(i) * 1e-4;
                [t, if i == 53_211 { 9.0 } else { (t * 7.0).sin() }]
            })
            .collect();
        let d = decimate_min_max(&pts, 1000);
        assert!(d.len() <= 1002, "{}", d.len());
        assert!(d.iter().any(|p| p[1] == 9.0));
        assert!(d.windows(2).all(|w| w[0][0] <= w[1][0]), "time order kept");
    }

    #[test]
    fn a_spectrum_reads_each_sine_s_amplitude_at_its_frequency() {
        // 4 s at 2500 Hz: bins every 0.25 Hz; 2.0 at 5 Hz and 0.1 at 15 Hz (its third
        // harmonic), on an offset that the mean takes off.
        let dt = 0.4e-3;
        let x: Vec<f64> = (0..10_000)
            .map(|i| {
                let t = i as f64 * dt;
                3.0 + 2.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin()
                    + 0.1 * (2.0 * std::f64::consts::PI * 15.0 * t + 0.3).cos()
            })
            .collect();
        let s = amplitude_spectrum(&x, dt, 20.0);
        assert_eq!(s.len(), 80, "bins of 0.25 Hz up to 20 Hz");
        let at = |f: f64| {
            s.iter()
                .find(|p| (p[0] - f).abs() < 1e-9)
                .map(|p| p[1])
                .expect("a bin")
        };
        assert!((at(5.0) - 2.0).abs() < 1e-9, "{}", at(5.0));
        assert!((at(15.0) - 0.1).abs() < 1e-9, "{}", at(15.0));
        // A Hann window puts half of a sine on each next bin and nothing beyond.
        assert!((at(5.25) - 1.0).abs() < 1e-9, "{}", at(5.25));
        assert!(
            at(5.5) < 1e-9 && at(10.0) < 1e-9,
            "{} {}",
            at(5.5),
            at(10.0)
        );
    }

    #[test]
    fn axis_labels_carry_units() {
        assert_eq!(key_axis("motion.frequency_hz").0, "frequency (Hz)");
        assert_eq!(
            key_axis("params.model_mass_error"),
            ("model mass error (%)".into(), 100.0)
        );
        assert_eq!(
            metric_axis(Quantity::Metric(Metric::Transverse)),
            ("transverse vibration ratio (%)".into(), 100.0)
        );
        assert_eq!(
            metric_axis(Quantity::Metric(Metric::SensitivityExpandedUncertainty)).0,
            "sensitivity expanded uncertainty (mV/(m/s²))"
        );
        assert_eq!(slug("Fig. 8: transverse ratio"), "fig-8-transverse-ratio");
        // A panel or a series named by a value: the value with its unit after it.
        assert_eq!(
            panel_title("payload_kg", &serde_json::json!(0.0)),
            "payload 0 kg"
        );
        assert_eq!(
            panel_title("motion.axis", &serde_json::json!("z")),
            "axis z"
        );
        assert_eq!(
            panel_title("params.model_mass_error", &serde_json::json!(0.1)),
            "model mass error 10 %"
        );
    }
}
