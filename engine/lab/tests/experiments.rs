//! The experiment runner: points expand deterministically, every bad point is refused before
//! anything runs, shards merge into exactly the unsharded results, an interrupted run resumes, a
//! point that fails while running is recorded while the others finish, and the shipped feedforward
//! experiment shows the paper's effect.

mod common;

use common::assert_golden;
use serde_json::{Value, json};
use sim_lab::experiment::{Experiment, Progress, Results, RunOptions, Shard, merge};
use std::path::PathBuf;
use std::sync::Mutex;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sim-exp-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// Two controllers x two amplitudes on the reduced plant, half a cycle each: quick.
fn small() -> Value {
    json!({
        "name": "small",
        "plant": "reduced",
        "hold_s": 0.2,
        "motion": { "axis": "z", "amplitude_mm": 5.0, "frequency_hz": 1.0, "cycles": 0.5 },
        "controllers": [
            { "label": "PID", "script": "native:pid" },
            { "label": "FF", "script": "native:feedforward", "params": { "mode": "full_rate" } }
        ],
        "sweep": { "motion.amplitude_mm": [5.0, 10.0] },
    })
}

fn run(
    exp: &Experiment,
    out: &std::path::Path,
    shard: Option<&str>,
    resume: bool,
    jobs: usize,
) -> (Results, usize) {
    let opts = RunOptions {
        out: out.to_path_buf(),
        shard: shard.map(|s| Shard::parse(s).expect("shard")),
        resume,
        jobs: Some(jobs),
        series: false,
    };
    let ran = Mutex::new(0);
    let results = exp
        .run(&opts, &|p| {
            if let Progress::Finished { .. } = p {
                *ran.lock().expect("lock") += 1;
            }
        })
        .expect("runs");
    let n = *ran.lock().expect("lock");
    (results, n)
}

#[test]
fn shards_merge_into_the_unsharded_results_and_resume_skips_finished_points() {
    let exp = Experiment::from_declaration("small", small(), &[]).expect("valid");
    assert_eq!(exp.points.len(), 4);
    let whole_dir = temp("whole");
    let (whole, n) = run(&exp, &whole_dir, None, false, 2);
    assert_eq!(n, 4);
    assert!(
        whole.points.iter().all(|p| p.status.is_completed()),
        "{:?}",
        whole.points
    );
    // Three shards (uneven: 2, 1, 1 points) merged give the same results, byte for byte on disk.
    let mut parts = Vec::new();
    for k in 1..=3 {
        let (r, _) = run(
            &exp,
            &temp(&format!("shard{k}")),
            Some(&format!("{k}/3")),
            false,
            1,
        );
        parts.push(r);
    }
    let merged = merge(&parts).expect("same experiment");
    assert_eq!(merged, whole);
    let merged_dir = temp("merged");
    merged.write(&merged_dir).expect("write");
    for f in ["results.json", "summary.csv"] {
        let a = std::fs::read_to_string(whole_dir.join(f)).expect("whole");
        let b = std::fs::read_to_string(merged_dir.join(f)).expect("merged");
        assert_eq!(a, b, "{f}");
    }
    // An interrupted run: shard 1/2 finished in the folder, then the whole run resumes there and
    // runs only the other two points; one thread or two, the result is the same. The kept points
    // are read back from results.json: this failed by one ulp until serde_json's float_roundtrip.
    let resume_dir = temp("resume");
    run(&exp, &resume_dir, Some("1/2"), false, 1);
    let (resumed, n) = run(&exp, &resume_dir, None, true, 1);
    assert_eq!(n, 2, "the two finished points are kept");
    assert_eq!(resumed, whole);
    // A changed declaration refuses to resume into the old folder.
    let other = Experiment::from_declaration("small", small(), &["seed=7".into()]).expect("valid");
    let opts = RunOptions {
        out: resume_dir.clone(),
        resume: true,
        ..RunOptions::default()
    };
    let e = other.run(&opts, &|_| {}).expect_err("another declaration");
    assert!(e.to_string().contains("another declaration"), "{e}");
    // Results of an earlier schema (other metric names) are refused by name, not resumed into.
    let file = resume_dir.join("results.json");
    let text = std::fs::read_to_string(&file).expect("results");
    let older = text.replacen(
        &format!(
            "\"schema_version\": {}",
            sim_lab::experiment::RESULTS_SCHEMA_VERSION
        ),
        "\"schema_version\": 1",
        1,
    );
    assert_ne!(older, text, "the version is in the file");
    std::fs::write(&file, older).expect("write");
    let e = exp.run(&opts, &|_| {}).expect_err("an older schema");
    assert!(
        e.to_string().contains("found schema 1") && e.to_string().contains("results.json"),
        "{e}"
    );
    for d in [whole_dir, merged_dir, resume_dir] {
        std::fs::remove_dir_all(d).ok();
    }
    for k in 1..=3 {
        std::fs::remove_dir_all(temp(&format!("shard{k}"))).ok();
    }
}

/// Each kind of bad point is named, with the reason, before anything runs.
#[test]
fn bad_points_fail_the_check_with_the_point_and_the_reason() {
    let cases: [(&str, Vec<String>, &str); 6] = [
        (
            "unknown parameter",
            vec!["controllers.PID.params.kpp=1".into()],
            "unknown parameter `kpp`",
        ),
        (
            "unreachable",
            vec!["sweep.motion.amplitude_mm=[5, 400]".into()],
            "point 2",
        ),
        (
            "missing platform",
            vec!["platform=\"no/such.toml\"".into()],
            "no/such.toml",
        ),
        (
            "missing instruments",
            vec!["instruments_file=\"no/instr.toml\"".into()],
            "no/instr.toml",
        ),
        (
            "typo in a field",
            vec!["motion.frequency=1".into()],
            "frequency",
        ),
        ("bad axis", vec!["motion.axis=\"w\"".into()], "motion.axis"),
    ];
    for (what, sets, expect) in cases {
        let text = match Experiment::from_declaration("small", small(), &sets) {
            Err(e) => e.to_string(),
            Ok(exp) => {
                let errors: Vec<String> = exp
                    .check()
                    .into_iter()
                    .filter_map(|r| r.err().map(|e| e.to_string()))
                    .collect();
                assert!(!errors.is_empty(), "{what}: no error");
                let out = temp("bad");
                let opts = RunOptions {
                    out: out.clone(),
                    ..RunOptions::default()
                };
                let e = exp.run(&opts, &|_| {}).expect_err("refused before running");
                assert!(e.to_string().contains("nothing was run"), "{e}");
                assert!(!out.join("results.json").exists(), "{what}: wrote results");
                errors.join("\n")
            }
        };
        assert!(text.contains(expect), "{what}: {text}");
    }
}

/// A controller that fails mid-run fails its own points; the others finish.
#[test]
fn a_point_that_fails_while_running_is_recorded_and_the_rest_finish() {
    let dir = temp("failing");
    std::fs::create_dir_all(&dir).expect("dir");
    let script = dir.join("late_nan.rhai");
    std::fs::write(
        &script,
        "fn params() { #{} }\nfn init(p) { #{} }\nfn step(obs, p) {\n  if obs.time_s > 0.3 { fill(0.0 / 0.0) } else { model().static_forces(obs.reference.pose) }\n}\n",
    )
    .expect("write");
    let mut decl = small();
    decl["controllers"][1] = json!({ "label": "NaN", "script": script.display().to_string() });
    let exp = Experiment::from_declaration("small", decl, &[]).expect("valid");
    let (r, _) = run(&exp, &dir.join("out"), None, false, 2);
    let status: Vec<&str> = r.points.iter().map(|p| p.status.as_str()).collect();
    assert_eq!(status, ["completed", "failed", "completed", "failed"]);
    let e = r.points[1].error.clone().expect("error");
    assert!(
        e.contains("late_nan.rhai") && e.contains("not finite"),
        "{e}"
    );
    // Failing after its window began, a point keeps the figures it measured.
    assert!(r.points[1].metrics["peak_error_max_m"] > 0.0);
    // Failing in the hold, before its window, it has measured nothing: no figures, no metrics
    // (they were 0.0, as if it had followed perfectly).
    let early = dir.join("early_nan.rhai");
    std::fs::write(
        &early,
        "fn params() { #{} }\nfn init(p) { #{} }\nfn step(obs, p) {\n  if obs.time_s > 0.1 { fill(0.0 / 0.0) } else { model().static_forces(obs.reference.pose) }\n}\n",
    )
    .expect("write");
    let mut decl = small();
    decl["controllers"][1] = json!({ "label": "early NaN", "script": early.display().to_string() });
    let exp = Experiment::from_declaration("small", decl, &[]).expect("valid");
    let (r, _) = run(&exp, &dir.join("out-early"), None, false, 2);
    for p in r.points.iter().filter(|p| p.status.is_failed()) {
        assert!(p.sliders.is_empty(), "{:?}", p.sliders);
        assert!(
            !p.metrics.contains_key("peak_error_max_m")
                && !p.metrics.contains_key("rms_error_mean_m"),
            "{:?}",
            p.metrics
        );
    }
    assert_eq!(r.points.iter().filter(|p| p.status.is_failed()).count(), 2);
    std::fs::remove_dir_all(&dir).ok();
}

/// The shipped experiment, shortened to one measured cycle after one discarded, on the reduced
/// plant: on the ideal rig torque feedforward lowers the peak and the RMS error of every slider at
/// every amplitude; on the paper's machine (zhai2024, the PMAC servo, identified from these cells)
/// every Table 2 cell and Fig. 7 RMS value is within 10 % of the paper and each slider's cut within
/// 5 points of the paper's; and
/// the report sets the paper beside ours.
#[test]
fn the_feedforward_experiment_shows_the_papers_effect() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/feedforward.rhai"
    );
    let exp = Experiment::load(
        std::path::Path::new(path),
        &["motion.cycles=1".into(), "plant=\"reduced\"".into()],
    )
    .expect("loads");
    assert_eq!(exp.points.len(), 20);
    let (r, _) = run(&exp, &temp("ff"), None, false, 2);
    assert_golden("experiment_feedforward", &r);
    for amp in [10.0, 20.0, 40.0, 60.0] {
        let get = |label: &str| {
            r.points
                .iter()
                .find(|p| p.values["controller"] == label && p.values["motion.amplitude_mm"] == amp)
                .expect("point")
        };
        let (pid, ff) = (get("PID (ideal rig)"), get("PID + FF (paper, ideal rig)"));
        for (a, b) in pid.sliders.iter().zip(&ff.sliders) {
            assert!(
                b.peak_error_m < a.peak_error_m && b.rms_error_m < a.rms_error_m,
                "{amp} mm, slider {}: PID {a:?} FF {b:?}",
                a.slider
            );
        }
        // Harmonic distortion well below the paper's 2 %, and the transverse ratio reported.
        assert!(pid.metrics["harmonic_distortion_ratio"] < 0.02);
        assert!(pid.metrics.contains_key("transverse_ratio"));
    }
    let spec = exp.base.report.as_ref().expect("report");
    let (blocks, agreement) = sim_lab::experiment::paper_table2_comparison(&r, spec);
    let report = sim_lab::experiment::table::text(&blocks);
    assert!(report.contains("1069.0"), "{report}");
    assert_eq!(agreement.cells, 56, "{report}");
    // zhai2024 is the fit of these cells (the full experiment on the reduced plant, 53 of 56 within
    // 5 %, all within 9.4 %): the shortened run keeps every cell within 10 % and the cuts within 5
    // points of the paper's.
    assert_eq!(agreement.within_30_percent, 56, "{report}");
    assert!(agreement.worst_ratio_deviation < 0.10, "{report}");
    assert!(agreement.worst_cut_points < 5.0, "{report}");
    std::fs::remove_dir_all(temp("ff")).ok();
}

fn calibration(golden: &str, sets: &[&str]) -> Vec<sim_lab::experiment::CalibrationRow> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/calibration.rhai"
    );
    let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    // Three of Table 3's frequencies, each with its paper amplitude and the script's record rule.
    sets.push(
        r#"points=[{"motion.frequency_hz":1.0,"motion.amplitude_mm":50.0,"motion.cycles":4.0,"motion.discard_cycles":1.0},
                  {"motion.frequency_hz":2.5,"motion.amplitude_mm":10.0,"motion.cycles":5.0,"motion.discard_cycles":3.0},
                  {"motion.frequency_hz":5.0,"motion.amplitude_mm":1.0,"motion.cycles":10.0,"motion.discard_cycles":5.0}]"#
            .replace(char::is_whitespace, ""),
    );
    let exp = Experiment::load(std::path::Path::new(path), &sets).expect("loads");
    assert_eq!(exp.points.len(), 9);
    let out = temp(&format!("cal{}", sets.len() * 7 + sets[0].len()));
    let (r, _) = run(&exp, &out, None, false, 2);
    std::fs::remove_dir_all(&out).ok();
    assert_golden(golden, &r);
    let rows = sim_lab::experiment::calibration_rows(&r, &exp.points);
    assert_eq!(
        rows.len(),
        9,
        "{:?}",
        r.points.iter().map(|p| &p.error).collect::<Vec<_>>()
    );
    rows
}

/// Noise off, ISO 16063-11 method 3 recovers every axis's sensitivity within 0.01 % of the
/// configured sensor's true response (magnitude, and phase to 1e-4 rad), and the cross-axis terms
/// of the 3x3 matrix within 0.01 % of full scale (1e-5 V/(m/s^2) on a 0.1 V/(m/s^2) sensor), for a
/// sensor given on the command line with a 200 Hz bandwidth (35 mrad of lag at 5 Hz) and cross-axis
/// terms of both signs. This failed at 1.9 mrad of phase while the accelerometer saw rapier's
/// velocity-difference acceleration instead of the positions' (sim_plant::rig::sensed_kinematics).
#[test]
fn calibration_without_noise_recovers_the_configured_sensor() {
    let sensor = r#"instruments={"accelerometer":{"cutoff_hz":200.0,"sensitivity_mv_per_m_s2":[[100.0,1.0,-0.5],[0.2,95.0,0.0],[0.0,0.8,110.0]]}}"#;
    for r in calibration("experiment_calibration_noise_off", &["noise=false", sensor]) {
        let rel = r.sensitivity_v_per_m_s2 / r.true_sensitivity_v_per_m_s2 - 1.0;
        let dphase = r.phase_rad - r.true_phase_rad;
        assert!(rel.abs() < 1e-4, "{} {} Hz: {rel:e}", r.axis, r.freq_hz);
        assert!(
            dphase.abs() < 1e-4,
            "{} {} Hz: phase off by {dphase:e} rad",
            r.axis,
            r.freq_hz
        );
        for (c, (m, t, _)) in r.column.iter().enumerate() {
            assert!(
                (m - t).norm() < 1e-5,
                "{} {} Hz channel {c}: {m} vs {t}",
                r.axis,
                r.freq_hz
            );
        }
    }
}

/// With the default noise, the hidden truth is recovered within the budget's uncertainty: every
/// true value within 3 u (k = 3) and at least 7 of the 9 within U (k = 2), for the sensitivity and
/// its phase; each cross-axis term within its (type A) U. The budget's U is an honest 95 %
/// interval (on the ideal rig it holds only the noise near f), so at k = 2 one of nine points
/// falls outside by chance one time in three; k = 3 fails by chance 2.4 % of the time. (Before
/// the budget, U came from the fits' residuals and was ten times larger.)
#[test]
fn calibration_with_noise_brackets_every_true_value() {
    let rows = calibration("experiment_calibration", &[]);
    let (mut within_u, mut within_phase_u) = (0, 0);
    for r in &rows {
        let at = format!("{} {} Hz", r.axis, r.freq_hz);
        let err = (r.sensitivity_v_per_m_s2 - r.true_sensitivity_v_per_m_s2).abs();
        let perr = (r.phase_rad - r.true_phase_rad).abs();
        assert!(
            err <= 1.5 * r.expanded_uncertainty_v_per_m_s2,
            "{at}: beyond 3 u: {r:?}"
        );
        assert!(
            perr <= 1.5 * r.phase_expanded_uncertainty_rad,
            "{at}: phase beyond 3 u: {r:?}"
        );
        within_u += usize::from(err <= r.expanded_uncertainty_v_per_m_s2);
        within_phase_u += usize::from(perr <= r.phase_expanded_uncertainty_rad);
        for (m, t, u) in r.column {
            assert!(
                (m.re - t.re).abs() <= u && (m.im - t.im).abs() <= u,
                "{at}: {m} vs {t} +- {u}"
            );
        }
    }
    assert!(
        within_u >= 7 && within_phase_u >= 7,
        "{within_u} and {within_phase_u} of 9 within U"
    );
}

/// Every shipped experiment checks and runs, shortened to a few points: the transverse and
/// distortion figures at their hardest point (5 Hz, 1 mm), every controller at 10 Hz with the rated
/// 5 kg, and the feedforward with its model 20 % light.
#[test]
fn every_shipped_experiment_runs_shortened() {
    let one = |f: f64, a: f64, cycles: f64| {
        format!(
            r#"points=[{{"motion.frequency_hz":{f},"motion.amplitude_mm":{a},"motion.cycles":{cycles},"motion.discard_cycles":1.0}}]"#
        )
    };
    let cases: [(&str, Vec<String>, usize); 5] = [
        (
            "transverse",
            vec![one(5.0, 1.0, 4.0), "sweep.motion.axis=[\"y\"]".into()],
            1,
        ),
        (
            "distortion",
            vec![one(5.0, 1.0, 4.0), "sweep.motion.axis=[\"x\"]".into()],
            2,
        ),
        (
            "controllers",
            vec![one(10.0, 0.5, 4.0), "sweep.payload_kg=[5.0]".into()],
            5,
        ),
        (
            "robustness",
            vec![
                "sweep.params.model_mass_error=[-0.2]".into(),
                "motion.cycles=1".into(),
            ],
            3,
        ),
        (
            "ablation",
            vec![
                r#"points=[{"rig_off":[]},{"rig_only":[]},{"rig_off":["feedforward_path"]},{"rig_only":["moving_mass"]}]"#.into(),
            ],
            8,
        ),
    ];
    for (name, sets, points) in cases {
        let path = format!(
            "{}/../../experiments/{name}.rhai",
            env!("CARGO_MANIFEST_DIR")
        );
        let exp = Experiment::load(std::path::Path::new(&path), &sets).expect("loads");
        assert_eq!(exp.points.len(), points, "{name}");
        let out = temp(name);
        let (r, _) = run(&exp, &out, None, false, 2);
        std::fs::remove_dir_all(&out).ok();
        assert_golden(&format!("experiment_{name}"), &r);
        if name == "ablation" {
            // The feedforward path is most of the feedforward's remaining error on zhai2024
            // (README: 72 % of it at 60 mm): switched off, that error falls below half.
            let text = sim_lab::experiment::table::text(&sim_lab::experiment::ablation_report(&r));
            let mean = |controller: &str, key: &str, v: Value| {
                r.points
                    .iter()
                    .find(|p| p.values["controller"] == controller && p.values.get(key) == Some(&v))
                    .map(|p| p.metrics["rms_error_mean_m"])
                    .expect("point")
            };
            let ff = "PMAC + FF (paper)";
            let all = mean(ff, "rig_off", json!([]));
            let without = mean(ff, "rig_off", json!(["feedforward_path"]));
            assert!(without < 0.5 * all, "{text}");
            assert!(text.contains("the servo's own part"), "{text}");
        }
        for p in &r.points {
            assert_eq!(
                p.status,
                sim_lab::RunStatus::Completed,
                "{name} point {}: {:?}",
                p.index,
                p.error
            );
            assert!(
                p.metrics.contains_key("transverse_ratio")
                    && p.metrics.contains_key("harmonic_distortion_ratio")
            );
            // Below the paper's 2 %, except the paper-mode feedforward at 5 Hz and above: its force,
            // interpolated linearly between 50 ms segments (4 per period at 5 Hz), carries
            // harmonics of its own (1.3-2.0 % at 5 Hz, 2.1-2.8 % at 10 Hz; README).
            let label = p.values["controller"].as_str().unwrap_or_default();
            if !label.contains("paper") {
                assert!(
                    p.metrics["harmonic_distortion_ratio"] < 0.02,
                    "{name} {label}: {:?}",
                    p.metrics
                );
            }
        }
    }
}

/// A `--set` of a key the sweep, the points or a controller's own `set` replace would be lost at
/// every point: it is refused with who replaces it and how to set it there instead.
#[test]
fn a_set_that_the_sweep_or_a_controller_would_override_is_refused() {
    let refused = |decl: Value, set: &str, expect: &[&str]| {
        let e = Experiment::from_declaration("small", decl, &[set.to_string()])
            .err()
            .unwrap_or_else(|| panic!("{set}: accepted"))
            .to_string();
        for x in expect {
            assert!(e.contains(x), "`{x}` not in: {e}");
        }
    };
    refused(
        small(),
        "motion.amplitude_mm=3",
        &[
            "motion.amplitude_mm",
            "sweep",
            "[5.0,10.0]",
            "sweep.motion.amplitude_mm=[...]",
        ],
    );
    let mut points = small();
    points["sweep"] = json!({});
    points["points"] = json!([{ "hold_s": 0.1 }, { "hold_s": 0.3 }]);
    refused(points, "hold_s=1", &["hold_s", "point 0", "points=[...]"]);
    let mut own = small();
    own["controllers"][1]["set"] = json!({ "hold_s": 0.3 });
    refused(
        own.clone(),
        "hold_s=1",
        &["controller `FF`", "controllers.FF.set.hold_s"],
    );
    // What the refusals suggest works.
    let e = Experiment::from_declaration("small", own, &["controllers.FF.set.hold_s=0.5".into()])
        .expect("a controller's own set is settable");
    assert_eq!(e.declaration["controllers"][1]["set"]["hold_s"], json!(0.5));
    assert!(
        Experiment::from_declaration("small", small(), &["sweep.motion.amplitude_mm=[3]".into()])
            .is_ok()
    );
    // A key nothing replaces is set as before.
    assert!(Experiment::from_declaration("small", small(), &["hold_s=0.1".into()]).is_ok());
}

/// The name is a folder under out/, and labels name the points: a name that leaves out/ (or is
/// empty) and two controllers with one label are refused.
#[test]
fn a_name_that_leaves_the_output_folder_and_duplicate_labels_are_refused() {
    for name in ["", "..", "../escape", "a/b", "/tmp/x"] {
        let mut d = small();
        d["name"] = json!(name);
        let e = Experiment::from_declaration("small", d, &[])
            .err()
            .unwrap_or_else(|| panic!("{name:?}: accepted"))
            .to_string();
        assert!(e.contains("name") && e.contains("folder name"), "{e}");
    }
    let mut d = small();
    d["controllers"][1]["label"] = json!("PID");
    let e = Experiment::from_declaration("small", d, &[])
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("controllers[1].label") && e.contains("controllers[0]"),
        "{e}"
    );
    let mut d = small();
    d["name"] = json!("small-2.v1_x");
    assert!(Experiment::from_declaration("small", d, &[]).is_ok());
}

/// A point refused by the run's checks keeps the check's own error as its source, so a caller
/// can tell what refused it; the message is the point and the check's words.
#[test]
fn a_refused_point_keeps_the_checks_error_as_its_source() {
    let mut decl = small();
    decl["hold_s"] = json!(-1.0);
    let exp = Experiment::from_declaration("small", decl, &[]).expect("valid");
    let checks = exp.check();
    let e = checks[0].as_ref().expect_err("a negative hold");
    assert!(
        e.to_string()
            .ends_with("hold: expected zero or a positive time in s, found -1"),
        "{e}"
    );
    let source = std::error::Error::source(e).expect("a source");
    assert!(
        matches!(
            source.downcast_ref::<sim_lab::LabError>(),
            Some(sim_lab::LabError::Invalid { what: "hold", .. })
        ),
        "{source:?}"
    );
}

/// A point whose declaration the runner itself refuses keeps a typed error too: an override
/// table that does not fit its fields keeps serde's error, with the field's path.
#[test]
fn a_point_s_own_declaration_errors_are_typed_with_their_source() {
    use sim_lab::experiment::DeclError;
    let source_of = |decl: Value| {
        let exp = Experiment::from_declaration("small", decl, &[]).expect("valid");
        let e = exp.check().swap_remove(0).expect_err("refused");
        let text = e.to_string();
        let source = std::error::Error::source(&e).expect("a source");
        (
            text,
            format!("{source:?}"),
            source.downcast_ref::<DeclError>().map(|d| d.to_string()),
        )
    };
    let mut decl = small();
    decl["drive"] = json!({ "current_peak_a": "a lot" });
    let (text, debug, typed) = source_of(decl);
    assert!(
        text.contains("drive.current_peak_a: invalid type"),
        "{text}"
    );
    assert!(debug.starts_with("Overrides"), "{debug}");
    assert!(typed.is_some(), "{debug}");
    let mut decl = small();
    decl["max_ticks"] = json!(0.5);
    let (text, debug, _) = source_of(decl);
    assert!(
        text.ends_with("max_ticks: expected a whole number of ticks from 1 to 1e15, found 0.5"),
        "{text}"
    );
    assert!(debug.starts_with("MaxTicks"), "{debug}");
    let mut decl = small();
    decl["motion"]["cycles"] = json!(0.0);
    let (text, _, _) = source_of(decl);
    assert!(
        text.contains("found frequency_hz = 1, cycles = 0"),
        "{text}"
    );
}

/// The metrics the shipped experiments keep are the metric type's, both ways: every name in
/// their golden results parses as a [`sim_lab::experiment::Metric`], and every metric is kept by
/// some shipped experiment (a metric no run writes, or a name written outside the type, fails).
#[test]
fn the_shipped_results_keep_exactly_the_metric_names_the_type_has() {
    use sim_lab::experiment::Metric;
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let mut kept = std::collections::BTreeSet::new();
    for entry in std::fs::read_dir(&dir).expect("the goldens") {
        let path = entry.expect("an entry").path();
        let name = path.file_name().map(|n| n.to_string_lossy().to_string());
        if !name.is_some_and(|n| n.starts_with("experiment_")) {
            continue;
        }
        let r: Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
        for p in r["points"].as_array().expect("points") {
            for k in p["metrics"].as_object().expect("metrics").keys() {
                let m: Metric = k
                    .parse()
                    .unwrap_or_else(|e| panic!("{}: {k}: {e}", path.display()));
                assert_eq!(m.key(), *k);
                kept.insert(k.clone());
            }
        }
    }
    let all: std::collections::BTreeSet<String> =
        Metric::all().into_iter().map(Metric::key).collect();
    assert_eq!(kept, all);
}

/// A calibration point's amplitude in the certificate is the one it ran at: swept or not. The
/// points here sweep axis and frequency only, at the experiment's 7 mm; the rows read 7 mm
/// (they read NaN when the amplitude was taken from the swept values alone), and NaN only for
/// results whose declaration is not at hand.
#[test]
fn a_calibration_row_s_amplitude_is_the_declared_one_when_not_swept() {
    use sim_lab::experiment::{Metric, PointResult, calibration_rows, expand};
    let decl = json!({
        "name": "cal",
        "motion": { "axis": "x", "amplitude_mm": 7.0, "frequency_hz": 1.0, "cycles": 4.0 },
        "controllers": [ { "label": "PID", "script": "native:pid" } ],
        "sweep": { "motion.axis": ["x", "y"], "motion.frequency_hz": [1.0, 2.0] }
    });
    let points = expand(&decl).expect("points");
    assert_eq!(points.len(), 4);
    let metrics: std::collections::BTreeMap<String, f64> =
        Metric::all().into_iter().map(|m| (m.key(), 1e-3)).collect();
    let results = Results {
        schema_version: sim_lab::experiment::RESULTS_SCHEMA_VERSION,
        experiment: "cal".into(),
        title: String::new(),
        source: "cal.rhai".into(),
        sim_version: "0".into(),
        declaration_hash: "h".into(),
        points_total: points.len(),
        shard: None,
        points: points
            .iter()
            .map(|p| PointResult {
                index: p.index,
                values: p.values.clone(),
                status: sim_lab::RunStatus::Completed,
                error: None,
                window_s: [0.0, 1.0],
                sliders: Vec::new(),
                metrics: metrics.clone(),
            })
            .collect(),
    };
    let rows = calibration_rows(&results, &points);
    assert_eq!(rows.len(), 4);
    assert!(rows.iter().all(|r| r.amplitude_mm == 7.0), "{rows:?}");
    let without = calibration_rows(&results, &[]);
    assert!(without.iter().all(|r| r.amplitude_mm.is_nan()));
}
