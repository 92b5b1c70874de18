//! The viewer without a window: frames of its UI run in a bare egui context, the live run advances
//! and takes parameter changes while running, a results file is browsed, and a screenshot is
//! rendered offscreen (`SIM_UPDATE_SCREENSHOT=1` writes it to docs/viewer.png for the README).

use sim_control::Param;
use sim_model::Platform;
use sim_view::{Page, Status, Viewer};

fn frame(ctx: &egui::Context, v: &mut Viewer) {
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1280.0, 800.0),
        )),
        ..Default::default()
    };
    let out = ctx.run_ui(input, |ui| v.ui(ui));
    out.drop_without_applying_deltas();
}

fn viewer() -> Viewer {
    Viewer::new(
        Platform::default_platform().expect("built-in platform"),
        None,
    )
}

fn run_for(v: &mut Viewer, sim_s: f64) {
    let live = v.live.as_mut().expect("running");
    let until = live.time_s() + sim_s;
    while live.time_s() < until - 1e-9 && live.status == Status::Running {
        live.advance(until - live.time_s(), std::time::Duration::from_secs(60));
    }
}

fn worst_error_um(v: &Viewer, last_s: f64) -> f64 {
    let live = v.live.as_ref().expect("running");
    let now = live.time_s();
    live.history
        .iter()
        .filter(|s| s.time_s >= now - last_s)
        .map(|s| s.error_m.amax() * 1e6)
        .fold(0.0, f64::max)
}

#[test]
fn frames_run_before_and_during_a_run_and_the_platform_follows() {
    let ctx = egui::Context::default();
    let mut v = viewer();
    frame(&ctx, &mut v);
    v.start();
    assert!(v.message.is_none(), "{:?}", v.message);
    run_for(&mut v, 1.5);
    frame(&ctx, &mut v);
    frame(&ctx, &mut v);
    let live = v.live.as_ref().expect("running");
    assert_eq!(live.status, Status::Running);
    assert!((live.time_s() - 1.5).abs() < 1e-6, "t = {}", live.time_s());
    // 500 kept samples per second of the last 4 s.
    assert!(
        (740..=760).contains(&live.history.len()),
        "{}",
        live.history.len()
    );
    // Feedforward on z 10 mm 0.5 Hz: a few micrometres at most (sim run gives 0.6 um peak).
    let e = worst_error_um(&v, 1.0);
    assert!(e.is_finite() && e < 5.0, "worst error {e} um");
    // The platform moved along z: the pose's z differs from home by up to 10 mm.
    let dz = live
        .history
        .iter()
        .map(|s| (s.pose[2] - live.platform.home()[2]).abs())
        .fold(0.0, f64::max);
    assert!(dz > 1e-3 && dz < 10.5e-3, "z moved {dz} m");
    // The accelerometer's plot takes off its mean over the plot: gravity on z (about 1 V at
    // 0.1 V/(m/s^2)), which would otherwise fill the autoscaled axis. What is left after the
    // servo's start is the vibration: A w^2 = 10 mm x pi^2 = 0.099 m/s^2, about 10 mV, with the
    // servo's own noise.
    let mean = sim_view::app::accelerometer_mean_v(live);
    assert!(
        (0.9..1.1).contains(&mean[2]),
        "z reads {} V on average",
        mean[2]
    );
    let change_mv = live
        .history
        .iter()
        .filter(|s| s.time_s > 0.1)
        .map(|s| (s.accelerometer_v[2] - mean[2]).abs() * 1e3)
        .fold(0.0, f64::max);
    assert!(
        (3.0..40.0).contains(&change_mv),
        "the vibration seen: {change_mv} mV"
    );
}

#[test]
fn a_gain_changed_while_running_takes_effect_at_once_with_the_state_kept() {
    // Two identical runs (the same seed: bit for bit the same until the change); one gets its
    // integral limit cut to 5 N, below the 9.5 N each slider needs to hold the platform, at
    // t = 1 s: its integrator can no longer carry the weight, and kp must (4.5 N / 2.27e5 N/m,
    // about 20 um). Over the same later window it must follow clearly worse, and its time goes
    // on (no restart). (A softer kp shows little here: at 10 mm and 0.5 Hz the PID's velocity and
    // acceleration feedforward terms carry the motion.)
    let mut same = viewer();
    same.setup.controller = "pid".into();
    same.start();
    let mut soft = viewer();
    soft.setup.controller = "pid".into();
    soft.start();
    run_for(&mut same, 1.0);
    run_for(&mut soft, 1.0);
    let history = |v: &Viewer| v.live.as_ref().map(|l| l.history.clone());
    assert_eq!(history(&same), history(&soft), "identical until the change");
    let live = soft.live.as_mut().expect("running");
    assert!(matches!(
        live.params.0.get("integral_limit_n"),
        Some(Param::Number(_))
    ));
    live.set_param("integral_limit_n", Param::Number(5.0))
        .expect("accepted");
    assert!(
        live.note.is_none(),
        "a script takes parameters live: {:?}",
        live.note
    );
    run_for(&mut same, 1.0);
    run_for(&mut soft, 1.0);
    let t = soft.live.as_ref().map(|l| l.time_s()).unwrap_or_default();
    assert!((t - 2.0).abs() < 1e-6, "t = {t}");
    let (a, b) = (worst_error_um(&same, 0.5), worst_error_um(&soft, 0.5));
    assert!(
        b > 3.0 * a,
        "integral limit 5 N at t = 1 s: {a} um unchanged against {b} um"
    );
    // A wrong kind is refused with the parameter's name.
    let live = soft.live.as_mut().expect("running");
    let err = live
        .set_param("kp_n_per_m", Param::Text("stiff".into()))
        .expect_err("refused")
        .to_string();
    assert!(
        err.contains("kp_n_per_m") && err.contains("number"),
        "{err}"
    );
}

#[test]
fn a_native_law_is_rebuilt_on_a_change_and_says_so() {
    let mut v = viewer();
    v.setup.controller = "native:pid".into();
    v.start();
    run_for(&mut v, 0.2);
    let live = v.live.as_mut().expect("running");
    live.set_param("kp_n_per_m", Param::Number(1e5))
        .expect("accepted");
    let note = live.note.clone().unwrap_or_default();
    assert!(note.contains("built anew"), "{note}");
    run_for(&mut v, 0.2);
    assert_eq!(
        v.live.as_ref().map(|l| l.status.clone()),
        Some(Status::Running)
    );
}

#[test]
fn an_unreachable_motion_is_refused_with_the_reason_and_nothing_runs() {
    let mut v = viewer();
    v.setup.amplitude = 400.0;
    v.setup.axis = sim_model::Axis::X;
    v.start();
    assert!(v.live.is_none());
    let m = v.message.clone().unwrap_or_default();
    assert!(!m.is_empty(), "no message");
}

#[test]
fn a_results_file_is_browsed_and_a_missing_one_is_named() {
    let dir = std::env::temp_dir().join(format!("sim-view-results-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let exp = sim_lab::experiment::Experiment::from_declaration(
        "test",
        serde_json::json!({
            "name": "view_test",
            "hold_s": 0.1,
            "motion": { "axis": "z", "amplitude_mm": 1.0, "frequency_hz": 2.0, "cycles": 1.0, "discard_cycles": 0.0 },
            "controllers": [ { "label": "PID", "script": "native:pid" } ],
            "sweep": { "motion.amplitude_mm": [1.0, 2.0] },
        }),
        &[],
    )
    .expect("declaration");
    let opts = sim_lab::experiment::RunOptions {
        out: dir.clone(),
        shard: None,
        resume: false,
        jobs: Some(1),
        series: false,
    };
    exp.run(&opts, &|_| {}).expect("ran");
    let mut v = Viewer::new(
        Platform::default_platform().expect("platform"),
        Some(&dir.join("results.json")),
    );
    assert_eq!(v.page, Page::Results);
    assert_eq!(
        v.results.as_ref().map(|r| r.points.len()),
        Some(2),
        "{:?}",
        v.message
    );
    v.selected_point = Some(1);
    let ctx = egui::Context::default();
    frame(&ctx, &mut v);
    v.results_path = dir.join("nope.json").display().to_string();
    v.open_results();
    let m = v.message.clone().unwrap_or_default();
    assert!(m.contains("nope.json"), "{m}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn a_platform_file_is_loaded_for_the_next_run_and_a_bad_one_is_named() {
    let mut v = viewer();
    v.platform_path = format!("{}/../../assets/platform.toml", env!("CARGO_MANIFEST_DIR"));
    v.load_platform();
    assert!(
        v.setup.platform.source().ends_with("platform.toml"),
        "{}",
        v.setup.platform.source()
    );
    v.start();
    assert!(v.live.is_some(), "{:?}", v.message);
    v.platform_path = "no/such/platform.toml".into();
    v.load_platform();
    let m = v.message.clone().unwrap_or_default();
    assert!(m.contains("no/such/platform.toml"), "{m}");
}

#[test]
fn a_screenshot_renders_the_running_viewer() {
    let mut v = viewer();
    v.camera.exaggeration = 5.0;
    v.start();
    run_for(&mut v, 2.5);
    let mut off = sim_figures::Offscreen::new().unwrap_or_else(|e| panic!("{e}"));
    let img = sim_view::screenshot(&mut v, &mut off, 1280, 800).expect("rendered");
    assert_eq!((img.width, img.height), (1280, 800));
    let distinct: std::collections::BTreeSet<[u8; 4]> = img
        .rgba
        .chunks(4)
        .map(|p| [p[0], p[1], p[2], p[3]])
        .collect();
    assert!(distinct.len() > 50, "{} colours: blank", distinct.len());
    if std::env::var_os("SIM_UPDATE_SCREENSHOT").is_some() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/viewer.png");
        img.save_png(&path).expect("written");
    }
}

/// The viewer runs on the machine as built: the paper's prototype under the PMAC servo at the
/// manual's default gains stands about 0.8 mm off (its static load of 9.46 N over 12.2 N/mm, with
/// each slider's own force constant); a rig that does not exist is refused with its name.
#[test]
fn the_live_run_takes_a_rig_and_a_missing_one_is_named() {
    let mut v = viewer();
    v.setup.controller = "native:pmac".into();
    v.setup.rig = "zhai2024".into();
    v.start();
    assert!(v.message.is_none(), "{:?}", v.message);
    run_for(&mut v, 0.6);
    let e = worst_error_um(&v, 0.05);
    assert!(e > 600.0 && e < 1100.0, "worst error {e} um");
    let mut v = viewer();
    v.setup.rig = "no_such_rig".into();
    v.start();
    assert!(v.live.is_none());
    let m = v.message.clone().unwrap_or_default();
    assert!(m.contains("no_such_rig") && m.contains("zhai2024"), "{m}");
}

/// The viewer's form goes through the checks of every run (`sim_lab::Prepared`): the one rule
/// for a sinusoid (0 Hz is a hold, a negative or non-finite frequency is refused), the times, and
/// the parameters with their kinds.
#[test]
fn the_form_is_checked_as_every_run_is() {
    let v = viewer();
    let mut hold = v.setup.clone();
    hold.frequency_hz = 0.0;
    sim_view::Live::start(&hold, None).expect("0 Hz holds the platform at +A");
    for (what, f, says) in [
        ("negative", -1.0, "sinusoid 1 (z): frequency"),
        ("NaN", f64::NAN, "sinusoid 1 (z): frequency"),
    ] {
        let mut s = v.setup.clone();
        s.frequency_hz = f;
        let e = sim_view::Live::start(&s, None).err().expect(what);
        assert!(
            matches!(e, sim_view::LiveError::Run(_)),
            "{what}: the run's own check: {e:?}"
        );
        let e = e.to_string();
        assert!(e.contains(says), "{what}: {e}");
    }
    let mut s = v.setup.clone();
    s.hold_s = -1.0;
    let e = sim_view::Live::start(&s, None)
        .err()
        .expect("negative hold")
        .to_string();
    assert!(e.contains("hold"), "{e}");
    // A parameter of the wrong kind, typed from the form, is refused by its name.
    let mut params = sim_lab::ControllerChoice::parse(&v.setup.controller)
        .expect("controller")
        .defaults()
        .expect("defaults");
    let name = params
        .0
        .iter()
        .find(|(_, p)| matches!(p, Param::Number(_)))
        .map(|(k, _)| k.clone())
        .expect("a number parameter");
    params.0.insert(name.clone(), Param::Bool(true));
    let e = sim_view::Live::start(&v.setup, Some(&params))
        .err()
        .expect("a bool for a number")
        .to_string();
    assert!(e.contains(&name) && e.contains("a number"), "{e}");
}
