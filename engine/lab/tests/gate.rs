//! The dry-run gate: the content hash covers exactly the run's controller source, parameters after
//! overrides, motion, platform, limits and servo period; a simulated run that passed opens the gate
//! for that hash only; a missing, failed or unreadable record keeps it shut.

use sim_control::Params;
use sim_lab::gate::{
    GateError, GateInputs, SpecGate, Verdict, check_gate, gate_hash, gate_record, rig_limits,
    write_gate,
};
use sim_lab::{BackendChoice, ControllerChoice, RunSpec, run_motion};
use sim_model::{Axis, Motion, Platform};
use sim_plant::RigConfig;
use std::path::PathBuf;

const PERIOD_S: f64 = 0.5e-3;

fn platform() -> Platform {
    Platform::default_platform().expect("platform")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sim-gate-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn the_hash_changes_with_every_input_and_with_nothing_else() {
    let p = platform();
    let motion = Motion::sine(p.home, Axis::Z, 0.01, 0.5, 0.0);
    let params = Params::from_numbers(&[("kp_n_per_m", 2.0e5), ("ki_n_per_m_s", 1.0)]);
    let limits = rig_limits(&p, PERIOD_S);
    let base = GateInputs {
        controller: "pid",
        controller_source: "fn step(obs, p) { 0 }",
        parameters: &params,
        motion: &motion,
        hold_s: 1.0,
        duration_s: 4.0,
        platform: &p,
        limits: &limits,
        servo_period_s: PERIOD_S,
    };
    let h0 = gate_hash(&base);
    assert_eq!(h0.len(), 16);
    // The same inputs from another folder, cloned: the same hash.
    let mut moved = p.clone();
    moved.source = "/elsewhere/platform.toml".into();
    assert_eq!(
        gate_hash(&GateInputs {
            platform: &moved,
            ..base.clone()
        }),
        h0
    );
    let params2 = Params::from_numbers(&[("kp_n_per_m", 2.0e5), ("ki_n_per_m_s", 1.0 + 1e-12)]);
    let motion2 = Motion::sine(p.home, Axis::Z, 0.0100001, 0.5, 0.0);
    let heavier = p
        .with_payload(sim_model::description::MassProperties::principal(
            1.0,
            nalgebra::Vector3::zeros(),
            nalgebra::Vector3::new(0.01, 0.01, 0.01),
        ))
        .expect("1 kg payload");
    let mut limits2 = limits.clone();
    limits2.speed_m_per_s *= 1.01;
    let variants = [
        GateInputs {
            controller: "feedforward",
            ..base.clone()
        },
        GateInputs {
            controller_source: "fn step(obs, p) { 1 }",
            ..base.clone()
        },
        GateInputs {
            parameters: &params2,
            ..base.clone()
        },
        GateInputs {
            motion: &motion2,
            ..base.clone()
        },
        GateInputs {
            hold_s: 1.5,
            ..base.clone()
        },
        GateInputs {
            duration_s: 4.5,
            ..base.clone()
        },
        GateInputs {
            platform: &heavier,
            ..base.clone()
        },
        GateInputs {
            limits: &limits2,
            ..base.clone()
        },
        GateInputs {
            servo_period_s: 0.25e-3,
            ..base.clone()
        },
    ];
    let mut hashes: Vec<String> = variants.iter().map(gate_hash).collect();
    hashes.push(h0);
    let n = hashes.len();
    hashes.sort();
    hashes.dedup();
    assert_eq!(hashes.len(), n, "every input changes the hash");
}

fn spec() -> RunSpec {
    let p = platform();
    let motion = Motion::sine(p.home, Axis::Z, 0.01, 0.5, 0.0);
    let mut rig = RigConfig::default_for(&p).expect("rig");
    rig.settings = sim_lab::run::servo_settings(PERIOD_S).expect("0.5 ms");
    RunSpec {
        motion_label: "z 10 mm 0.5 Hz".into(),
        platform: p,
        motion,
        duration_s: 1.0,
        hold_s: 0.5,
        discard_s: 0.0,
        controller: ControllerChoice::parse("native:pid").expect("pid"),
        overrides: vec![],
        trajectory: Default::default(),
        rig,
        backend: BackendChoice::EmulatedDrives,
    }
}

/// A simulated run through the emulated drives passes with margins inside every limit; its record
/// opens the gate for its hash; another hash finds no record; a failed record of the same hash
/// (limits tightened below what the run reached) shuts it again; a corrupt record is refused.
#[test]
fn a_passed_simulation_opens_the_gate_and_nothing_else_does() {
    let spec = spec();
    let record = run_motion(&spec).expect("runs");
    assert_eq!(
        record.summary.status, "completed",
        "{:?}",
        record.summary.error
    );
    let gate = SpecGate::of(&spec, "native:pid").expect("gate");
    let inputs = gate.inputs(&spec);
    let passed = gate_record(&inputs, &record);
    assert_eq!(passed.verdict, Verdict::Passed, "{:?}", passed.reason);
    let m = &passed.margins;
    eprintln!("{m:#?}");
    for x in [
        &m.speed_m_per_s,
        &m.force_n,
        &m.following_error_m,
        &m.model_deviation_n,
    ] {
        assert!(x.ratio > 0.0 && x.ratio < 1.0, "{x:?}");
    }
    // 10 mm of stroke about home against soft limits at least 10 mm beyond it.
    assert!(m.stroke_clearance_mm > 0.0, "{}", m.stroke_clearance_mm);
    let dir = scratch("passed");
    let path = write_gate(&dir, &passed).expect("write");
    assert_eq!(path, dir.join(format!("{}.json", passed.hash)));
    let back = check_gate(&dir, &passed.hash).expect("the gate opens");
    assert_eq!(back, passed, "read back as written");

    let other = "0123456789abcdef";
    match check_gate(&dir, other) {
        Err(e @ GateError::Missing { .. }) => assert!(e.to_string().contains(other), "{e}"),
        r => panic!("{r:?}"),
    }

    let mut tight = gate.clone();
    tight.limits.following_error_m = m.following_error_m.peak / 2.0;
    let mut failed = gate_record(&tight.inputs(&spec), &record);
    assert_eq!(failed.verdict, Verdict::Failed);
    assert!(
        failed
            .reason
            .as_deref()
            .is_some_and(|r| r.contains("following error")),
        "{:?}",
        failed.reason
    );
    // Written under the passed run's hash, as a failed rerun of the same inputs would be.
    failed.hash = passed.hash.clone();
    write_gate(&dir, &failed).expect("write");
    match check_gate(&dir, &passed.hash) {
        Err(e @ GateError::Failed { .. }) => assert!(e.to_string().contains("following error")),
        r => panic!("{r:?}"),
    }

    std::fs::write(dir.join(format!("{}.json", passed.hash)), "{ not json").expect("corrupt");
    assert!(matches!(
        check_gate(&dir, &passed.hash),
        Err(GateError::Unreadable { .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run that stopped (here: a following-error trip of the supervisor) writes a failed record.
#[test]
fn a_run_that_stopped_fails_the_gate() {
    let mut spec = spec();
    // A gain this low cannot hold the platform under gravity: it sags past 1 mm and trips.
    spec.overrides = vec!["kp_n_per_m=100".into(), "ki_n_per_m_s=0".into()];
    let record = run_motion(&spec).expect("runs");
    assert_eq!(record.summary.status, "failed");
    let gate = SpecGate::of(&spec, "native:pid").expect("gate");
    let r = gate_record(&gate.inputs(&spec), &record);
    assert_eq!(r.verdict, Verdict::Failed);
    assert!(
        r.reason
            .as_deref()
            .is_some_and(|x| x.starts_with("the run stopped")),
        "{:?}",
        r.reason
    );
}

/// The rig path's loop (`run_on_backend`, as `sim run --backend ethercat --arm` runs it) on the
/// emulated drives gives the very run `run_motion` gives on them: same ticks, same figures.
#[test]
fn the_rig_loop_on_emulated_drives_is_the_simulated_run() {
    let spec = spec();
    let simulated = run_motion(&spec).expect("runs");
    let start = sim_control::Plan::new(spec.platform.clone(), spec.motion.clone(), spec.hold_s)
        .start_pose();
    let rig = sim_plant::Rig::new(
        &spec.platform,
        &spec.rig,
        &start,
        &nalgebra::Vector6::zeros(),
    )
    .expect("rig");
    let drives = sim_lab::emulated::emulated_drives(
        rig,
        &spec.platform,
        spec.rig.instruments.encoder.resolution_m,
    );
    let mut b = sim_drive::Supervisor::new(
        drives,
        sim_drive::Limits::for_platform(&spec.platform),
        Some(std::sync::Arc::new(sim_control::Plan::new(
            spec.platform.clone(),
            spec.motion.clone(),
            spec.hold_s,
        ))),
    );
    let r = sim_lab::run_on_backend(&spec, &mut b).expect("runs");
    assert_eq!(r.summary.status, "completed", "{:?}", r.summary.error);
    assert_eq!(r.summary.sliders, simulated.summary.sliders);
    assert_eq!(r.samples.len(), simulated.samples.len());
    // The same record: the same columns, the same commands; only the instruments (which a rig's
    // drives do not carry) are NaN.
    let (csv, sim_csv) = (r.csv(), simulated.csv());
    assert_eq!(
        csv.lines().next(),
        sim_csv.lines().next(),
        "the same header"
    );
    for (a, b) in r.samples.iter().zip(&simulated.samples) {
        assert_eq!(
            (a.q_m, a.feedback_n, a.feedforward_n),
            (b.q_m, b.feedback_n, b.feedforward_n)
        );
        assert!(a.interferometer_m.is_nan() && a.pose.iter().all(|x| x.is_nan()));
    }
}
