//! The shipped controllers on the simulated rig: each follows the paper's motion, feedforward beats
//! PID, the Rhai scripts agree with their native twins, and every kind of script failure is reported
//! with its place and time while the plant is left safe.

mod common;

use common::assert_golden;
use nalgebra::Vector6;
use sim_control::run::Phase;
use sim_control::{Controller, Observation, Plan};
use sim_lab::{ControllerChoice, RunRecord, RunSpec, run_motion};
use sim_model::{Axis, Motion, Platform};
use sim_plant::{PlantKind, RigConfig};
use std::sync::Arc;

fn platform() -> Platform {
    Platform::default_platform().expect("the built-in platform is valid")
}

/// z = A cos(pi t) about home, the paper's tracking motion.
fn paper_spec(controller: &str, amplitude_m: f64, duration_s: f64, set: &[&str]) -> RunSpec {
    let p = platform();
    let motion = Motion::sine(p.home(), Axis::Z, amplitude_m, 0.5, 0.0);
    let rig = RigConfig::default_for(&p).expect("rig");
    RunSpec {
        motion_label: format!("z {} mm 0.5 Hz", amplitude_m * 1e3),
        platform: p.into(),
        motion,
        duration_s,
        hold_s: 1.0,
        discard_s: 0.0,
        controller: ControllerChoice::parse(controller).expect("controller"),
        overrides: set
            .iter()
            .map(|s| sim_control::Override::parse(s).expect("name=value"))
            .collect(),
        trajectory: Default::default(),
        rig,
        backend: sim_lab::BackendChoice::Sim,
        max_ticks: sim_lab::run::MAX_TICKS,
    }
}

fn run(spec: &RunSpec) -> RunRecord {
    let r = run_motion(spec).expect("the run starts");
    assert_eq!(
        r.summary.status,
        sim_lab::RunStatus::Completed,
        "{:?}",
        r.summary.error
    );
    r
}

fn peaks(r: &RunRecord) -> Vec<f64> {
    r.summary.sliders.iter().map(|s| s.peak_error_m).collect()
}

fn rmss(r: &RunRecord) -> Vec<f64> {
    r.summary.sliders.iter().map(|s| s.rms_error_m).collect()
}

/// PID alone holds the home pose against gravity: after 1 s the integral carries the load (the
/// feedback equals the static forces, 9.463 N per slider, to the DAC's 3.3 mN and the encoder
/// count), and the platform sits at home to within a few encoder counts (0.1 um each).
#[test]
fn pid_holds_home_under_gravity() {
    let spec = paper_spec("pid", 0.0, 1.0, &[]);
    let r = run(&spec);
    let last = r.samples.last().expect("samples");
    let statics =
        sim_model::dynamics::static_forces(&spec.platform, &spec.platform.home()).expect("statics");
    assert!(
        (last.feedback_n - statics).amax() < 0.05,
        "feedback {} vs statics {}",
        last.feedback_n,
        statics
    );
    assert!(last.error_m.amax() <= 0.3e-6, "error {} m", last.error_m);
    for s in &r.summary.sliders {
        assert!(
            s.peak_error_m < 1e-6,
            "slider {} peak {} m",
            s.slider,
            s.peak_error_m
        );
    }
}

/// Every shipped controller follows z = 10 mm cos(pi t) for 4 s without a failure, and stays within
/// 20 um of the reference on every slider (the paper's baseline reached 1 mm; our loops are stiffer
/// and the plant has no friction or cable forces, see scripts/README.md).
#[test]
fn every_shipped_controller_follows_the_paper_motion() {
    for c in ["pid", "feedforward", "fuzzy_smc", "computed_torque"] {
        let r = run(&paper_spec(c, 0.01, 4.0, &[]));
        for s in &r.summary.sliders {
            assert!(
                s.peak_error_m < 20e-6 && s.current_limit_ticks == 0,
                "{c}: slider {} peak {} m, {} limited ticks",
                s.slider,
                s.peak_error_m,
                s.current_limit_ticks
            );
        }
    }
}

/// The paper's result in kind: torque feedforward lowers peak and RMS following error of every
/// slider against PID alone, and the full-rate feedforward with an exact model lowers it further.
/// 60 mm: the largest of the paper's amplitudes, where the inertial forces matter most.
#[test]
fn feedforward_lowers_the_following_error() {
    let pid = run(&paper_spec("pid", 0.06, 4.0, &[]));
    let paper = run(&paper_spec("feedforward", 0.06, 4.0, &[]));
    let full = run(&paper_spec("feedforward", 0.06, 4.0, &["mode=full_rate"]));
    for i in 0..6 {
        let (p, f, g) = (peaks(&pid)[i], peaks(&paper)[i], peaks(&full)[i]);
        let (rp, rf, rg) = (rmss(&pid)[i], rmss(&paper)[i], rmss(&full)[i]);
        assert!(
            f < p && g < f,
            "slider {}: peak {p:e} > {f:e} > {g:e} m?",
            i + 1
        );
        assert!(
            rf < rp && rg < rf,
            "slider {}: RMS {rp:e} > {rf:e} > {rg:e} m?",
            i + 1
        );
    }
}

/// Chattering: RMS of the tick-to-tick change of the feedback force over the motion (N). Plain sign
/// switching flips +-K every tick near s = 0; the fuzzy gain with its boundary layer does not.
fn chattering_n(r: &RunRecord) -> f64 {
    let f: Vec<Vector6<f64>> = r
        .samples
        .iter()
        .filter(|s| s.phase == Phase::Control && s.time_s >= 1.0)
        .map(|s| s.feedback_n)
        .collect();
    let sum: f64 = f.windows(2).map(|w| (w[1] - w[0]).norm_squared()).sum();
    (sum / (6.0 * (f.len() - 1) as f64)).sqrt()
}

#[test]
fn fuzzy_smc_chatters_less_than_sign_switching() {
    let fuzzy = run(&paper_spec("fuzzy_smc", 0.01, 2.0, &[]));
    let sign = run(&paper_spec("fuzzy_smc", 0.01, 2.0, &["switching=sign"]));
    let (cf, cs) = (chattering_n(&fuzzy), chattering_n(&sign));
    eprintln!("chattering: fuzzy {cf:.4} N, sign {cs:.4} N per tick (RMS)");
    // Sign switching at K = 50 N moves the force by tens of newtons per tick; the boundary layer
    // turns that into a smooth law. A factor 10 is far inside the measured gap.
    assert!(cf * 10.0 < cs, "fuzzy {cf} N vs sign {cs} N");
}

/// Observations from a closed-loop run, to feed twin controllers the same inputs.
fn observations(controller: &str, set: &[&str]) -> (Arc<Plan>, Vec<Observation>) {
    let mut spec = paper_spec(controller, 0.04, 1.0, set);
    spec.hold_s = 0.2;
    spec.rig.plant = PlantKind::Reduced;
    observations_of(&spec)
}

/// Observations from a closed-loop run of `spec`, the drive chain's limits its rig's.
fn observations_of(spec: &RunSpec) -> (Arc<Plan>, Vec<Observation>) {
    let (force_limit_n, force_step_n) = spec.rig.drive.chain_limits();
    let chain = sim_control::ChainLimits {
        force_limit_n,
        force_step_n,
    };
    observations_on(spec, chain)
}

/// Observations from a closed-loop run of `spec`, as a chain of `chain`'s limits reports them.
fn observations_on(
    spec: &RunSpec,
    chain: sim_control::ChainLimits,
) -> (Arc<Plan>, Vec<Observation>) {
    let record = run(spec);
    let plan = Arc::new(spec.plan());
    // Rebuild each observation from the record; the previous command is the one recorded before.
    let mut obs = Vec::new();
    let mut prev = sim_control::Command::default();
    for s in &record.samples {
        let reference = plan.at(s.time_s).expect("reference");
        obs.push(Observation {
            time_s: s.time_s,
            dt_s: 0.4e-3,
            chain,
            q_m: s.q_m,
            q_dot_m_per_s: s.q_dot_m_per_s,
            reference,
            previous: prev,
        });
        prev = sim_control::Command {
            feedback_n: s.feedback_n,
            feedforward_n: s.feedforward_n,
        };
    }
    (plan, obs)
}

/// The scripts and their native twins give the same commands on the same inputs, to 1e-9 N:
/// the same arithmetic in another order differs by rounding only (~1e-13 N on 100 N).
/// Returns the largest |feedback| seen (N).
fn assert_twins(script: &str, native: &str, set: &[&str]) -> f64 {
    let (plan, obs) = observations(native, set);
    assert_twins_on(script, native, set, &plan, &obs)
}

fn assert_twins_on(
    script: &str,
    native: &str,
    set: &[&str],
    plan: &Arc<Plan>,
    obs: &[Observation],
) -> f64 {
    let build = |name: &str| -> Box<dyn Controller + Send> {
        let choice = ControllerChoice::parse(name).expect("controller");
        let mut params = choice.defaults().expect("defaults");
        params
            .apply(&set.iter().map(|s| s.to_string()).collect::<Vec<_>>())
            .expect("overrides");
        choice.build(&params, plan, 0.4e-3).expect("build")
    };
    let (mut a, mut b) = (build(script), build(native));
    let (mut worst, mut largest): (f64, f64) = (0.0, 0.0);
    for o in obs {
        let (ca, cb) = (a.step(o).expect("script"), b.step(o).expect("native"));

        largest = largest.max(cb.feedback_n.amax());
        worst = worst
            .max((ca.feedback_n - cb.feedback_n).amax())
            .max((ca.feedforward_n - cb.feedforward_n).amax());
    }
    assert!(worst < 1e-9, "{script} vs {native} {set:?}: {worst:e} N");
    assert!(obs.len() > 2000, "{} observations", obs.len());
    eprintln!(
        "{script} vs {native} {set:?}: {worst:e} N over {} ticks",
        obs.len()
    );
    largest
}

#[test]
fn pid_script_and_native_twin_agree() {
    assert_twins("pid", "native:pid", &[]);
    // The filter and anti-windup branches: a filtered velocity, and a chain whose force limit
    // (9.6 N) the gravity load and the motion cross.
    let set = ["velocity_filter_hz=200", "integral_limit_n=12"];
    let mut spec = paper_spec("native:pid", 0.04, 1.0, &set);
    spec.hold_s = 0.2;
    spec.rig.plant = PlantKind::Reduced;
    let chain = sim_control::ChainLimits {
        force_limit_n: 9.6,
        force_step_n: 9.6 / 32768.0,
    };
    let (plan, obs) = observations_on(&spec, chain);
    let largest = assert_twins_on("pid", "native:pid", &set, &plan, &obs);
    assert!(
        largest > 9.6,
        "the anti-windup branch was not reached: {largest} N"
    );
}

#[test]
fn feedforward_script_and_native_twin_agree() {
    assert_twins("feedforward", "native:feedforward", &[]);
    assert_twins(
        "feedforward",
        "native:feedforward",
        &[
            "mode=full_rate",
            "model_mass_error=0.1",
            "model_payload_error=-0.3",
        ],
    );
    assert_twins(
        "feedforward",
        "native:feedforward",
        &["delay_samples=7", "segment_s=0.03"],
    );
}

/// A script that turns NaN mid-run stops the run with the slider and the time; the commands are
/// ramped from the last good one to zero over 20 ms, and every tick up to then is kept.
#[test]
fn a_failing_script_stops_the_run_safely_and_keeps_the_record() {
    let dir = std::env::temp_dir().join(format!("sim-lab-fail-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("bad.rhai");
    let pid = sim_script::BUILTIN_SCRIPTS[0].1;
    // pid.rhai, but slider 2's force turns NaN from t = 1.3 s (tick 3250; 1.2998 absorbs the rounding of k dt).
    let bad = pid.replace(
        "    command(force, zeros())",
        "    if obs.time_s >= 1.2998 { force[1] = 0.0 / 0.0; }\n    command(force, zeros())",
    );
    assert_ne!(bad, pid, "the edit applies");
    std::fs::write(&path, bad).expect("write script");
    let mut spec = paper_spec("pid", 0.01, 1.0, &[]);
    spec.controller = ControllerChoice::parse(path.to_str().expect("utf-8")).expect("compiles");
    let r = run_motion(&spec).expect("the run starts");
    assert_eq!(r.summary.status, sim_lab::RunStatus::Failed);
    let error = r.summary.error.clone().expect("an error");
    assert!(
        error.contains("slider 2") && error.contains("t = 1.3000 s"),
        "{error}"
    );
    let control: Vec<_> = r
        .samples
        .iter()
        .filter(|s| s.phase == Phase::Control)
        .collect();
    let ramp: Vec<_> = r
        .samples
        .iter()
        .filter(|s| s.phase == Phase::RampDown)
        .collect();
    assert_eq!(control.len(), 3250, "ticks up to 1.3 s are kept");
    assert_eq!(ramp.len(), 50, "20 ms of ramp at 0.4 ms");
    let start = control.last().expect("ticks").feedback_n;
    for (k, s) in ramp.iter().enumerate() {
        let expected = start * (1.0 - (k + 1) as f64 / 50.0);
        assert!((s.feedback_n - expected).amax() < 1e-12, "ramp tick {k}");
    }
    assert_eq!(ramp.last().expect("ramp").feedback_n, Vector6::zeros());
    // The record is written with the failure in it.
    r.write(&dir).expect("write");
    let summary = std::fs::read_to_string(dir.join("summary.json")).expect("summary");
    assert!(summary.contains("\"status\": \"failed\""), "{summary}");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 1 + 3250 + 50);
    assert!(csv.lines().last().expect("rows").contains(",ramp_down,"));
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn fuzzy_smc_and_computed_torque_scripts_and_native_twins_agree() {
    assert_twins("fuzzy_smc", "native:fuzzy_smc", &[]);
    assert_twins(
        "fuzzy_smc",
        "native:fuzzy_smc",
        &["switching=sign", "model_mass_error=0.1"],
    );
    assert_twins("computed_torque", "native:computed_torque", &[]);
    assert_twins(
        "computed_torque",
        "native:computed_torque",
        &["model_mass_error=-0.2", "kp_per_s2=1e4"],
    );
}

/// The summary of a short run of every shipped controller on both plants, and of two of them through
/// the drive adapter over the emulated drives, against its golden snapshot: z = 10 mm cos(pi t) after
/// a 0.2 s hold, 1 s of motion.
#[test]
fn shipped_controllers_match_their_golden_summaries() {
    for c in ["pid", "feedforward", "fuzzy_smc", "computed_torque"] {
        for plant in [PlantKind::Rapier, PlantKind::Reduced] {
            let mut spec = paper_spec(c, 0.01, 1.0, &[]);
            spec.hold_s = 0.2;
            spec.rig.plant = plant;
            assert_golden(&format!("run_{c}_{}", plant.name()), &run(&spec).summary);
        }
    }
    for c in ["pid", "feedforward"] {
        let mut spec = paper_spec(c, 0.01, 1.0, &[]);
        spec.hold_s = 0.2;
        spec.rig.settings = sim_lab::run::servo_settings(0.5e-3).expect("a 0.5 ms period");
        spec.backend = sim_lab::BackendChoice::EmulatedDrives;
        assert_golden(&format!("run_{c}_emulated"), &run(&spec).summary);
    }
}

/// The PMAC servo script and its native twin agree: on the ideal rig with the exact motion, and on
/// the paper's machine as built with the SPLINE1 reference, the paper's feedforward, the integrator
/// and the deadband in use.
#[test]
fn pmac_script_and_native_twin_agree() {
    assert_twins(
        "pmac",
        "native:pmac",
        &["ix30=1650", "ix31=9700", "ix32=9572"],
    );
    let set = [
        "ix30=1650",
        "ix31=9700",
        "ix32=9572",
        "ix33=3e5",
        "ix34=0",
        "ix63=500",
        "ix64=-8",
        "ix65=48",
        "ix68=30",
        "feedforward=paper",
    ];
    let mut spec = paper_spec("native:pmac", 0.04, 1.0, &set);
    spec.hold_s = 0.2;
    spec.rig.plant = PlantKind::Reduced;
    spec.rig.machine = Arc::new(sim_plant::MachineAsBuilt::load("zhai2024").expect("rig"));
    spec.trajectory = sim_control::plan::Trajectory::Spline1 { segment_s: 0.05 };
    let (plan, obs) = observations_of(&spec);
    let largest = assert_twins_on("pmac", "native:pmac", &set, &plan, &obs);
    assert!(largest > 5.0, "the servo did work: {largest} N");
}

/// A SPLINE1 segment time that is not a positive time is refused before anything runs, by the
/// one check every run passes (`sim run --segment`, an experiment's `segment_ms`, the viewer).
#[test]
fn a_spline1_segment_that_is_not_a_positive_time_is_refused_before_the_run() {
    for segment_s in [0.0, -0.05, f64::NAN, f64::INFINITY] {
        let mut spec = paper_spec("pid", 0.01, 0.5, &[]);
        spec.trajectory = sim_control::plan::Trajectory::Spline1 { segment_s };
        let e = run_motion(&spec).expect_err("refused");
        let text = e.to_string();
        assert!(
            text.starts_with("the SPLINE1 segment time")
                && text.contains("expected a positive time")
                && text.contains(&format!("found {segment_s} s")),
            "{text}"
        );
    }
}
