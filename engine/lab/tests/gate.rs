//! The dry-run gate: the content hash covers exactly the run's controller source, parameters after
//! overrides, motion, platform, limits and servo period; a simulated run that passed opens the gate
//! for that hash only; a missing, failed or unreadable record keeps it shut.

use nalgebra::Vector3;
use sim_control::Params;
use sim_lab::gate::{
    GateError, GateInputs, SpecGate, Verdict, check_gate, gate_hash, gate_record, rig_limits,
    write_gate,
};
use sim_lab::{BackendChoice, ControllerChoice, RunSpec, run_motion};
use sim_model::{Axis, ChainDeviations, Motion, Platform};
use sim_plant::RigConfig;
use std::path::PathBuf;

const PERIOD_S: f64 = 0.5e-3;

fn platform() -> Platform {
    Platform::default_platform().expect("platform")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sim-gate-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// The inputs of a PID run of z 10 mm at 0.5 Hz for 4 s after 1 s, with `params`.
struct Fixture {
    platform: Platform,
    motion: Motion,
    params: Params,
    limits: sim_drive::Limits,
}

impl Fixture {
    fn new(params: &[(&str, f64)]) -> Fixture {
        let platform = platform();
        Fixture {
            motion: Motion::sine(platform.home(), Axis::Z, 0.01, 0.5, 0.0),
            params: Params::from_numbers(params),
            limits: rig_limits(&platform, PERIOD_S),
            platform,
        }
    }

    fn inputs(&self) -> GateInputs<'_> {
        GateInputs {
            controller: "pid",
            controller_source: "fn step(obs, p) { 0 }",
            parameters: &self.params,
            motion: &self.motion,
            hold_s: 1.0,
            duration_s: 4.0,
            platform: &self.platform,
            limits: &self.limits,
            servo_period_s: PERIOD_S,
        }
    }
}

#[test]
fn the_hash_changes_with_every_input_and_with_nothing_else() {
    let f = Fixture::new(&[("kp_n_per_m", 2.0e5), ("ki_n_per_m_s", 1.0)]);
    let (p, limits) = (&f.platform, &f.limits);
    let base = f.inputs();
    let h0 = gate_hash(&base);
    assert_eq!(h0.len(), 16);
    // The same inputs from another folder, cloned: the same hash.
    let moved = Platform::from_toml_str(
        sim_model::description::DEFAULT_PLATFORM_TOML,
        "/elsewhere/platform.toml",
    )
    .expect("platform");
    assert_ne!(moved.source(), p.source());
    assert_eq!(
        gate_hash(&GateInputs {
            platform: &moved,
            ..base.clone()
        }),
        h0
    );
    let params2 = Params::from_numbers(&[("kp_n_per_m", 2.0e5), ("ki_n_per_m_s", 1.0 + 1e-12)]);
    let motion2 = Motion::sine(p.home(), Axis::Z, 0.0100001, 0.5, 0.0);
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

/// The hashed text is the canonical JSON of the typed inputs, not their debug print: each input is
/// there under its name with its value, vectors and matrices as lists of numbers, and a change to
/// a value that lives in a nalgebra vector or matrix (a rail direction, an inertia) changes it.
#[test]
fn the_hashed_text_is_the_canonical_json_of_the_typed_inputs() {
    let f = Fixture::new(&[("kp_n_per_m", 2.0e5)]);
    let (p, limits) = (&f.platform, &f.limits);
    let base = f.inputs();
    let text = sim_lab::gate::gate_text(&base);
    let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(v["gate_schema_version"], sim_lab::gate::GATE_SCHEMA_VERSION);
    assert_eq!(v["controller_source"], "fn step(obs, p) { 0 }");
    assert_eq!(v["parameters"]["kp_n_per_m"], 2.0e5);
    assert_eq!(v["motion"]["sines"][0]["axis"], "z");
    assert_eq!(v["motion"]["sines"][0]["amplitude"], 0.01);
    let home: Vec<f64> = v["platform"]["home_q_m"]
        .as_array()
        .expect("a list")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect();
    assert_eq!(home, p.home_q_m().as_slice());
    assert_eq!(
        v["platform"]["joints"][2]["rail_dir_in_base"][1],
        p.joints()[2].rail_dir_in_base.y
    );
    assert_eq!(
        v["platform"]["plate"]["inertia_about_com_kg_m2"][1][1],
        p.plate().inertia_about_com_kg_m2[(1, 1)]
    );
    assert_eq!(v["limits"]["force_n"], limits.force_n);
    assert!(v["platform"].get("source").is_none(), "{text}");
    assert!(
        !text.contains("Matrix") && !text.contains("Vector"),
        "{text}"
    );
    // Values that live in nalgebra types change the hash like any other.
    let h0 = gate_hash(&base);
    // A platform is sealed: the changes go through its validating constructors.
    let mut turn = ChainDeviations::none();
    turn.rail_rotation_rad[2] = Vector3::new(0.0, 0.0, 1e-12);
    let tilted = p.as_built(&turn, "a turned rail").expect("tilted");
    assert_ne!(
        tilted.joints()[2].rail_dir_in_base,
        p.joints()[2].rail_dir_in_base
    );
    let hash_of = |q: &Platform| {
        gate_hash(&GateInputs {
            platform: q,
            ..base.clone()
        })
    };
    assert_ne!(hash_of(&tilted), h0, "a rail direction");
    // Two payloads whose products of inertia differ by 1e-15 kg m^2.
    let mounted = |extra: f64| {
        let mut m = p.rated_payload().clone();
        m.inertia_about_com_kg_m2[(0, 1)] += extra;
        m.inertia_about_com_kg_m2[(1, 0)] += extra;
        p.with_payload(m).expect("payload")
    };
    let (still, spun) = (mounted(0.0), mounted(1e-15));
    assert_ne!(
        spun.top().inertia_about_com_kg_m2,
        still.top().inertia_about_com_kg_m2
    );
    assert_ne!(hash_of(&spun), hash_of(&still), "an inertia");
}

fn spec() -> RunSpec {
    let p = platform();
    let motion = Motion::sine(p.home(), Axis::Z, 0.01, 0.5, 0.0);
    let mut rig = RigConfig::default_for(&p).expect("rig");
    rig.settings = sim_lab::run::servo_settings(PERIOD_S).expect("0.5 ms");
    RunSpec {
        motion_label: "z 10 mm 0.5 Hz".into(),
        platform: p.into(),
        motion,
        duration_s: 1.0,
        hold_s: 0.5,
        discard_s: 0.0,
        controller: ControllerChoice::parse("native:pid").expect("pid"),
        overrides: vec![],
        trajectory: Default::default(),
        rig,
        backend: BackendChoice::EmulatedDrives,
        max_ticks: sim_lab::run::MAX_TICKS,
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
        record.summary.status,
        sim_lab::RunStatus::Completed,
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
    assert!(
        m.stroke_clearance_mm.is_some_and(|c| c > 0.0),
        "{:?}",
        m.stroke_clearance_mm
    );
    let dir = scratch("passed");
    let path = write_gate(&dir, &passed).expect("write");
    assert_eq!(path, dir.join(format!("{}.json", passed.hash)));
    let back = check_gate(&dir, &inputs).expect("the gate opens");
    assert_eq!(back, passed, "read back as written");

    let mut tight = gate.clone();
    tight.limits.following_error_m = m.following_error_m.peak / 2.0;
    let failed = gate_record(&tight.inputs(&spec), &record);
    assert_eq!(failed.verdict, Verdict::Failed);
    assert!(
        failed
            .reason
            .as_deref()
            .is_some_and(|r| r.contains("following error")),
        "{:?}",
        failed.reason
    );
    // Another run (other limits, another hash) has no record.
    match check_gate(&dir, &tight.inputs(&spec)) {
        Err(e @ GateError::Missing { .. }) => assert!(e.to_string().contains(&failed.hash), "{e}"),
        r => panic!("{r:?}"),
    }
    // A failed rerun of the same inputs overwrites the record and shuts the gate.
    let mut stopped = record.clone();
    stopped.summary.status = sim_lab::RunStatus::Failed;
    stopped.summary.error = Some("stopped by hand".into());
    let rerun = gate_record(&inputs, &stopped);
    assert_eq!(rerun.hash, passed.hash);
    write_gate(&dir, &rerun).expect("write");
    match check_gate(&dir, &inputs) {
        Err(e @ GateError::Failed { .. }) => assert!(e.to_string().contains("stopped by hand")),
        r => panic!("{r:?}"),
    }

    std::fs::write(dir.join(format!("{}.json", passed.hash)), "{ not json").expect("corrupt");
    let corrupt = check_gate(&dir, &inputs);
    assert!(
        matches!(&corrupt, Err(GateError::NotARecord { .. })),
        "{corrupt:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A run that stopped (here: a following-error trip of the supervisor) writes a failed record.
#[test]
fn a_run_that_stopped_fails_the_gate() {
    let mut spec = spec();
    // A gain this low cannot hold the platform under gravity: it sags past 1 mm and trips.
    spec.overrides =
        sim_control::Override::parse_all(&["kp_n_per_m=100".into(), "ki_n_per_m_s=0".into()])
            .expect("name=value");
    let record = run_motion(&spec).expect("runs");
    assert_eq!(record.summary.status, sim_lab::RunStatus::Failed);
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
    assert_eq!(
        r.summary.status,
        sim_lab::RunStatus::Completed,
        "{:?}",
        r.summary.error
    );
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

/// A script that holds the platform on the model's force with a stiff PD, and adds 80 N to slider
/// 3 from `kick_at_s` on: 80 N off the model's force trips the supervisor's 50 N model deviation.
const KICK: &str = r#"
fn params() { #{ kick_at_s: 0.1 } }
fn init(p) { #{ model: model() } }
fn step(obs, p) {
    let r = obs.reference;
    let f = this.model.inverse_dynamics(r.pose, r.twist, r.accel)
        + (r.q_m - obs.q_m) * 2.0e5 - obs.q_dot_m_per_s * 2.0e3;
    if obs.time_s >= p.kick_at_s { f[2] = f[2] + 80.0; }
    command(f, zeros())
}
"#;

/// A supervisor trip's ramp-down is in the run's record as a controller failure's is: 40 ramp
/// ticks at 0.5 ms (20 ms), from the last command the supervisor let through to zero by the one
/// ramp rule, with the plant's readings; a trip at the first tick leaves those ticks too (the
/// record was its header alone before). The gate record of that run reads back as a failed
/// run, not as an unreadable file.
#[test]
fn a_supervisor_trip_ramps_down_in_the_record_and_its_gate_record_reads_back() {
    let dir = scratch("trip");
    std::fs::create_dir_all(&dir).expect("scratch");
    let script = dir.join("kick.rhai");
    std::fs::write(&script, KICK).expect("script");
    // The run's time starts when the emulated drives are enabled, so the ticks are at 0, 0.5 ms,
    // ...: the kick at 0.1 s comes after 200 ticks, and its command is refused.
    for (kick_at_s, control_ticks) in [(0.1, 200), (0.0, 0)] {
        let mut spec = spec();
        spec.controller = ControllerChoice::parse(script.to_str().expect("utf-8")).expect("kick");
        spec.overrides = vec![sim_control::Override::typed(
            "kick_at_s",
            sim_control::Param::Number(kick_at_s),
        )];
        let record = run_motion(&spec).expect("runs");
        assert_eq!(record.summary.status, sim_lab::RunStatus::Failed);
        let error = record.summary.error.clone().expect("an error");
        assert!(
            error.contains("slider 3 deviates") && error.contains("from the model's force"),
            "{error}"
        );
        let control: Vec<_> = record
            .samples
            .iter()
            .filter(|s| s.phase == sim_control::run::Phase::Control)
            .collect();
        let ramp: Vec<_> = record
            .samples
            .iter()
            .filter(|s| s.phase == sim_control::run::Phase::RampDown)
            .collect();
        assert_eq!(control.len(), control_ticks, "kick at {kick_at_s} s");
        assert_eq!(ramp.len(), 40, "20 ms of ramp at 0.5 ms");
        let last = control
            .last()
            .map_or_else(sim_control::Command::default, |s| sim_control::Command {
                feedback_n: s.feedback_n,
                feedforward_n: s.feedforward_n,
            });
        for (k, s) in ramp.iter().enumerate() {
            let want = sim_control::run::ramp_command(&last, k + 1, 40);
            assert_eq!(s.feedback_n, want.feedback_n, "ramp tick {}", k + 1);
            assert_eq!(s.feedforward_n, want.feedforward_n);
            assert!(s.q_m.iter().all(|q| q.is_finite()), "the plant's reading");
        }
        assert_eq!(ramp[39].feedback_n, nalgebra::Vector6::zeros());
        // The ramp ticks follow on in time, one period apart.
        assert!((ramp[1].time_s - ramp[0].time_s - PERIOD_S).abs() < 1e-12);
        let gate = SpecGate::of(&spec, script.to_str().expect("utf-8")).expect("gate inputs");
        let g = gate_record(&gate.inputs(&spec), &record);
        write_gate(&dir, &g).expect("written");
        match check_gate(&dir, &gate.inputs(&spec)) {
            Err(GateError::Failed { reason, .. }) => {
                assert!(reason.contains("deviates"), "{reason}")
            }
            other => panic!("a failed run's record, read back: {other:?}"),
        }
    }
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// A record without a single sample (a run that stopped before its first tick) has margins that
/// say so (no stroke clearance), and its gate record reads back as failed.
#[test]
fn a_record_without_samples_gives_a_gate_record_that_reads_back() {
    let dir = scratch("empty");
    let spec = spec();
    let mut record = run_motion(&spec).expect("runs");
    record.samples.clear();
    record.summary.status = sim_lab::RunStatus::Failed;
    record.summary.error = Some("stopped before its first tick".into());
    let gate = SpecGate::of(&spec, "native:pid").expect("gate inputs");
    let g = gate_record(&gate.inputs(&spec), &record);
    assert_eq!(g.margins.stroke_clearance_mm, None);
    write_gate(&dir, &g).expect("written");
    let back = check_gate(&dir, &gate.inputs(&spec));
    assert!(matches!(back, Err(GateError::Failed { .. })), "{back:?}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// A record edited by hand does not open the gate: a failed record whose verdict was set to
/// passed, another run's passed record renamed to this run's hash with its `hash` field edited,
/// and the same with its seal recomputed too (then what it covers is not this run). Each is
/// refused with what is wrong; the record as written still opens it.
#[test]
fn a_gate_record_edited_by_hand_is_refused() {
    let spec = spec();
    let record = run_motion(&spec).expect("runs");
    let gate = SpecGate::of(&spec, "native:pid").expect("gate");
    let inputs = gate.inputs(&spec);
    let passed = gate_record(&inputs, &record);
    assert_eq!(passed.verdict, Verdict::Passed, "{:?}", passed.reason);
    let dir = scratch("edited");
    let path = write_gate(&dir, &passed).expect("write");
    let text = std::fs::read_to_string(&path).expect("read");

    let refused = |edited: &str, why: &str| {
        std::fs::write(&path, edited).expect("edit");
        match check_gate(&dir, &inputs) {
            Err(e @ (GateError::Edited { .. } | GateError::OtherRun { .. })) => {
                assert!(e.to_string().contains(why), "{e}");
            }
            r => panic!("expected a refusal naming `{why}`, found {r:?}"),
        }
    };
    // A failed run, its verdict edited.
    let mut stopped = record.clone();
    stopped.summary.status = sim_lab::RunStatus::Failed;
    stopped.summary.error = Some("a trip".into());
    let failed = serde_json::to_string_pretty(&gate_record(&inputs, &stopped)).expect("json");
    refused(
        &failed.replace("\"failed\"", "\"passed\""),
        "edited after it was written",
    );
    // A margin edited.
    let m = passed.margins.force_n.peak.to_string();
    assert!(text.contains(&m));
    refused(&text.replacen(&m, "1.0", 1), "edited after it was written");
    // Another run's passed record (a 1 s longer hold), renamed to this hash, `hash` edited.
    let mut longer = spec.clone();
    longer.hold_s += 1.0;
    let other = gate_record(&gate.inputs(&longer), &run_motion(&longer).expect("runs"));
    assert_eq!(other.verdict, Verdict::Passed);
    assert_ne!(other.hash, passed.hash);
    let mut forged = other.clone();
    forged.hash = passed.hash.clone();
    refused(
        &serde_json::to_string_pretty(&forged).expect("json"),
        "edited after it was written",
    );
    // The same with the seal recomputed: it covers another run.
    forged.seal = sim_lab::gate::seal(&forged);
    refused(
        &serde_json::to_string_pretty(&forged).expect("json"),
        "covers another run",
    );
    // As written, it opens.
    std::fs::write(&path, &text).expect("restore");
    assert_eq!(check_gate(&dir, &inputs).expect("opens"), passed);
    std::fs::remove_dir_all(&dir).expect("clean up");
}
