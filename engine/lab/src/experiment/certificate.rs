//! A calibration as a laboratory reports it: the results per axis and frequency with their
//! expanded uncertainties (GUM, k = 2) and Monte Carlo intervals, each point checked against the
//! conditions of ISO 16063-11, the uncertainty budget laid out as the standard's annex lays it out,
//! the comparison with the paper's Table 3, and a certificate (ISO/IEC 17025, 7.8) in Markdown.

use nalgebra::Complex;
use std::fmt::Write as _;

use super::quantity::{Channel, Metric};
use super::report::data_rows;
use super::results::Results;
use super::spec::{ConditionsSpec, Point, ReportSpec};
use super::table::{Block, Table};
use crate::calibration::Group;
use crate::run::RunSpec;

/// The paper's Table 3 (sensitivity, mV/(m/s^2), per frequency and axis), shipped as data.
pub const PAPER_TABLE3_CSV: &str =
    include_str!("../../../../experiments/data/paper_table3_calibration.csv");

/// One sensitivity of a calibration: axis, frequency, the laboratory's value with its
/// uncertainty, the configured sensor's true value, and what the conditions saw.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationRow {
    /// The excitation axis, `x`, `y` or `z`: the point's swept `motion.axis`.
    pub axis: String,
    /// The excitation frequency (Hz): the point's swept `motion.frequency_hz`.
    pub freq_hz: f64,
    /// The displacement amplitude (mm) the point declares (`motion.amplitude_mm`, swept or the
    /// experiment's); NaN for a point of results whose declaration is not at hand.
    pub amplitude_mm: f64,
    /// The corrected sensitivity |S| (V/(m/s^2)).
    pub sensitivity_v_per_m_s2: f64,
    /// Its GUM expanded uncertainty (V/(m/s^2), k = 2).
    pub expanded_uncertainty_v_per_m_s2: f64,
    /// Method 3's uncorrected value (V/(m/s^2)).
    pub raw_sensitivity_v_per_m_s2: f64,
    /// The Monte Carlo's 95 % interval (V/(m/s^2)).
    pub interval_v_per_m_s2: [f64; 2],
    /// The configured sensor's sensitivity through its own frequency response at the true
    /// frequency (V/(m/s^2)): the value the calibration should find.
    pub true_sensitivity_v_per_m_s2: f64,
    /// The corrected phase of the sensitivity, phi_u - phi_a (rad).
    pub phase_rad: f64,
    /// Its GUM expanded uncertainty (rad, k = 2).
    pub phase_expanded_uncertainty_rad: f64,
    /// The Monte Carlo's 95 % interval of the phase (rad).
    pub interval_phase_rad: [f64; 2],
    /// The configured sensor's phase at the true frequency (rad), from its frequency response.
    pub true_phase_rad: f64,
    /// Column of the 3x3 matrix from this excitation: (measured, true, type A expanded
    /// uncertainty per component) for channels x, y, z (V/(m/s^2)).
    pub column: [(Complex<f64>, Complex<f64>, f64); 3],
    /// Each budget group's contribution: relative to |S|, and in phase (rad), k = 1.
    pub contributions: Vec<(Group, f64, f64)>,
    /// Harmonic distortion of the acceleration, eq. (30), from the interferometer (a fraction,
    /// for the conditions); NaN when it could not be computed.
    pub distortion: f64,
    /// Transverse motion ratio, eq. (29) (a fraction); NaN when it could not be computed.
    pub transverse: f64,
    /// The main channel's RMS left by a fit of the fundamental and harmonics 2 to 5, over the
    /// fundamental's RMS (a fraction); NaN when it could not be computed.
    pub noise: f64,
}

impl CalibrationRow {
    /// The conditions this point breaks, each as "what value > limit"; empty: all held.
    pub fn violations(&self, c: &ConditionsSpec) -> Vec<String> {
        let mut v = Vec::new();
        for (what, x, limit) in [
            ("distortion", self.distortion, c.max_distortion),
            ("transverse motion", self.transverse, c.max_transverse),
            ("noise", self.noise, c.max_noise),
        ] {
            // A figure that could not be computed (NaN) does not show the condition held.
            if x.is_nan() || x > limit {
                v.push(format!(
                    "{what} {:.2} % > {:.2} %",
                    100.0 * x,
                    100.0 * limit
                ));
            }
        }
        v
    }
}

/// The displacement amplitude (mm) point `p` ran at: its swept value, or its declaration's among
/// `points` (the experiment's motion, when the amplitude is not swept).
fn declared_amplitude_mm(p: &super::PointResult, points: &[Point]) -> Option<f64> {
    if let Some(a) = p.values.get("motion.amplitude_mm") {
        return a.as_f64();
    }
    points
        .iter()
        .find(|q| q.index == p.index)?
        .decl
        .motion
        .amplitude_mm
}

/// The calibration results by axis and frequency (completed points with the budget's metrics).
/// `points` are the experiment's (the results' points by index), for what a point declares
/// without sweeping it (its amplitude).
pub fn calibration_rows(results: &Results, points: &[Point]) -> Vec<CalibrationRow> {
    let mut rows: Vec<CalibrationRow> = results
        .points
        .iter()
        .filter(|p| p.status.is_completed())
        .filter_map(|p| {
            let g = |k: Metric| k.of(p);
            let col = |c: Channel| -> Option<(Complex<f64>, Complex<f64>, f64)> {
                Some((
                    Complex::new(g(Metric::ColumnRe(c))?, g(Metric::ColumnIm(c))?),
                    Complex::new(g(Metric::TrueColumnRe(c))?, g(Metric::TrueColumnIm(c))?),
                    g(Metric::ColumnExpandedUncertainty(c))?,
                ))
            };
            let contributions = Group::ALL
                .iter()
                .map(|&gr| {
                    Some((
                        gr,
                        g(Metric::BudgetRelative(gr))?,
                        g(Metric::BudgetPhase(gr))?,
                    ))
                })
                .collect::<Option<Vec<_>>>()?;
            Some(CalibrationRow {
                axis: p.values.get("motion.axis")?.as_str()?.to_string(),
                freq_hz: p.values.get("motion.frequency_hz")?.as_f64()?,
                amplitude_mm: declared_amplitude_mm(p, points).unwrap_or(f64::NAN),
                sensitivity_v_per_m_s2: g(Metric::CorrectedSensitivity)?,
                expanded_uncertainty_v_per_m_s2: g(Metric::SensitivityExpandedUncertainty)?,
                raw_sensitivity_v_per_m_s2: g(Metric::Sensitivity)?,
                interval_v_per_m_s2: [g(Metric::McSensitivityLow)?, g(Metric::McSensitivityHigh)?],
                true_sensitivity_v_per_m_s2: g(Metric::TrueSensitivity)?,
                phase_rad: g(Metric::CorrectedPhase)?,
                phase_expanded_uncertainty_rad: g(Metric::SensitivityPhaseExpandedUncertainty)?,
                interval_phase_rad: [g(Metric::McPhaseLow)?, g(Metric::McPhaseHigh)?],
                true_phase_rad: g(Metric::TruePhase)?,
                column: [col(Channel::X)?, col(Channel::Y)?, col(Channel::Z)?],
                contributions,
                distortion: g(Metric::HarmonicDistortion).unwrap_or(f64::NAN),
                transverse: g(Metric::Transverse).unwrap_or(f64::NAN),
                noise: g(Metric::Noise).unwrap_or(f64::NAN),
            })
        })
        .collect();
    rows.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz).then(a.axis.cmp(&b.axis)));
    rows
}

/// Repeated points (the declaration's `repeats`, independent noise seeds) pooled per axis and
/// frequency: (axis, frequency, repeats, mean sensitivity, its expanded uncertainty 2 s / sqrt(n)).
pub fn calibration_repeats(rows: &[CalibrationRow]) -> Vec<(String, f64, usize, f64, f64)> {
    let mut out: Vec<(String, f64, usize, f64, f64)> = Vec::new();
    let mut i = 0;
    while i < rows.len() {
        let same: Vec<f64> = rows[i..]
            .iter()
            .take_while(|r| r.axis == rows[i].axis && r.freq_hz == rows[i].freq_hz)
            .map(|r| r.sensitivity_v_per_m_s2)
            .collect();
        if let Ok((mean, u)) = crate::metrics::expanded_uncertainty(&same) {
            out.push((rows[i].axis.clone(), rows[i].freq_hz, same.len(), mean, u));
        }
        i += same.len();
    }
    out
}

fn axis_index(axis: &str) -> usize {
    match axis {
        "x" => 0,
        "y" => 1,
        _ => 2,
    }
}

/// The paper's Table 3 as (frequency, [x, y, z] mV/(m/s^2)).
/// The paper's Table 3 from the shipped data: frequency (Hz) and the x, y, z sensitivities
/// (mV/(m/s^2)).
pub(super) fn paper_table3() -> Vec<(f64, [f64; 3])> {
    data_rows(PAPER_TABLE3_CSV)
        .filter(|r| r.len() == 5)
        .map(|r| (r[0], [r[2], r[3], r[4]]))
        .collect()
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

/// The calibration as a report: a line on the method, the table of every point, the repeats
/// pooled, each axis's budget and the paper's Table 3 against our uncertainty.
pub fn calibration_report(results: &Results, spec: &ReportSpec, points: &[Point]) -> Vec<Block> {
    let rows = calibration_rows(results, points);
    let mut blocks = vec![Block::Text(
        "Sensitivity by ISO 16063-11 method 3, corrected for the laboratory's known effects, in mV/(m/s^2). \
         U: GUM expanded uncertainty (k = 2); MC: Monte Carlo 95 % interval (GUM S1); true: the configured \
         sensor through its own response; raw: method 3 uncorrected."
            .into(),
    )];
    let mut t = Table::new(
        "Sensitivity per point",
        &[
            "f (Hz)",
            "axis",
            "S (mV/(m/s^2))",
            "U (k=2)",
            "MC low",
            "MC high",
            "true",
            "dev (ppm)",
            "raw (ppm)",
            "phase (mrad)",
            "U (k=2)",
            "true",
            "conditions",
        ],
    );
    t.breaks = vec![2, 9, 12];
    for r in &rows {
        let v = r.violations(&spec.conditions);
        let ppm = |x: f64| format!("{:.1}", 1e6 * (x / r.true_sensitivity_v_per_m_s2 - 1.0));
        let mv = |x: f64| format!("{:.4}", x * 1e3);
        t.row(vec![
            r.freq_hz.to_string(),
            r.axis.clone(),
            mv(r.sensitivity_v_per_m_s2),
            mv(r.expanded_uncertainty_v_per_m_s2),
            mv(r.interval_v_per_m_s2[0]),
            mv(r.interval_v_per_m_s2[1]),
            mv(r.true_sensitivity_v_per_m_s2),
            ppm(r.sensitivity_v_per_m_s2),
            ppm(r.raw_sensitivity_v_per_m_s2),
            mv(r.phase_rad),
            mv(r.phase_expanded_uncertainty_rad),
            mv(r.true_phase_rad),
            if v.is_empty() {
                "held".to_string()
            } else {
                format!("OUTSIDE: {}", v.join(", "))
            },
        ]);
    }
    blocks.push(Block::Table(t));
    let pooled = calibration_repeats(&rows);
    if !pooled.is_empty() {
        let mut t = Table::new(
            "Repeats pooled (independent noise seeds): the mean sensitivity, U = 2 s / sqrt(n)",
            &["f (Hz)", "axis", "n", "mean (mV/(m/s^2))", "U", "true"],
        );
        for (axis, f, n, mean, u) in pooled {
            let truth = rows
                .iter()
                .find(|r| r.axis == axis && r.freq_hz == f)
                .map_or(f64::NAN, |r| r.true_sensitivity_v_per_m_s2);
            t.row(vec![
                f.to_string(),
                axis,
                n.to_string(),
                format!("{:.4}", mean * 1e3),
                format!("{:.4}", u * 1e3),
                format!("{:.4}", truth * 1e3),
            ]);
        }
        blocks.push(Block::Table(t));
    }
    blocks.extend(budget_tables(&rows).into_iter().map(Block::Table));
    blocks.extend(table3_comparison(&rows));
    blocks
}

/// The budget at each axis's lowest and highest frequency, one row per source group, as the
/// annex of ISO 16063-11 lays it out (contribution to the relative standard uncertainty of |S|
/// and to the phase's, k = 1), and the combined and expanded figures.
fn budget_tables(rows: &[CalibrationRow]) -> Vec<Table> {
    let mut tables = Vec::new();
    for axis in ["x", "y", "z"] {
        let on: Vec<&CalibrationRow> = rows.iter().filter(|r| r.axis == axis).collect();
        let (Some(lo), Some(hi)) = (on.first(), on.last()) else {
            continue;
        };
        let lo_s = format!("magnitude at {} Hz (ppm)", lo.freq_hz);
        let lo_p = format!("phase at {} Hz (urad)", lo.freq_hz);
        let hi_s = format!("magnitude at {} Hz (ppm)", hi.freq_hz);
        let hi_p = format!("phase at {} Hz (urad)", hi.freq_hz);
        let mut t = Table::new(
            format!("Uncertainty budget, {axis} axis: each source's contribution u_i(y) (k = 1)"),
            &["source", &lo_s, &lo_p, &hi_s, &hi_p],
        );
        t.breaks = vec![1, 3];
        let mut row = |name: &str, a: f64, pa: f64, b: f64, pb: f64| {
            t.row(vec![
                name.to_string(),
                format!("{:.2}", a * 1e6),
                format!("{:.3}", pa * 1e6),
                format!("{:.2}", b * 1e6),
                format!("{:.3}", pb * 1e6),
            ]);
        };
        for (i, (g, a, pa)) in lo.contributions.iter().enumerate() {
            let (_, b, pb) = hi.contributions[i];
            if *a == 0.0 && b == 0.0 && *pa == 0.0 && pb == 0.0 {
                continue;
            }
            row(g.label(), *a, *pa, b, pb);
        }
        let combined = |r: &CalibrationRow| {
            (
                r.expanded_uncertainty_v_per_m_s2 / r.sensitivity_v_per_m_s2 / 2.0,
                r.phase_expanded_uncertainty_rad / 2.0,
            )
        };
        let ((a, pa), (b, pb)) = (combined(lo), combined(hi));
        row("combined standard uncertainty u_c", a, pa, b, pb);
        row(
            "expanded uncertainty U (k = 2)",
            2.0 * a,
            2.0 * pa,
            2.0 * b,
            2.0 * pb,
        );
        tables.push(t);
    }
    tables
}

/// The paper's Table 3 beside our uncertainty: per axis its mean over 0.5-5 Hz and its scatter,
/// whether each of its points lies within our U of its own mean, which of our sources dominate at
/// the band's ends, and for the sources that change with frequency (noise, tilt, frame, floor)
/// how much larger each would have to be, alone, for its scatter to be the paper's.
fn table3_comparison(rows: &[CalibrationRow]) -> Vec<Block> {
    let paper = paper_table3();
    if paper.is_empty() || rows.is_empty() {
        return Vec::new();
    }
    let mut blocks = vec![Block::Text(
        "The paper's Table 3 against our uncertainty: does its scatter about its own mean lie inside our U?"
            .into(),
    )];
    let mut t = Table::new(
        "",
        &[
            "axis",
            "paper mean (mV/(m/s^2))",
            "scatter s (%)",
            "peak to peak (%)",
            "our mean U, k = 2 (%)",
            "its points within our U",
        ],
    );
    let mut notes = Vec::new();
    for axis in ["x", "y", "z"] {
        let i = axis_index(axis);
        let ours: Vec<&CalibrationRow> = rows.iter().filter(|r| r.axis == axis).collect();
        if ours.is_empty() {
            continue;
        }
        let values: Vec<f64> = paper.iter().map(|p| p.1[i]).collect();
        let (mean, std) = mean_std(&values);
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let mut inside = 0;
        let mut compared = 0;
        for (f, v) in paper.iter().map(|p| (p.0, p.1[i])) {
            if let Some(r) = ours.iter().find(|r| (r.freq_hz - f).abs() < 1e-6) {
                compared += 1;
                let u_rel = r.expanded_uncertainty_v_per_m_s2 / r.sensitivity_v_per_m_s2;
                if ((v - mean) / mean).abs() <= u_rel {
                    inside += 1;
                }
            }
        }
        let u_mean = ours
            .iter()
            .map(|r| r.expanded_uncertainty_v_per_m_s2 / r.sensitivity_v_per_m_s2)
            .sum::<f64>()
            / ours.len() as f64;
        t.row(vec![
            axis.to_string(),
            format!("{mean:.3}"),
            format!("{:.3}", 100.0 * std / mean),
            format!("{:.2}", 100.0 * (hi - lo) / mean),
            format!("{:.3}", 100.0 * u_mean),
            format!("{inside} of {compared}"),
        ]);
        for r in [ours[0], ours[ours.len() - 1]] {
            notes.push(format!(
                "{axis}, dominant at {} Hz: {}",
                r.freq_hz,
                dominant_sources(r)
            ));
        }
        // A source that changes with frequency scatters the results; for each, the factor by
        // which its uncertainty (hence its effect) would have to grow, alone, for the scatter it
        // gives over the band (its RMS contribution) to equal the paper's.
        let target = std / mean;
        let needs = scatter_factors(&ours, target);
        notes.push(format!(
            "{axis}, to scatter by the paper's {:.3} %, alone: {}",
            100.0 * target,
            needs.join("; ")
        ));
    }
    blocks.push(Block::Table(t));
    blocks.push(Block::List(notes));
    blocks
}

/// The three largest contributions to the relative uncertainty of |S| at a point (k = 1, the
/// non-zero ones), each as its source and its size in ppm, joined by "; ".
fn dominant_sources(r: &CalibrationRow) -> String {
    let mut c = r.contributions.clone();
    c.sort_by(|a, b| b.1.total_cmp(&a.1));
    let top: Vec<String> = c
        .iter()
        .take(3)
        .filter(|x| x.1 > 0.0)
        .map(|(g, v, _)| format!("{} {:.1} ppm", g.label(), v * 1e6))
        .collect();
    top.join("; ")
}

/// For each source that changes with frequency (noise, tilt, frame, floor), the factor by which it
/// would have to grow, alone, for its RMS contribution over `ours` to be the relative scatter
/// `target`; or that the axis or rig has none of it.
fn scatter_factors(ours: &[&CalibrationRow], target: f64) -> Vec<String> {
    let mut needs = Vec::new();
    for g in [
        Group::AccelerometerNoise,
        Group::Tilt,
        Group::Frame,
        Group::Ground,
    ] {
        let rms = (ours
            .iter()
            .map(|r| {
                r.contributions
                    .iter()
                    .find(|c| c.0 == g)
                    .map_or(0.0, |c| c.1 * c.1)
            })
            .sum::<f64>()
            / ours.len() as f64)
            .sqrt();
        if rms > 0.0 {
            needs.push(format!("{} x {:.0}", g.label(), target / rms));
        } else {
            needs.push(format!("{}: none on this axis or rig", g.label()));
        }
    }
    needs
}

/// A certificate of the calibration (ISO/IEC 17025, 7.8, as a calibration laboratory lays it
/// out), in Markdown: the item, the method, the conditions, the traceability, the results per
/// axis with U (k = 2), the points outside the conditions, and the budget at the band's ends.
/// `points` are the experiment's ([`calibration_rows`]); `spec` is one point's run (the rig, the
/// instruments, the laboratory's sources); `figures` the Markdown of the figures to include.
pub fn calibration_certificate(
    results: &Results,
    report: &ReportSpec,
    points: &[Point],
    spec: &RunSpec,
    figures: &str,
) -> String {
    let rows = calibration_rows(results, points);
    let m = &spec.rig.machine;
    let s = &m.measurement;
    let acc = &spec.rig.instruments.accelerometer;
    // Writing into a String cannot fail: `.ok()` drops the result that is always Ok.
    let mut out = String::new();
    writeln!(
        out,
        "# Calibration certificate: triaxial accelerometer, sensitivity by laser interferometry\n"
    )
    .ok();
    writeln!(
        out,
        "This certificate was produced by a simulation (sixdof-sim), not by a laboratory: every value below is what the simulated laboratory measured of a configured sensor, with the uncertainty its budget assigns.\n"
    ).ok();
    writeln!(out, "## 1. Item calibrated\n").ok();
    writeln!(
        out,
        "- Triaxial accelerometer of nominal sensitivity matrix {:?} mV/(m/s^2) (row: channel), mounted at {:?} m on the platform, axes at {:?} rad to the platform's.\n- Acquisition: {}-bit ADC over +-{} V, sensor bandwidth {} Hz.\n",
        acc.sensitivity_mv_per_m_s2,
        acc.mount_in_platform_m,
        acc.orientation_in_platform_rad,
        acc.adc_bits,
        acc.adc_range_v,
        acc.cutoff_hz
    ).ok();
    writeln!(out, "## 2. Method\n").ok();
    writeln!(
        out,
        "ISO 16063-11, method 3 (sine approximation): sine motion along x, y and z of the 6-PSS platform, the displacement by a homodyne laser interferometer, both signals fitted over whole periods; S = u^ / (w^2 s^), phase phi_u - phi_s - pi. Corrected for the tilt estimated from the encoders, the frame's motion, and the stated values of every source below. Monte Carlo by GUM Supplement 1 with {} trials per point.\n",
        report.trials.unwrap_or(crate::calibration::DEFAULT_TRIALS)
    ).ok();
    write_conditions(&mut out, spec, report);
    writeln!(out, "## 4. Traceability\n").ok();
    writeln!(
        out,
        "Length: the laser's vacuum wavelength {} nm (relative u = {:e}), in air by Edlen's equation as updated by Birch and Downs (1993/94) from the temperature, pressure and humidity above. Time: the acquisition's time base (relative u = {:e}).\n",
        spec.rig.instruments.interferometer.wavelength_m * 1e9,
        s.wavelength_relative.u,
        s.time_base_relative.u
    ).ok();
    write_results(&mut out, &rows, report);
    let budget: Vec<Block> = budget_tables(&rows).into_iter().map(Block::Table).collect();
    writeln!(
        out,
        "## 6. Uncertainty budget\n\n{}\n",
        super::table::markdown(&budget)
    )
    .ok();
    if !figures.is_empty() {
        writeln!(out, "## 7. Figures\n\n{figures}").ok();
    }
    out
}

/// Section 3 of the certificate, the conditions: the machine, the air, the temperatures, the
/// frame, the floor, and the limits each point is checked against.
fn write_conditions(out: &mut String, spec: &RunSpec, report: &ReportSpec) {
    let m = &spec.rig.machine;
    let s = &m.measurement;
    let q = |x: sim_plant::as_built::Quantity, unit: &str| {
        format!("{} {unit} (u = {} {unit})", x.value, x.u)
    };
    // Writing into a String cannot fail: `.ok()` drops the result that is always Ok.
    writeln!(out, "## 3. Conditions\n").ok();
    writeln!(
        out,
        "- Machine: {} (`{}`).\n- Air: {}, {}, {}.\n- Sensor temperature {}; reference temperature {} degrees C.\n- Frame: {}.\n- Floor: {}.\n- Each point is checked against: distortion <= {} %, transverse motion <= {} %, noise <= {} %.\n",
        m.title,
        m.source,
        q(s.air_temperature_c, "degrees C"),
        q(s.air_pressure_pa, "Pa"),
        q(s.air_humidity_percent, "% RH"),
        q(s.sensor_temperature_c, "degrees C"),
        s.reference_temperature_c,
        s.frame.map_or("rigid".to_string(), |f| format!(
            "{}, {}, damping ratio {}",
            q(f.mass_kg, "kg"),
            q(f.stiffness_n_per_m, "N/m"),
            f.damping_ratio.value
        )),
        s.ground_noise_level
            .map_or("still".to_string(), |l| format!(
                "Peterson's models at level {l} (0 low, 1 high noise)"
            )),
        100.0 * report.conditions.max_distortion,
        100.0 * report.conditions.max_transverse,
        100.0 * report.conditions.max_noise
    ).ok();
}

/// Section 5 of the certificate, the results: a table row per point (axis by axis) with U
/// (k = 2), and the points outside the conditions, whose values are not certified.
fn write_results(out: &mut String, rows: &[CalibrationRow], report: &ReportSpec) {
    // Writing into a String cannot fail: `.ok()` drops the result that is always Ok.
    writeln!(out, "## 5. Results\n").ok();
    writeln!(
        out,
        "| axis | f (Hz) | displacement (mm) | S (mV/(m/s^2)) | U (k = 2) | MC 95 % interval | phase (degrees) | U (k = 2) | conditions |\n|---|---|---|---|---|---|---|---|---|"
    ).ok();
    let mut outside = Vec::new();
    for axis in ["x", "y", "z"] {
        for r in rows.iter().filter(|r| r.axis == axis) {
            let v = r.violations(&report.conditions);
            let ok = if v.is_empty() {
                "held".to_string()
            } else {
                outside.push(format!(
                    "{} axis, {} Hz: {}",
                    r.axis,
                    r.freq_hz,
                    v.join(", ")
                ));
                "**outside**".to_string()
            };
            writeln!(
                out,
                "| {} | {} | {} | {:.4} | {:.4} | [{:.4}, {:.4}] | {:.4} | {:.4} | {} |",
                r.axis,
                r.freq_hz,
                r.amplitude_mm,
                r.sensitivity_v_per_m_s2 * 1e3,
                r.expanded_uncertainty_v_per_m_s2 * 1e3,
                r.interval_v_per_m_s2[0] * 1e3,
                r.interval_v_per_m_s2[1] * 1e3,
                r.phase_rad.to_degrees(),
                r.phase_expanded_uncertainty_rad.to_degrees(),
                ok
            )
            .ok();
        }
    }
    writeln!(
        out,
        "\nThe expanded uncertainty U is the combined standard uncertainty multiplied by the coverage factor k = 2, which for a normal distribution corresponds to a coverage probability of about 95 %. {}\n",
        if outside.is_empty() {
            "Every point held the conditions.".to_string()
        } else {
            format!(
                "These points were outside the conditions and their values are not certified: {}.",
                outside.join("; ")
            )
        }
    ).ok();
}
