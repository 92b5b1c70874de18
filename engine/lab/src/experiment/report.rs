//! Per-point metrics from a run's record, and the comparisons printed after an experiment.

use nalgebra::Complex;
use sim_plant::instruments::Butterworth2;
use std::collections::BTreeMap;
use std::f64::consts::PI;

use super::quantity::{Channel, Metric};
use super::results::Results;
use super::spec::ReportSpec;
use super::table::{Block, Table};
use crate::metrics::{
    harmonic_distortion_of_acceleration, harmonic_fit, iso16063_method3, phasor, reduction_percent,
    sine_fit, transverse_ratio, whole_periods,
};
use crate::record::{RunRecord, measured};
use crate::run::RunSpec;

/// The paper's Table 2 (peak following error, mm), shipped as data.
pub const PAPER_TABLE2_CSV: &str =
    include_str!("../../../../experiments/data/paper_table2_peak_error.csv");
/// The paper's Fig. 7 (RMS following error of slider 1, mm), shipped as data.
pub const PAPER_RMS_CSV: &str =
    include_str!("../../../../experiments/data/paper_rms_error_slider1.csv");

/// One series of the paper's numbers for a figure, in SI: its name, the panel it belongs to
/// (the value of the figure's panel key, e.g. the axis `z`; none for a figure of one panel) and
/// its points (x in the figure's key's unit, y in the quantity's SI unit).
#[derive(Clone, Debug, PartialEq)]
pub struct PaperSeries {
    /// The series' name in the legend, e.g. `paper: with feedforward`.
    pub name: String,
    /// The value of the figure's panel key the series belongs to (e.g. `z`); None for a figure of
    /// one panel.
    pub panel: Option<String>,
    /// The points as [x, y]: x in the figure key's unit (mm, Hz), y in the quantity's SI unit.
    pub points: Vec<[f64; 2]>,
}

/// The paper's numbers `which` (shipped in `experiments/data/`) as series.
pub fn paper_series(which: super::spec::PaperData) -> Vec<PaperSeries> {
    use super::spec::PaperData;
    let series = |name: &str, panel: Option<&str>, points: Vec<[f64; 2]>| PaperSeries {
        name: name.to_string(),
        panel: panel.map(str::to_string),
        points,
    };
    match which {
        PaperData::Table2Peak => {
            // The mean of the six sliders at each amplitude, as the metric is.
            let rows = paper_table2();
            let mut amps: Vec<f64> = rows.iter().map(|r| r.amplitude_mm).collect();
            amps.sort_by(f64::total_cmp);
            amps.dedup();
            let mean = |a: f64, f: &dyn Fn(&PaperTable2) -> f64| {
                let v: Vec<f64> = rows.iter().filter(|r| r.amplitude_mm == a).map(f).collect();
                v.iter().sum::<f64>() / v.len() as f64 * 1e-3
            };
            vec![
                series(
                    "paper: without feedforward",
                    None,
                    amps.iter()
                        .map(|&a| [a, mean(a, &|r| r.peak_without_ff_mm)])
                        .collect(),
                ),
                series(
                    "paper: with feedforward",
                    None,
                    amps.iter()
                        .map(|&a| [a, mean(a, &|r| r.peak_with_ff_mm)])
                        .collect(),
                ),
            ]
        }
        PaperData::Fig7RmsSlider1 => {
            let rows: Vec<Vec<f64>> = data_rows(PAPER_RMS_CSV).filter(|r| r.len() >= 3).collect();
            vec![
                series(
                    "paper: without feedforward",
                    None,
                    rows.iter().map(|r| [r[0], r[1] * 1e-3]).collect(),
                ),
                series(
                    "paper: with feedforward",
                    None,
                    rows.iter().map(|r| [r[0], r[2] * 1e-3]).collect(),
                ),
            ]
        }
        PaperData::Table3Sensitivity => ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(c, axis)| {
                // mV/(m/s^2) in the table.
                let points = super::certificate::paper_table3()
                    .iter()
                    .map(|(f, s)| [*f, s[c] * 1e-3])
                    .collect();
                series("paper: the prototype", Some(axis), points)
            })
            .collect(),
    }
}

/// Scalar metrics of one run (names carry units; ratios are fractions):
/// - `peak_error_max_m`, `rms_error_max_m`: the worst slider's; `peak_error_mean_m`,
///   `rms_error_mean_m`: the mean over the six sliders;
/// - for a translation: `transverse_ratio` (eq. 29 of the platform's motion: the accelerometer's
///   channels at the excitation frequency by sine fit, decoupled through the sensor's nominal
///   sensitivity matrix), `raw_transverse_ratio` (each channel over its own diagonal, the sensor's
///   cross-axis sensitivity included), `harmonic_distortion_ratio` (eq. 30,
///   from the interferometer), `sensitivity_v_per_m_s2` and `sensitivity_phase_rad` (ISO 16063-11
///   method 3 on the main channel), `true_sensitivity_v_per_m_s2` and `true_phase_rad` (the
///   configured sensor through its own frequency response), and the column of the sensitivity matrix
///   this excitation gives, `column_<channel>_re_v_per_m_s2` and `_im_` (each channel's phasor over
///   the main acceleration's), with the configured sensor's `true_column_...` beside it.
pub fn point_metrics(spec: &RunSpec, record: &RunRecord, trials: usize) -> BTreeMap<String, f64> {
    let mut m = BTreeMap::new();
    let s = &record.summary;
    // A run that measured nothing (it stopped before its window) has no metrics.
    if s.sliders.is_empty() {
        return m;
    }
    let worst =
        |f: fn(&crate::record::SliderSummary) -> f64| s.sliders.iter().map(f).fold(0.0, f64::max);
    m.insert(Metric::PeakErrorMax.key(), worst(|x| x.peak_error_m));
    m.insert(Metric::RmsErrorMax.key(), worst(|x| x.rms_error_m));
    let mean = |f: fn(&crate::record::SliderSummary) -> f64| {
        s.sliders.iter().map(f).sum::<f64>() / s.sliders.len().max(1) as f64
    };
    m.insert(Metric::PeakErrorMean.key(), mean(|x| x.peak_error_m));
    m.insert(Metric::RmsErrorMean.key(), mean(|x| x.rms_error_m));
    let sine = &spec.motion.sines[0];
    // Distortion and transverse motion are defined for one sine on one translation.
    if sine.axis.is_rotation() || spec.motion.sines.len() > 1 || !s.status.is_completed() {
        return m;
    }
    let window: Vec<_> = measured(&record.samples, s.window_s[0]).collect();
    // A rig's record has no instruments (NaN): only the following-error metrics apply.
    if window.iter().any(|x| {
        !x.interferometer_m.is_finite() || x.accelerometer_v.iter().any(|v| !v.is_finite())
    }) {
        return m;
    }
    let main = sine.axis.index();
    // The laboratory's readings (the rig's error sources applied) and their budget.
    let Some(cal) = crate::calibration::calibrate(spec, record, main, sine.freq_hz, trials) else {
        return m;
    };
    let sig = &cal.signals;
    let f = sig.freq_hz;
    let from = cal.window_from;
    let range = whole_periods(&sig.t_s[from..], f);
    let range = from + range.start..from + range.end;
    let t = &sig.t_s[range.clone()];
    let d: Vec<f64> = sig.displacement_m[range.clone()].to_vec();
    let sens = spec.rig.instruments.accelerometer.sensitivity_mv_per_m_s2;
    let channel = |c: usize| -> Vec<f64> { sig.voltage_v[c][range.clone()].to_vec() };
    if let Ok(hd) = harmonic_distortion_of_acceleration(t, &d, f) {
        m.insert(Metric::HarmonicDistortion.key(), hd);
    }
    // Transverse ratio of the platform's motion: the channels' phasors decoupled through the
    // sensor's nominal sensitivity matrix (a = S^-1 u), so the sensor's own cross-axis sensitivity
    // does not count as platform motion; `raw_transverse_ratio` takes each channel over its own
    // diagonal, as a plain reading of eq. (29) off the three outputs would.
    let u: Option<Vec<Complex<f64>>> = (0..3).map(|c| phasor(t, &channel(c), f).ok()).collect();
    if let Some(u) = u {
        transverse_metrics(&mut m, &u, &sens, main);
    }
    if let Ok(r) = iso16063_method3(t, &d, &channel(main), f) {
        m.insert(Metric::Sensitivity.key(), r.magnitude_v_per_m_s2);
        m.insert(Metric::SensitivityPhase.key(), r.phase_rad);
        // Type A expanded uncertainties (k = 2) from the fits' residuals alone.
        m.insert(
            Metric::TypeAExpandedUncertainty.key(),
            2.0 * r.magnitude_std_v_per_m_s2,
        );
        m.insert(
            Metric::TypeAPhaseExpandedUncertainty.key(),
            2.0 * r.phase_std_rad,
        );
        m.insert(
            Metric::AccelerationAmplitude.key(),
            r.acceleration_amplitude_m_s2,
        );
    }
    // The column of the sensitivity matrix this excitation gives: each channel's phasor over the
    // main acceleration's (-w^2 times the displacement's), beside the configured sensor's column
    // through its own frequency response.
    let acc = &spec.rig.instruments.accelerometer;
    let h = Butterworth2::new(acc.cutoff_hz, spec.rig.settings.rapier.dt_s).discrete_response(f);
    if let Ok(sf) = sine_fit(t, &d, f) {
        let a = Complex::new(sf.a, sf.b) * -(2.0 * PI * f).powi(2);
        let a_rel = sf.amplitude_std / sf.amplitude;
        for ch in Channel::ALL {
            let c = ch.index();
            if let Ok(uf) = sine_fit(t, &channel(c), f) {
                let u = Complex::new(uf.a, uf.b);
                let col: Complex<f64> = u / a;
                // Per component (re, im): the channel's amplitude uncertainty over |a|, and the
                // column's share of the acceleration's relative uncertainty; k = 2.
                let std = (uf.amplitude_std / a.norm()).hypot(col.norm() * a_rel);
                m.insert(Metric::ColumnExpandedUncertainty(ch).key(), 2.0 * std);
                let truth = h * (sens[c][main] * 1e-3);
                m.insert(Metric::ColumnRe(ch).key(), col.re);
                m.insert(Metric::ColumnIm(ch).key(), col.im);
                m.insert(Metric::TrueColumnRe(ch).key(), truth.re);
                m.insert(Metric::TrueColumnIm(ch).key(), truth.im);
            }
        }
    }
    // The measurand: the configured sensor through its response at the true frequency.
    let h_true = Butterworth2::new(acc.cutoff_hz, spec.rig.settings.rapier.dt_s)
        .discrete_response(sine.freq_hz);
    m.insert(
        Metric::TrueSensitivity.key(),
        sens[main][main] * 1e-3 * h_true.norm(),
    );
    m.insert(Metric::TruePhase.key(), h_true.arg());
    if let Ok(hf) = harmonic_fit(t, &channel(main), f, 5)
        && hf.amplitudes[0] > 0.0
    {
        m.insert(
            Metric::Noise.key(),
            hf.residual_rms / (hf.amplitudes[0] / std::f64::consts::SQRT_2),
        );
    }
    budget_metrics(&mut m, &cal);
    m
}

/// The transverse ratios of a translation from the accelerometer's channel phasors `u` (V):
/// `transverse_ratio` of the platform's motion (the phasors decoupled through the nominal
/// sensitivity matrix `sens`, mV/(m/s^2)) and `raw_transverse_ratio` (each channel over its own
/// diagonal); `main` is the excited axis.
fn transverse_metrics(
    m: &mut BTreeMap<String, f64>,
    u: &[Complex<f64>],
    sens: &[[f64; 3]; 3],
    main: usize,
) {
    let s_nom = nalgebra::Matrix3::from_fn(|r, c| Complex::new(sens[r][c] * 1e-3, 0.0));
    let u_vec = nalgebra::Vector3::new(u[0], u[1], u[2]);
    let (i1, i2) = ((main + 1) % 3, (main + 2) % 3);
    if let Some(a) = s_nom.try_inverse().map(|inv| inv * u_vec) {
        m.insert(
            Metric::Transverse.key(),
            transverse_ratio(a[main].norm(), a[i1].norm(), a[i2].norm()),
        );
    }
    let raw = |c: usize| u[c].norm() / (sens[c][c] * 1e-3);
    m.insert(
        Metric::RawTransverse.key(),
        transverse_ratio(raw(main), raw(i1), raw(i2)),
    );
}

/// The budget's metrics of a point: the corrected sensitivity, GUM's expanded uncertainties
/// (k = 2), the Monte Carlo's standard uncertainties and 95 % intervals, each group's
/// contribution, and two diagnostics (the correction's size, the tilt the encoders' estimate misses).
fn budget_metrics(m: &mut BTreeMap<String, f64>, cal: &crate::calibration::PointCalibration) {
    let b = &cal.budget;
    let mag = b.value.norm();
    let mut put = |k: Metric, v: f64| {
        m.insert(k.key(), v);
    };
    put(Metric::CorrectedSensitivity, mag);
    put(Metric::CorrectedPhase, b.value.arg());
    put(
        Metric::SensitivityExpandedUncertainty,
        2.0 * b.u_relative * mag,
    );
    put(
        Metric::SensitivityPhaseExpandedUncertainty,
        2.0 * b.u_phase_rad,
    );
    let mc = &b.monte_carlo;
    put(Metric::McSensitivityU, mc.u_v_per_m_s2);
    put(Metric::McSensitivityLow, mc.interval_v_per_m_s2[0]);
    put(Metric::McSensitivityHigh, mc.interval_v_per_m_s2[1]);
    put(Metric::McPhaseU, mc.u_phase_rad);
    put(Metric::McPhaseLow, mc.interval_phase_rad[0]);
    put(Metric::McPhaseHigh, mc.interval_phase_rad[1]);
    for (g, rel, phase) in b.contributions() {
        put(Metric::BudgetRelative(g), rel);
        put(Metric::BudgetPhase(g), phase);
    }
    put(Metric::Correction, mag / b.raw.norm() - 1.0);
    let o = &cal.observation;
    let d = o.displacement_m.norm() * o.gravity_m_s2;
    if d > 0.0 {
        put(
            Metric::TiltModelError,
            (o.tilt_true_m_s2 - o.tilt_estimate_m_s2).norm() / d,
        );
    }
}

/// One row of the paper's Table 2.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperTable2 {
    /// Slider number, 1 to 6.
    pub slider: usize,
    /// Amplitude A of the motion z = A cos(pi t) (mm).
    pub amplitude_mm: f64,
    /// Peak following error without feedforward (mm).
    pub peak_without_ff_mm: f64,
    /// Peak following error with the inverse-dynamics feedforward (mm).
    pub peak_with_ff_mm: f64,
}

pub(super) fn data_rows(csv: &str) -> impl Iterator<Item = Vec<f64>> + '_ {
    csv.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .map(|l| l.split(',').filter_map(|x| x.trim().parse().ok()).collect())
}

/// The paper's Table 2 from the shipped data.
pub fn paper_table2() -> Vec<PaperTable2> {
    data_rows(PAPER_TABLE2_CSV)
        .filter(|r: &Vec<f64>| r.len() == 4)
        .map(|r| PaperTable2 {
            slider: r[0] as usize,
            amplitude_mm: r[1],
            peak_without_ff_mm: r[2],
            peak_with_ff_mm: r[3],
        })
        .collect()
}

/// The point of controller `label` at amplitude `amp` (mm), if it completed.
fn point_at<'a>(results: &'a Results, label: &str, amp: f64) -> Option<&'a super::PointResult> {
    results.points.iter().find(|p| {
        p.status.is_completed()
            && p.values.get("controller").and_then(|v| v.as_str()) == Some(label)
            && p.values
                .get("motion.amplitude_mm")
                .and_then(|v| v.as_f64())
                .is_some_and(|a| (a - amp).abs() < 1e-9)
    })
}

/// How far the simulation is from the paper, over the cells compared: the count within 30 %, the
/// count compared and the largest |ours / paper - 1|.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Agreement {
    /// Cells whose ratio ours / paper lies within 30 % of 1.
    pub within_30_percent: usize,
    /// Cells compared.
    pub cells: usize,
    /// The largest |ours / paper - 1| over the cells (a fraction).
    pub worst_ratio_deviation: f64,
    /// The largest difference of the feedforward's cut, ours against the paper's (percentage points).
    pub worst_cut_points: f64,
}

impl Agreement {
    fn add(&mut self, ours: f64, paper: f64) -> f64 {
        let ratio = ours / paper;
        self.cells += 1;
        if (ratio - 1.0).abs() <= 0.3 {
            self.within_30_percent += 1;
        }
        self.worst_ratio_deviation = self.worst_ratio_deviation.max((ratio - 1.0).abs());
        ratio
    }
}

/// The paper's Table 2 (every slider) and Fig. 7 (slider 1's RMS) beside the simulation, cell by
/// cell with the ratio ours / paper, for `spec.baseline` against the paper's PID and the first of
/// `spec.compare` against the paper's feedforward; then the other comparisons (and the contrast's)
/// with their cuts. Returns the text and the agreement over the cells set beside the paper.
pub fn paper_table2_comparison(results: &Results, spec: &ReportSpec) -> (Vec<Block>, Agreement) {
    let mut agreement = Agreement::default();
    let mut blocks = Vec::new();
    let ff = spec.compare.first().cloned().unwrap_or_default();
    let f1 = |v: f64| format!("{v:.1}");
    let f2 = |v: f64| format!("{v:.2}");
    let mut peak = Table::new(
        format!(
            "Peak following error (um), z = A cos(pi t): the paper's prototype (Table 2) beside `{}` and `{ff}`",
            spec.baseline
        ),
        &[
            "A (mm)",
            "slider",
            "paper PID",
            "ours",
            "ratio",
            "paper FF",
            "ours",
            "ratio",
            "cut paper %",
            "cut ours %",
        ],
    );
    peak.breaks = vec![2, 5, 8];
    for row in paper_table2() {
        let at = |label: &str| {
            point_at(results, label, row.amplitude_mm).and_then(|p| p.sliders.get(row.slider - 1))
        };
        let (Some(b), Some(f)) = (at(&spec.baseline), at(&ff)) else {
            continue;
        };
        let (pb, pf) = (row.peak_without_ff_mm * 1e3, row.peak_with_ff_mm * 1e3);
        let (ob, of) = (b.peak_error_m * 1e6, f.peak_error_m * 1e6);
        let (rb, rf) = (agreement.add(ob, pb), agreement.add(of, pf));
        let (cut_paper, cut_ours) = (reduction_percent(pb, pf), reduction_percent(ob, of));
        agreement.worst_cut_points = agreement.worst_cut_points.max((cut_paper - cut_ours).abs());
        peak.row(vec![
            row.amplitude_mm.to_string(),
            row.slider.to_string(),
            f1(pb),
            f1(ob),
            f2(rb),
            f1(pf),
            f1(of),
            f2(rf),
            f1(cut_paper),
            f1(cut_ours),
        ]);
    }
    blocks.push(Block::Table(peak));
    blocks.push(Block::Table(rms_table(results, spec, &ff, &mut agreement)));
    if agreement.cells > 0 {
        blocks.push(Block::Text(format!(
            "{} of {} cells within 30 % of the paper; the largest deviation {:.1} %; the feedforward's cut at most {:.1} points from the paper's",
            agreement.within_30_percent,
            agreement.cells,
            agreement.worst_ratio_deviation * 100.0,
            agreement.worst_cut_points
        )));
    }
    let mut groups = vec![(
        spec.baseline.clone(),
        spec.compare.iter().skip(1).cloned().collect::<Vec<_>>(),
    )];
    if let Some(c) = &spec.contrast {
        groups.push((c.baseline.clone(), c.compare.clone()));
    }
    for (baseline, compare) in groups {
        if compare.is_empty() && baseline == spec.baseline {
            continue;
        }
        blocks.push(Block::Table(cuts_table(results, &baseline, &compare)));
    }
    (blocks, agreement)
}

/// The paper's Fig. 7 (slider 1's RMS following error, um) beside `spec.baseline` and `ff`, each
/// cell with its ratio ours / paper (added to `agreement`), and the feedforward's cuts.
fn rms_table(results: &Results, spec: &ReportSpec, ff: &str, agreement: &mut Agreement) -> Table {
    let f1 = |v: f64| format!("{v:.1}");
    let f2 = |v: f64| format!("{v:.2}");
    let mut rms = Table::new(
        "RMS following error of slider 1 (um, eq. 28): the paper (Fig. 7) beside the simulation",
        &[
            "A (mm)",
            "paper PID",
            "ours",
            "ratio",
            "paper FF",
            "ours",
            "ratio",
            "cut paper %",
            "cut ours %",
        ],
    );
    rms.breaks = vec![1, 4, 7];
    for r in data_rows(PAPER_RMS_CSV).filter(|r| r.len() == 4) {
        let at = |label: &str| point_at(results, label, r[0]).and_then(|p| p.sliders.first());
        let (Some(b), Some(f)) = (at(&spec.baseline), at(ff)) else {
            continue;
        };
        let (pb, pf) = (r[1] * 1e3, r[2] * 1e3);
        let (ob, of) = (b.rms_error_m * 1e6, f.rms_error_m * 1e6);
        let (rb, rf) = (agreement.add(ob, pb), agreement.add(of, pf));
        rms.row(vec![
            r[0].to_string(),
            f1(pb),
            f1(ob),
            f2(rb),
            f1(pf),
            f1(of),
            f2(rf),
            f1(r[3]),
            f1(reduction_percent(ob, of)),
        ]);
    }
    rms
}

/// Peak and RMS error of the worst slider per amplitude for `baseline` and each of `compare`, with
/// the cut of the RMS error against the baseline's.
fn cuts_table(results: &Results, baseline: &str, compare: &[String]) -> Table {
    let mut header = vec![
        "A (mm)".to_string(),
        format!("{baseline}: peak"),
        "RMS".to_string(),
    ];
    let mut breaks = vec![1];
    for c in compare {
        breaks.push(header.len());
        header.extend([format!("{c}: peak"), "RMS".into(), "RMS cut %".into()]);
    }
    let mut t = Table {
        title: format!("Worst slider's peak and RMS following error (um) against `{baseline}`"),
        header,
        rows: Vec::new(),
        breaks,
    };
    let worst = |p: &super::PointResult| {
        p.sliders.iter().fold((0.0f64, 0.0f64), |(a, b), s| {
            (a.max(s.peak_error_m), b.max(s.rms_error_m))
        })
    };
    let f3 = |v: f64| format!("{:.3}", v * 1e6);
    for amp in [10.0, 20.0, 40.0, 60.0] {
        let Some(b) = point_at(results, baseline, amp) else {
            continue;
        };
        let (bp, br) = worst(b);
        let mut row = vec![amp.to_string(), f3(bp), f3(br)];
        for c in compare {
            match point_at(results, c, amp) {
                Some(p) => {
                    let (cp, cr) = worst(p);
                    row.extend([f3(cp), f3(cr), format!("{:.1}", reduction_percent(br, cr))]);
                }
                None => row.extend(["-".into(), "-".into(), "-".into()]),
            }
        }
        t.row(row);
    }
    t
}

/// The report of [`paper_table2_comparison`].
pub fn paper_table2_report(results: &Results, spec: &ReportSpec) -> Vec<Block> {
    paper_table2_comparison(results, spec).0
}

/// A point's variant of the machine: "all imperfections", "without X, Y", "only X" or "the drawing".
fn variant_label(values: &BTreeMap<String, serde_json::Value>) -> String {
    let names = |v: &serde_json::Value| -> Vec<String> {
        v.as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default()
    };
    if let Some(only) = values.get("rig_only") {
        let n = names(only);
        return if n.is_empty() {
            "the drawing".into()
        } else {
            format!("only {}", n.join(", "))
        };
    }
    match values.get("rig_off").map(names) {
        Some(n) if !n.is_empty() => format!("without {}", n.join(", ")),
        _ => "all imperfections".into(),
    }
}

/// Each imperfection's part in each controller's error (the mean over the sliders of the RMS
/// following error): switched off in turn from the whole machine (its effect: E_all - E_without),
/// and alone on the drawing (its effect: E_only - E_drawing). The drawing's own error under the same
/// servo is the servo's part. Effects of different imperfections need not add up: a static offset
/// and an inertial error add as vectors over a cycle, not as numbers.
pub fn ablation_report(results: &Results) -> Vec<Block> {
    let mut controllers: Vec<String> = Vec::new();
    let mut variants: Vec<String> = Vec::new();
    let mut table: BTreeMap<(String, String), f64> = BTreeMap::new();
    for p in results.points.iter().filter(|p| p.status.is_completed()) {
        let Some(c) = p.values.get("controller").and_then(|v| v.as_str()) else {
            continue;
        };
        let Some(e) = Metric::RmsErrorMean.of(p) else {
            continue;
        };
        let v = variant_label(&p.values);
        if !controllers.iter().any(|x| x == c) {
            controllers.push(c.to_string());
        }
        if !variants.contains(&v) {
            variants.push(v.clone());
        }
        table.insert((c.to_string(), v), e);
    }
    let get = |c: &str, v: &str| table.get(&(c.to_string(), v.to_string())).copied();
    let mut summary = Vec::new();
    for c in &controllers {
        if let (Some(all), Some(d)) = (get(c, "all imperfections"), get(c, "the drawing")) {
            summary.push(format!(
                "{c}: {:.1} um on the machine as built, {:.1} um on the drawing (the servo's own part, {:.0} %); the imperfections add {:.1} um",
                all * 1e6,
                d * 1e6,
                d / all * 100.0,
                (all - d) * 1e6
            ));
        }
    }
    let mut header = vec!["machine".to_string()];
    for c in &controllers {
        header.push(format!("{c} (um)"));
        header.push("effect (um)".to_string());
    }
    let mut t = Table {
        title:
            "Mean RMS following error over the sliders, and what each imperfection changes in it"
                .into(),
        header,
        rows: Vec::new(),
        breaks: (0..controllers.len()).map(|i| 1 + 2 * i).collect(),
    };
    for v in &variants {
        let mut cells = vec![v.clone()];
        for c in &controllers {
            let Some(e) = get(c, v) else {
                cells.extend(["-".to_string(), "-".to_string()]);
                continue;
            };
            let effect = if v.starts_with("without") {
                get(c, "all imperfections").map(|all| (all - e) * 1e6)
            } else if v.starts_with("only") {
                get(c, "the drawing").map(|d| (e - d) * 1e6)
            } else {
                None
            };
            cells.push(format!("{:.3}", e * 1e6));
            cells.push(effect.map_or_else(|| "-".to_string(), |x| format!("{x:+.1}")));
        }
        t.row(cells);
    }
    let mut blocks = Vec::new();
    if !summary.is_empty() {
        blocks.push(Block::List(summary));
    }
    blocks.push(Block::Table(t));
    blocks
}
