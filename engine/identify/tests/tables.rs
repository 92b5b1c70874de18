//! The table route against a synthetic truth: a table made by simulating a known rig is fitted
//! back, from another start, within the uncertainties the fit reports.

use sim_identify::tables::{
    Cell, FitOptions, Kind, Simulation, Tables, default_params, fit_tables, mirrored_bias_n,
};
use std::path::Path;

fn experiment() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/feedforward.rhai"
    ))
}

/// Shortened so the test stays quick: one period measured, none discarded, a 0.2 s hold. The
/// data and the fit use the same experiment, so the truth is exactly reachable.
fn sets() -> Vec<String> {
    vec![
        "motion.cycles=1".into(),
        "motion.discard_cycles=0".into(),
        "hold_s=0.2".into(),
    ]
}

#[test]
fn a_table_made_from_a_known_rig_is_fitted_back_within_its_uncertainties() {
    let paper = Tables::read(&[Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/data/paper_table2_peak_error.csv"
    ))])
    .expect("the paper's table");
    let sim = Simulation::new(
        experiment(),
        &sets(),
        Some("zhai2024"),
        &paper.amplitudes_mm(),
    )
    .expect("the experiment");
    let drawing = sim_lab::machine::drawing(None, &sim.base_rig, None).expect("drawing");
    let params = default_params(75.0, 2.0, &Kind::DEFAULT);
    // The truth: a machine near zhai2024 but not it (masses, stiffness, feedforward path moved).
    let truth: Vec<f64> = params
        .iter()
        .map(|p| {
            let k = p.slider as f64;
            match p.kind {
                Kind::MovingMass => 3.5 + 0.2 * k,
                Kind::ForceConstant => 72.0 + 1.5 * k,
                Kind::FeedforwardGain => 0.9 + 0.05 * k,
                Kind::FeedforwardOffset => -4.0 + 0.6 * k,
                Kind::Viscous => 5.0 + 1.5 * k,
            }
        })
        .collect();
    let predicted = sim_identify::tables::predict_cells(&paper, &sim, &drawing, &params, &truth)
        .expect("simulates the truth");
    let table = Tables {
        cells: predicted
            .iter()
            .map(|c| Cell {
                value_m: c.fitted_m,
                ..c.cell
            })
            .collect(),
        sources: vec!["synthetic".into()],
    };
    let opts = FitOptions::default();
    let fit = fit_tables(&table, &sim, &drawing, &params, &opts, &mut |_| {}).expect("fits");
    eprintln!("{}", fit.report_markdown("synthetic truth"));
    // A peak or RMS error sees the static part of the feedforward's miss, D = G (1 - g) - o, mostly
    // by its size: with the gains near 1, as here (0.9-1.15), the bias o' = 2 G (1 - g) - o fits a
    // slider's cells nearly alike (G its static load, the gain g unchanged; the sign shows only
    // through (1 - g) times the static load's change along the motion). So each slider's truth is
    // the one of its two mirror images nearer the estimate, and every parameter must lie within
    // 3 u of it; that the mirror fits the cells is checked below with the rest.
    let statics = sim_model::dynamics::static_forces(&drawing, &drawing.home()).expect("statics");
    let find = |kind: Kind, slider: usize| {
        params
            .iter()
            .position(|p| p.kind == kind && p.slider == slider)
            .expect("a parameter")
    };
    let mut reference = truth.clone();
    let mut mirrored = Vec::new();
    for slider in 0..6 {
        let (kg, ko) = (
            find(Kind::FeedforwardGain, slider),
            find(Kind::FeedforwardOffset, slider),
        );
        let mirror = mirrored_bias_n(statics[slider].abs(), truth[kg], truth[ko]);
        if (fit.estimate[ko] - mirror).abs() < (fit.estimate[ko] - truth[ko]).abs() {
            reference[ko] = mirror;
            mirrored.push(slider + 1);
        }
    }
    eprintln!("sliders on the mirrored branch of the feedforward's static miss: {mirrored:?}");
    let mut worst: f64 = 0.0;
    for (i, p) in params.iter().enumerate() {
        let z = (fit.estimate[i] - reference[i]) / fit.uncertainty[i];
        worst = worst.max(z.abs());
        assert!(
            z.abs() <= 3.0,
            "{}: {} against the truth {} (u {}; mirrored branches {mirrored:?})",
            p.name(),
            fit.estimate[i],
            reference[i],
            fit.uncertainty[i]
        );
    }
    eprintln!("worst |estimate - truth| / u = {worst:.2}");
    // The cells come back within the scatter the fit assumes. Not exactly: the priors (centred on
    // the drawing, 1.5 kg, 10 %, 0.3 and 5 N wide) pull the estimate off the truth wherever that
    // costs the cells less than the priors gain, in units of the assumed 2 % per cell; so each
    // cell within three of those 2 %, and their scatter (s^2) below one.
    let sigma = opts.data_sigma_rel;
    for c in &fit.cells {
        assert!(
            c.residual().abs() < 3.0 * sigma,
            "{}: {:+.2} %",
            c.cell.name(),
            c.residual() * 100.0
        );
    }
    assert!(fit.scale < 1.0, "s^2 = {}", fit.scale);
    eprintln!(
        "largest cell deviation {:.2} %, s^2 = {:.3}, {} iterations, {} simulations",
        fit.cells
            .iter()
            .map(|c| c.residual().abs())
            .fold(0.0, f64::max)
            * 100.0,
        fit.scale,
        fit.iterations,
        fit.evaluations
    );
}

/// A bad `rig_overrides` keeps its underlying error as the source, with the message as before: a
/// value TOML has not (a null) the JSON error, a value the rig refuses the rig file's error.
#[test]
fn a_bad_rig_override_keeps_its_error_as_the_source() {
    use std::error::Error as _;
    let with = |set: &str| {
        let mut s = sets();
        s.push(set.into());
        Simulation::new(experiment(), &s, Some("zhai2024"), &[1.0]).expect_err("refused")
    };
    let e = with("rig_overrides.sliders=null");
    let m = e.to_string();
    let json = e
        .source()
        .and_then(|s| s.downcast_ref::<serde_json::Error>())
        .expect("a serde_json::Error source");
    assert_eq!(m, format!("the rig: rig_overrides: {json}"));

    let e = with("rig_overrides.sliders.moving_mass_kg=-1");
    let m = e.to_string();
    let rig = e
        .source()
        .and_then(|s| s.downcast_ref::<sim_plant::as_built::RigFileError>())
        .expect("a RigFileError source");
    assert_eq!(m, format!("the rig: {rig}"));
    assert!(m.contains("moving_mass_kg"), "{m}");
}
