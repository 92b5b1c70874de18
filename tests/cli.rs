//! End-to-end tests of the `sim` binary: what a user types, what they get back.

use std::process::Command;

fn sim(args: &[&str]) -> (bool, String, String) {
    sim_in(std::path::Path::new("."), args)
}

#[test]
fn check_prints_home_reach_and_statics() {
    let (ok, out, err) = sim(&["check"]);
    assert!(ok, "{err}");
    assert!(out.contains("(valid)"));
    // platform_checks.md: 9.463 N per slider at home, 18.562 N with the rated 5 kg.
    assert!(out.contains("9.463") && out.contains("18.562"), "{out}");
    for axis in ["x ", "y ", "z ", "alpha", "beta", "gamma"] {
        assert!(
            out.lines().any(|l| l.starts_with(axis)),
            "no line for {axis}: {out}"
        );
    }
    assert!(
        !out.contains("short of Table 1"),
        "default platform must cover Table 1: {out}"
    );
}

#[test]
fn check_reports_a_bad_file_with_field_and_line() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let text = std::fs::read_to_string("assets/platform.toml").expect("asset");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        text.replacen(
            "rail_dir = [-1.0, 0.0, 0.0]",
            "rail_dir = [-2.0, 0.0, 0.0]",
            1,
        ),
    )
    .expect("write");
    let (ok, _, err) = sim(&["check", bad.to_str().expect("utf-8 path")]);
    assert!(!ok);
    assert!(
        err.contains("bad.toml")
            && err.contains("joint[1].rail_dir")
            && err.contains("unit vector"),
        "{err}"
    );
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "one-line message expected: {err}"
    );
    std::fs::write(&bad, text.replacen("[leg]", "[leg]\nlenght_m = 1.0", 1)).expect("write");
    let (ok, _, err) = sim(&["check", bad.to_str().expect("utf-8 path")]);
    assert!(!ok && err.contains("unknown field `lenght_m`"), "{err}");
    let line = text
        .lines()
        .position(|l| l.starts_with("[leg]"))
        .expect("leg table")
        + 2;
    assert!(err.contains(&format!("bad.toml:{line}:1")), "{err}");
}

#[test]
fn invdyn_writes_csv_that_matches_the_library() {
    let path = std::env::temp_dir().join(format!("sim-invdyn-{}.csv", std::process::id()));
    let (ok, _, err) = sim(&[
        "invdyn",
        "--axis",
        "z",
        "--amplitude",
        "10mm",
        "--frequency",
        "0.5Hz",
        "--duration",
        "2s",
        "--rate",
        "2500Hz",
        "--out",
        path.to_str().expect("utf-8 path"),
    ]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(&path).expect("csv");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "time_s,q_1_m,q_2_m,q_3_m,q_4_m,q_5_m,q_6_m,force_1_n,force_2_n,force_3_n,force_4_n,force_5_n,force_6_n"
        )
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), 5001);
    let p = sim_model::Platform::default_platform().expect("platform");
    let m = sim_model::Motion::sine(p.home(), sim_model::Axis::Z, 0.01, 0.5, 0.0);
    for row in rows.iter().step_by(250) {
        let s = m.sample(row[0]);
        let f =
            sim_model::dynamics::inverse_dynamics(&p, &s.pose, &s.twist, &s.accel).expect("forces");
        for i in 0..6 {
            assert!(
                (row[7 + i] - f[i]).abs() < 1e-5,
                "t = {}: {} vs {}",
                row[0],
                row[7 + i],
                f[i]
            );
        }
    }
}

#[test]
fn invdyn_refuses_unreachable_and_wrong_units() {
    let (ok, _, err) = sim(&["invdyn", "--axis", "x", "--amplitude", "190mm"]);
    assert!(
        !ok && err.contains("motion refused") && err.contains("t = "),
        "{err}"
    );
    let (ok, _, err) = sim(&[
        "invdyn",
        "--axis",
        "z",
        "--amplitude",
        "10mm",
        "--frequency",
        "8Hz",
    ]);
    assert!(!ok && err.contains("acceleration"), "{err}");
    let (ok, _, err) = sim(&["invdyn", "--axis", "beta", "--amplitude", "10mm"]);
    assert!(!ok && err.contains("expected an angle"), "{err}");
    let (ok, _, err) = sim(&["invdyn", "--duration", "2"]);
    assert!(!ok && err.contains("no unit"), "{err}");
}

#[test]
fn payload_override_changes_the_forces_and_bad_values_are_refused() {
    let path = std::env::temp_dir().join(format!("sim-payload-{}.csv", std::process::id()));
    let out = path.to_str().expect("utf-8 path");
    let (ok, _, err) = sim(&[
        "invdyn",
        "--payload-mass",
        "5kg",
        "--duration",
        "0.1s",
        "--out",
        out,
    ]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(&path).expect("csv");
    std::fs::remove_file(&path).expect("clean up");
    let first: Vec<f64> = csv
        .lines()
        .nth(1)
        .expect("row")
        .split(',')
        .map(|v| v.parse().expect("number"))
        .collect();
    // At z = home + 10 mm and rest, 5 kg more on the platform: roughly 9 N more per slider (18.6 vs 9.5 at home).
    assert!(
        first[7] > 17.0 && first[7] < 19.5,
        "force with 5 kg: {}",
        first[7]
    );
    let (ok, _, err) = sim(&[
        "invdyn",
        "--payload-mass",
        "5kg",
        "--payload-inertia-kg-m2",
        "0.01,-0.01,0.02",
        "--out",
        out,
    ]);
    assert!(
        !ok && err.contains("payload.inertia_kg_m2") && err.contains("positive"),
        "{err}"
    );
    let (ok, _, err) = sim(&["invdyn", "--payload-mass", "-1kg", "--out", out]);
    assert!(!ok && err.contains("payload.mass_kg"), "{err}");
}

#[test]
fn validate_passes_every_bound_at_the_default_settings() {
    let (ok, out, err) = sim(&["validate"]);
    assert!(ok, "{out}{err}");
    assert!(
        out.contains("all 14 checks passed") && !out.contains("FAIL"),
        "{out}"
    );
    // The same checks as JSON: each figure beside its bound, as the text gives them.
    let (v, err) = json_of(&["validate", "--json"]);
    let checks = v["checks"].as_array().expect("checks");
    assert_eq!(checks.len(), 14, "{err}");
    for c in checks {
        let (value, bound) = (c["value"].as_f64(), c["bound"].as_f64());
        assert!(value <= bound && c["passed"] == true, "{c}");
        let name = c["name"].as_str().expect("name");
        assert!(out.contains(name), "{name} is a check the text prints");
    }
}

/// `sim run` with the shipped feedforward script: the table, the CSV (one row per tick, SI column
/// names) and the JSON summary, whose figures are the table's.
#[test]
fn run_writes_timeseries_and_summary() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-run-{}", std::process::id()));
    let out_dir = dir.to_str().expect("utf-8");
    let (ok, out, err) = sim(&[
        "run",
        "--controller",
        "feedforward",
        "--axis",
        "z",
        "--amplitude",
        "10mm",
        "--frequency",
        "0.5Hz",
        "--duration",
        "1s",
        "--hold",
        "0.5s",
        "--set",
        "delay_samples=2",
        "--out",
        out_dir,
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("peak |e| (um)") && out.lines().any(|l| l.trim_start().starts_with("6 ")),
        "{out}"
    );
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).expect("csv");
    let header = csv.lines().next().expect("header");
    for col in [
        "time_s",
        "q_ref_1_m",
        "q_6_m",
        "error_3_m",
        "feedback_2_n",
        "feedforward_5_n",
        "current_4_a",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "no column {col}: {header}"
        );
    }
    assert_eq!(csv.lines().count(), 1 + 3750, "1.5 s at 0.4 ms");
    let summary = std::fs::read_to_string(dir.join("summary.json")).expect("json");
    let json: serde_json::Value = serde_json::from_str(&summary).expect("valid JSON");
    assert_eq!(json["status"], "completed");
    assert_eq!(json["parameters"]["delay_samples"], 2.0);
    assert_eq!(json["sliders"].as_array().expect("sliders").len(), 6);
    let peak_um = json["sliders"][0]["peak_error_m"].as_f64().expect("number") * 1e6;
    let row = out
        .lines()
        .find(|l| l.trim_start().starts_with("1 "))
        .expect("slider 1 row");
    assert!(row.contains(&format!("{peak_um:.3}")), "{row} vs {peak_um}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// A student's mistakes get their answer: a syntax error with file:line:column, an unknown
/// parameter with the known ones, an unknown controller with the choices.
#[test]
fn run_reports_script_mistakes_clearly() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let bad = dir.join("bad.rhai");
    std::fs::write(
        &bad,
        "fn params() { #{} }\nfn init(p) { #{} }\nfn step(obs, p) {\n    zeros(\n}\n",
    )
    .expect("write");
    let (ok, _, err) = sim(&["run", "--controller", bad.to_str().expect("utf-8")]);
    assert!(!ok);
    assert!(
        err.contains("bad.rhai:5:") && err.contains("syntax error"),
        "{err}"
    );
    let (ok, _, err) = sim(&["run", "--set", "kp=3"]);
    assert!(
        !ok && err.contains("unknown parameter `kp`") && err.contains("kp_n_per_m"),
        "{err}"
    );
    let (ok, _, err) = sim(&["run", "--controller", "pdi"]);
    assert!(
        !ok && err.contains("pdi") && err.contains("fuzzy_smc"),
        "{err}"
    );
    let (ok, out, err) = sim(&["run", "--controller", "feedforward", "--list-params"]);
    assert!(
        ok && out.contains("mode = \"paper\"") && out.contains("delay_samples = 3"),
        "{out}{err}"
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// The main job, shortened: `sim exp experiments/feedforward.rhai` prints the paper's Table 2 beside
/// ours and writes results.json, summary.csv and report.md; two shards merged with `sim merge` give
/// the unsharded results.json byte for byte.
#[test]
fn exp_prints_table2_and_shards_merge_into_the_whole_run() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-exp-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let d = |s: &str| dir.join(s).to_str().expect("utf-8").to_string();
    let short = [
        "--set",
        "motion.cycles=1",
        "--set",
        "sweep.motion.amplitude_mm=[10,60]",
    ];
    let mut args = vec!["exp", "experiments/feedforward.rhai"];
    args.extend(short);
    let whole = d("whole");
    args.extend(["--out", &whole]);
    let (ok, out, err) = sim(&args);
    assert!(ok, "{err}");
    assert!(
        out.contains("Table 2") && out.contains("1069.0") && out.contains("PMAC + FF (paper)"),
        "{out}"
    );
    for f in ["results.json", "summary.csv", "report.md"] {
        assert!(dir.join("whole").join(f).exists(), "{f}");
    }
    // Off a terminal (as here) there is no bar: one line per finished point, 10 points.
    assert_eq!(err.matches(" done (").count(), 10, "{err}");
    assert!(err.contains("(10/10, "), "{err}");
    let mut shard_dirs = Vec::new();
    for k in ["1/2", "2/2"] {
        let out_dir = d(&format!("shard{}", &k[..1]));
        let mut a = vec![
            "exp",
            "experiments/feedforward.rhai",
            "--shard",
            k,
            "--out",
            &out_dir,
        ];
        a.extend(short);
        let (ok, _, err) = sim(&a);
        assert!(ok, "{err}");
        shard_dirs.push(out_dir);
    }
    let merged = d("merged");
    let (ok, out, err) = sim(&["merge", &shard_dirs[0], &shard_dirs[1], "--out", &merged]);
    assert!(ok && out.contains("10 of 10 points"), "{out}{err}");
    let a = std::fs::read_to_string(dir.join("whole/results.json")).expect("whole");
    let b = std::fs::read_to_string(dir.join("merged/results.json")).expect("merged");
    assert_eq!(a, b);
    // A typo in --set is refused before anything runs, naming the field.
    let (ok, _, err) = sim(&[
        "exp",
        "experiments/feedforward.rhai",
        "--dry-run",
        "--set",
        "motion.cycels=1",
    ]);
    assert!(!ok && err.contains("cycels"), "{err}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// The same controller script through the drive adapter: six emulated CiA 402 drives behind the
/// safety supervisor; the EtherCAT cycle must be a multiple of 62.5 us, which 0.4 ms is not.
#[test]
fn run_through_the_emulated_drives() {
    let (ok, out, err) = sim(&[
        "run",
        "--controller",
        "feedforward",
        "--backend",
        "emulated",
        "--period",
        "0.5ms",
        "--duration",
        "0.5s",
        "--hold",
        "0.2s",
        // A simulated run at an EtherCAT cycle writes its gate record; keep it out of the tree.
        "--gate",
        &std::env::temp_dir()
            .join(format!("sim-cli-gate-emulated-{}", std::process::id()))
            .display()
            .to_string(),
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("emulated EtherCAT drives (supervised)") && out.contains("of 0.5 ms"),
        "{out}"
    );
    let (ok, _, err) = sim(&["run", "--backend", "emulated", "--duration", "0.5s"]);
    assert!(!ok && err.contains("multiple of 62.5 us"), "{err}");
}

/// `--backend ethercat`: without --interface, or with one that does not exist, it stops with one
/// line that says what to do; without a passed simulation of the identical run it refuses (naming
/// the hash and the command to run first), with --arm or without; once the emulated run has passed,
/// the dry run says what --arm would do, and a changed parameter closes the gate again.
#[test]
fn the_rig_backend_needs_a_passed_simulation_of_the_identical_run() {
    let gate = std::env::temp_dir().join(format!("sim-cli-gate-{}", std::process::id()));
    std::fs::remove_dir_all(&gate).ok();
    let gate_s = gate.display().to_string();
    let base = [
        "run",
        "--backend",
        "ethercat",
        "--period",
        "0.5ms",
        "--duration",
        "0.5s",
        "--hold",
        "0.2s",
        "--gate",
        &gate_s,
    ];
    let with = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        sim(&a)
    };
    let (ok, _, err) = with(&[]);
    assert!(!ok && err.contains("needs --interface IFACE"), "{err}");
    let (ok, _, err) = with(&["--interface", "sim-no-such-if0", "--arm"]);
    assert!(
        !ok && err.contains("no network interface sim-no-such-if0") && err.lines().count() == 1,
        "{err}"
    );
    if !std::path::Path::new("/sys/class/net/lo").exists() {
        return;
    }
    for arm in [false, true] {
        let extra: &[&str] = if arm {
            &["--interface", "lo", "--arm"]
        } else {
            &["--interface", "lo"]
        };
        let (ok, out, err) = with(extra);
        assert!(!ok, "{out}");
        let rehearse = err
            .split("run it in simulation first: ")
            .nth(1)
            .unwrap_or_default();
        assert!(
            err.contains("has not passed in simulation")
                && rehearse.starts_with("sim run --period 0.5ms")
                && rehearse.trim_end().ends_with("--backend emulated")
                && !rehearse.contains("--arm")
                && !rehearse.contains("--interface"),
            "{err}"
        );
        assert!(
            err.contains(if arm {
                "refused to arm"
            } else {
                "--arm would be refused"
            }),
            "{err}"
        );
    }
    let (ok, out, err) = sim(&[
        "run",
        "--period",
        "0.5ms",
        "--duration",
        "0.5s",
        "--hold",
        "0.2s",
        "--gate",
        &gate_s,
        "--backend",
        "emulated",
    ]);
    assert!(ok && out.contains("(passed)"), "{out}{err}");
    let (ok, out, err) = with(&["--interface", "lo"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("dry run, nothing sent")
            && out.contains("with --arm: open a raw socket on lo"),
        "{out}"
    );
    let (ok, _, err) = with(&["--interface", "lo", "--set", "kp_n_per_m=1e5"]);
    assert!(!ok && err.contains("has not passed in simulation"), "{err}");
    std::fs::remove_dir_all(&gate).expect("clean up");
}

/// The emulated rig's real-time runs, one at a time: two at once on two cores starve each other.
static REAL_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Whether a rig run stopped on timing (the emulated rig runs in real time on an ordinary,
/// possibly loaded, kernel): the supervisor's heartbeat or deadline, or the drives' sync-manager
/// watchdog (0x001B) expiring, during the run or before the supervisor was up.
fn stopped_on_timing(stdout: &str, stderr: &str) -> bool {
    const TIMING: [&str; 3] = [
        "missed heartbeat",
        "past the deadline",
        "0x001b: Sync manager watchdog",
    ];
    let trip = stdout.lines().find(|l| l.starts_with("trip at t = "));
    let first = trip.unwrap_or(stderr);
    TIMING.iter().any(|k| first.contains(k))
}

/// `--interface emulated`: the whole rig path (gate, transport, frames, six AKDs emulated at the
/// frame level, the simulated rig) with --arm, no hardware: refused before its simulation has
/// passed; then the dry run names the emulated segment, and the armed run brings it up and runs
/// behind the supervisor. The emulated rig runs in real time on a general-purpose OS, so the
/// supervisor's heartbeat (two periods), its deadline or the drives' watchdog may trip on a
/// scheduling gap; a run that stops must have stopped by such a trip, with the commands ramped
/// down, and nothing else.
#[test]
fn the_emulated_segment_runs_the_rig_path_end_to_end() {
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let gate = std::env::temp_dir().join(format!("sim-cli-gate-emu-{}", std::process::id()));
    std::fs::remove_dir_all(&gate).ok();
    let gate_s = gate.display().to_string();
    let common = [
        "run",
        "--plant",
        "reduced",
        "--period",
        "0.5ms",
        "--duration",
        "0.5s",
        "--hold",
        "0.2s",
        "--gate",
        &gate_s,
    ];
    let rig = |extra: &[&str]| {
        let mut a = common.to_vec();
        a.extend_from_slice(&["--backend", "ethercat", "--interface", "emulated"]);
        a.extend_from_slice(extra);
        sim(&a)
    };
    let (ok, _, err) = rig(&["--arm"]);
    assert!(!ok && err.contains("refused to arm"), "{err}");
    let mut a = common.to_vec();
    a.extend_from_slice(&["--backend", "emulated"]);
    let (ok, sim_out, err) = sim(&a);
    assert!(ok && sim_out.contains("(passed)"), "{sim_out}{err}");
    let (ok, out, err) = rig(&[]);
    assert!(
        ok && out.contains("with --arm: bring up the emulated segment"),
        "{out}{err}"
    );
    let (ok, out, err) = rig(&["--arm"]);
    assert!(
        out.contains("rig run (armed)") && out.contains("six AKDs emulated at the frame level"),
        "{out}{err}"
    );
    if !ok {
        assert!(stopped_on_timing(&out, &err), "{out}{err}");
        eprintln!("the armed emulated run stopped on a scheduling gap: {err}");
    }
    std::fs::remove_dir_all(&gate).expect("clean up");
}

/// `--emulated-fault`: each fault injected on the emulated wire from the command line trips the
/// supervisor, names the drive (where the wire can tell) and the cause, ramps down and keeps the
/// record up to then (timeseries.csv written). The runs are in lockstep, so that no scheduling
/// gap of a loaded machine trips them first and each fault strikes at its time of the segment:
/// the stop must be the fault's, within two cycles of it. Misuse is refused with one line.
#[test]
fn faults_injected_on_the_emulated_wire_trip_and_name_the_drive() {
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let gate = std::env::temp_dir().join(format!("sim-cli-gate-fault-{}", std::process::id()));
    let out = std::env::temp_dir().join(format!("sim-cli-fault-out-{}", std::process::id()));
    std::fs::remove_dir_all(&gate).ok();
    let (gate_s, out_s) = (gate.display().to_string(), out.display().to_string());
    let common = [
        "run",
        "--plant",
        "reduced",
        "--period",
        "0.5ms",
        "--duration",
        "0.4s",
        "--hold",
        "0.2s",
        "--gate",
        &gate_s,
    ];
    let mut a = common.to_vec();
    a.extend_from_slice(&["--backend", "emulated"]);
    let (ok, o, e) = sim(&a);
    assert!(ok, "{o}{e}");
    for (fault, cause) in [
        ("fault:5@0.05", "drive 5 is in fault, error code 0x7305"),
        ("leave:4@0.05", "drive 4 does not answer"),
        ("short-wkc:3@0.05", "working counter 15, expected 18"),
        (
            "drift:2@0.05",
            "drive 2 in SAFE-OP with AL status code 0x001a",
        ),
        ("lost-frame@0.05", "no process data"),
        ("sdo-abort:5", "drive 5: SDO download of 0x1C12:00 failed"),
    ] {
        std::fs::remove_dir_all(&out).ok();
        let mut a = common.to_vec();
        a.extend_from_slice(&LOCKSTEP_WIRE);
        a.extend_from_slice(&["--emulated-fault", fault, "--out", &out_s]);
        let (ok, o, e) = sim(&a);
        assert!(!ok, "{fault}: the run did not stop: {o}");
        if fault.starts_with("sdo-abort") {
            assert!(e.contains(cause) && e.contains("aborted"), "{fault}: {e}");
            continue;
        }
        // In lockstep the fault strikes at 0.05 s of the segment's time, whatever the machine's
        // load: the run stops by it, with its cause named, within two cycles, and the record up
        // to the stop is kept.
        assert!(
            e.contains(cause) && e.contains("ramped to zero"),
            "{fault}: not stopped by the fault: {o}{e}"
        );
        let trip = o
            .lines()
            .find_map(|l| l.strip_prefix("trip at t = "))
            .and_then(|l| l.split(' ').next())
            .and_then(|t| t.parse::<f64>().ok())
            .unwrap_or_else(|| panic!("{fault}: no trip time: {o}"));
        assert!(
            (0.05..=0.051 + 1e-9).contains(&trip),
            "{fault}: trip at {trip} s"
        );
        assert!(
            out.join("timeseries.csv").exists(),
            "{fault}: no record kept"
        );
    }
    let mut a = common.to_vec();
    a.extend_from_slice(&[
        "--backend",
        "emulated",
        "--emulated-fault",
        "lost-frame@0.1",
    ]);
    let (ok, _, e) = sim(&a);
    assert!(!ok && e.contains("--emulated-fault goes only with"), "{e}");
    let mut a = common.to_vec();
    a.extend_from_slice(&[
        "--backend",
        "ethercat",
        "--interface",
        "emulated",
        "--emulated-fault",
        "leave:9@1",
    ]);
    let (ok, _, e) = sim(&a);
    assert!(
        !ok && e.contains("drive `9`") && e.lines().count() == 1,
        "{e}"
    );
    std::fs::remove_dir_all(&gate).ok();
    std::fs::remove_dir_all(&out).ok();
}

/// Width and height of a PNG file, from its IHDR chunk.
fn png_size(path: &std::path::Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20))
}

#[test]
fn run_draws_figures_and_writes_a_recording_that_reads_back() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-pictures-{}", std::process::id()));
    let out = dir.to_str().expect("utf-8 path");
    let rrd = dir.join("run.rrd");
    let (ok, stdout, err) = sim(&[
        "run",
        "--controller",
        "native:pid",
        "--hold",
        "0.2s",
        "--duration",
        "0.6s",
        "--out",
        out,
        "--rerun",
        rrd.to_str().expect("utf-8"),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("wrote 4 figures"), "{stdout}\n{err}");
    for name in [
        "01-following-error-per-slider.png",
        "02-force-command-and-its-feedforward-part.png",
        "03-motor-current-per-slider-with-the-drive-chain-s-limit.png",
        "04-spectra-of-the-interferometer-and-the-accelerometer.png",
    ] {
        let (w, h) = png_size(&dir.join("figures").join(name));
        assert_eq!(w, 1600, "{name}");
        assert!(h > 1000, "{name}: the panels need the height, found {h}");
    }
    // The spectra's data: one panel per instrument channel (the amplitudes themselves are
    // checked against known sines in sim_figures' unit test).
    let spectra = std::fs::read_to_string(
        dir.join("figures/04-spectra-of-the-interferometer-and-the-accelerometer.csv"),
    )
    .expect("the spectra's data");
    for panel in [
        "interferometer,",
        "accelerometer x,",
        "accelerometer y,",
        "accelerometer z,",
    ] {
        assert!(
            spectra.lines().filter(|r| r.starts_with(panel)).count() > 5,
            "{panel}"
        );
    }
    // Each figure's data beside it: slider 1's following error as drawn (um) is the time
    // series' error over the measured window.
    let data = std::fs::read_to_string(dir.join("figures/01-following-error-per-slider.csv"))
        .expect("the figure's data");
    let mut rows = data.lines();
    assert_eq!(
        rows.next(),
        Some("panel,series,x_label,y_label,x,y,y_error")
    );
    let drawn: Vec<f64> = rows
        .filter(|r| r.starts_with("slider 1,"))
        .map(|r| r.split(',').nth(5).expect("y").parse().expect("number"))
        .collect();
    let series = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries");
    let header: Vec<&str> = series.lines().next().expect("header").split(',').collect();
    let (phase, e1) = (
        header.iter().position(|h| *h == "phase").expect("phase"),
        header
            .iter()
            .position(|h| *h == "error_1_m")
            .expect("error_1_m"),
    );
    let measured: Vec<f64> = series
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[phase] == "measure")
        .map(|f| f[e1].parse::<f64>().expect("number") * 1e6)
        .collect();
    assert_eq!(drawn.len(), measured.len());
    for (d, m) in drawn.iter().zip(&measured) {
        // The time series is written with 9 decimals of a metre (1e-3 um).
        assert!((d - m).abs() <= 1e-3, "{d} against {m}");
    }
    let contents = sim_rerun::read_back(&rrd).expect("a recording");
    // 0.8 s of poses at 50 Hz: 41 rows (0, 0.02, ..., 0.8 s), whatever the servo rate.
    assert_eq!(contents.time_rows("run/world/base/platform"), 41);
    assert!(contents.time_rows("run/series/slider_1/following_error_um") > 300);
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn exp_draws_the_declared_figures_into_the_report_and_says_why_when_it_cannot() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-expfig-{}", std::process::id()));
    let out = dir.to_str().expect("utf-8 path");
    let sets = [
        "--set",
        "motion.cycles=1",
        "--set",
        "hold_s=0.2",
        "--set",
        "sweep.motion.amplitude_mm=[10,60]",
    ];
    let mut args = vec!["exp", "experiments/feedforward.rhai", "--out", out];
    args.extend(sets);
    let (ok, stdout, err) = sim(&args);
    assert!(ok, "{err}");
    assert!(stdout.contains("wrote 4 figures"), "{stdout}\n{err}");
    let report = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    let pictures: Vec<&str> = report.lines().filter(|l| l.starts_with("![")).collect();
    assert_eq!(pictures.len(), 4, "{report}");
    for line in pictures {
        let file = line
            .rsplit('(')
            .next()
            .expect("(path)")
            .trim_end_matches(')');
        let (w, _) = png_size(&dir.join(file));
        assert_eq!(w, 1600, "{file}");
    }
    // No adapter (a backend this build has none of): every number still written, and the reason
    // said on the console and in the report.
    std::fs::remove_dir_all(&dir).expect("clean up");
    let out_cmd = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(&args)
        .env("WGPU_BACKEND", "metal")
        .output()
        .expect("run sim");
    let err = String::from_utf8_lossy(&out_cmd.stderr);
    assert!(out_cmd.status.success(), "{err}");
    assert!(
        err.contains("figures skipped: no graphics adapter"),
        "{err}"
    );
    // The figures' data need no adapter: each CSV is there, and no PNG.
    assert!(dir.join("results.json").exists());
    let files: Vec<String> = std::fs::read_dir(dir.join("figures"))
        .expect("the figures' data")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !files.is_empty() && files.iter().all(|f| f.ends_with(".csv")),
        "{files:?}"
    );
    assert!(
        err.contains("each figure's data too (figures/*.csv)"),
        "{err}"
    );
    let report = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(
        report.contains("Figures were skipped: no graphics adapter")
            && report.contains("Each figure's data: [figures/01-"),
        "{report}"
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn view_renders_a_screenshot_without_a_display() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let png = dir.join("viewer.png");
    let (ok, stdout, err) = sim(&[
        "view",
        "--controller",
        "pid",
        "--run-for",
        "0.5s",
        "--screenshot",
        png.to_str().expect("utf-8"),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("1280x800"), "{stdout}");
    assert_eq!(png_size(&png), (1280, 800));
    let (ok, _, err) = sim(&[
        "view",
        "--results",
        "nope/results.json",
        "--screenshot",
        png.to_str().expect("utf-8"),
    ]);
    assert!(!ok && err.contains("nope/results.json"), "{err}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn an_experiment_reaches_the_rig_only_through_the_gate_of_every_point() {
    if !std::path::Path::new("/sys/class/net/lo").exists() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("sim-e2e-expgate-{}", std::process::id()));
    let gate = dir.join("gate");
    let (out, gate_s) = (
        dir.join("out").display().to_string(),
        gate.display().to_string(),
    );
    let sets = [
        "--set",
        "motion.cycles=1",
        "--set",
        "hold_s=0.2",
        "--set",
        "servo_period_s=0.5e-3",
        "--set",
        "sweep.motion.amplitude_mm=[10,20]",
        "--set",
        r#"controllers=[{"label":"PID","script":"pid"}]"#,
        "--set",
        "report=null",
        "--set",
        "figures=[]",
        "--set",
        "rig=\"ideal\"",
        "--set",
        "trajectory=\"exact\"",
    ];
    let with = |extra: &[&str]| {
        let mut a = vec![
            "exp",
            "experiments/feedforward.rhai",
            "--out",
            &out,
            "--gate",
            &gate_s,
            "--no-figures",
        ];
        a.extend(sets);
        a.extend_from_slice(extra);
        sim(&a)
    };
    // Not rehearsed: both points refused, and the command that rehearses them named.
    let (ok, stdout, err) = with(&["--backend", "ethercat", "--interface", "lo"]);
    assert!(!ok, "{stdout}");
    assert!(
        err.contains("2 points have not passed in simulation"),
        "{err}"
    );
    assert!(
        err.contains("--backend emulated") && err.contains("--arm would be refused"),
        "{err}"
    );
    // The rehearsal on the emulated drives writes a gate record per point ...
    let (ok, stdout, err) = with(&["--backend", "emulated"]);
    assert!(ok, "{err}");
    assert!(stdout.contains("wrote 2 gate records"), "{stdout}");
    // ... which opens the gate: the dry run passes every point and sends nothing.
    let (ok, stdout, err) = with(&["--backend", "ethercat", "--interface", "lo"]);
    assert!(ok, "{err}");
    assert_eq!(stdout.matches("gate ok").count(), 2, "{stdout}");
    assert!(stdout.contains("with --arm"), "{stdout}");
    // Armed, the points go to the segment one by one; on the loopback no drive answers, and each
    // point fails with that, and the run with them.
    let (ok, stdout, err) = with(&["--backend", "ethercat", "--interface", "lo", "--arm"]);
    assert!(!ok, "{stdout}");
    assert!(
        err.contains("no EtherCAT device answered on lo")
            || err.contains("cannot open a raw socket on lo"),
        "{err}"
    );
    // Another parameter is another run: refused again.
    let (ok, _, err) = with(&[
        "--backend",
        "ethercat",
        "--interface",
        "lo",
        "--set",
        "params.kp_n_per_m=1e5",
    ]);
    assert!(
        !ok && err.contains("have not passed in simulation"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn identify_from_a_run_record_gives_the_rig_back_and_refuses_bad_data_writing_nothing() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-identify-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let run = dir.join("run");
    let (ok, _, err) = sim(&[
        "exp",
        "experiments/excitation.rhai",
        "--series",
        "--set",
        "plant=reduced",
        "--set",
        "motion.cycles=1",
        "--out",
        run.to_str().expect("a UTF-8 path"),
    ]);
    assert!(ok, "{err}");
    let record = run.join("points/p0000/timeseries.csv");
    let out = dir.join("identified");
    let (ok, stdout, err) = sim(&[
        "identify",
        "--from",
        record.to_str().expect("a UTF-8 path"),
        "--rig",
        "ideal",
        "--simulated",
        "--out",
        out.to_str().expect("a UTF-8 path"),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("identified"), "{stdout}");
    // The ideal rig comes back: its 2 kg sliders within 1e-4 kg (the reduced plant holds the loads
    // exactly as --simulated says; what remains is the encoder count and the filter), and the rig
    // file written loads as any rig does.
    let rig = std::fs::read_to_string(out.join("rig.toml")).expect("rig.toml");
    let masses = rig
        .lines()
        .find(|l| l.starts_with("moving_mass_kg"))
        .expect("the masses")
        .split('#')
        .next()
        .and_then(|v| v.split('[').nth(1))
        .expect("a list of six")
        .trim()
        .trim_end_matches(']')
        .split(',')
        .map(|v| v.trim().parse::<f64>().expect("a number"))
        .collect::<Vec<_>>();
    assert_eq!(masses.len(), 6, "{rig}");
    assert!(masses.iter().all(|m| (m - 2.0).abs() < 1e-4), "{masses:?}");
    assert!(out.join("report.md").exists());
    let (ok, _, err) = sim(&[
        "check",
        "--rig",
        out.join("rig.toml").to_str().expect("a UTF-8 path"),
    ]);
    assert!(ok, "the identified rig does not load: {err}");

    // A record in millimetres (its column misnamed for it): one line naming the file and the
    // column, and nothing written.
    let text = std::fs::read_to_string(&record).expect("record");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, text.replacen("q_3_m", "q_3_mm", 1)).expect("write");
    let nothing = dir.join("nothing");
    let (ok, _, err) = sim(&[
        "identify",
        "--from",
        bad.to_str().expect("a UTF-8 path"),
        "--out",
        nothing.to_str().expect("a UTF-8 path"),
    ]);
    assert!(!ok);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("bad.csv") && err.contains("q_3_m"), "{err}");
    assert!(!nothing.exists());
    // A too short record: what it has and what it needs.
    let short: String = text.lines().take(400).map(|l| format!("{l}\n")).collect();
    std::fs::write(&bad, short).expect("write");
    let (ok, _, err) = sim(&[
        "identify",
        "--from",
        bad.to_str().expect("a UTF-8 path"),
        "--out",
        nothing.to_str().expect("a UTF-8 path"),
    ]);
    assert!(!ok);
    assert!(err.contains("bad.csv"), "{err}");
    assert!(!nothing.exists());
    // A table without its amplitude column: the file and the column.
    let table = dir.join("table.csv");
    let paper =
        std::fs::read_to_string("experiments/data/paper_table2_peak_error.csv").expect("data");
    std::fs::write(&table, paper.replacen("amplitude_mm", "amp", 1)).expect("write");
    let (ok, _, err) = sim(&[
        "identify",
        "--tables",
        table.to_str().expect("a UTF-8 path"),
        "--out",
        nothing.to_str().expect("a UTF-8 path"),
    ]);
    assert!(!ok);
    assert!(
        err.contains("table.csv") && err.contains("amplitude_mm"),
        "{err}"
    );
    assert!(!nothing.exists());
    // Both routes at once, or neither: refused by the command line.
    let (ok, _, _) = sim(&["identify", "--out", nothing.to_str().expect("a UTF-8 path")]);
    assert!(!ok);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn invdyn_refuses_a_duration_it_cannot_count_and_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-invdyn-long-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("forces.csv");
    // 1e16 s at 2500 Hz overflowed the sample count: "wrote 0 samples", exit 0. 1e6 s would run
    // for hours and fill gigabytes.
    for duration in ["1e16s", "1e6s"] {
        let (ok, _, err) = sim(&[
            "invdyn",
            "--axis",
            "z",
            "--amplitude",
            "10mm",
            "--frequency",
            "0.5Hz",
            "--duration",
            duration,
            "--rate",
            "2500Hz",
            "--out",
            out.to_str().expect("a UTF-8 path"),
        ]);
        assert!(!ok, "{duration}: {err}");
        assert!(
            err.contains("samples") && err.contains("shorten the duration"),
            "{err}"
        );
        assert!(!out.exists());
    }
    // `sim run` says it once (the refusal was printed twice, as message and as its source); a run
    // this long is refused by its tick limit before its motion is walked.
    let (ok, _, err) = sim(&["run", "--controller", "native:pid", "--duration", "1e9s"]);
    assert!(!ok);
    assert_eq!(err.matches("the run is too long").count(), 1, "{err}");
    assert!(err.contains("shorten the run"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn arm_and_interface_are_refused_off_the_rig() {
    for extra in [&["--arm"][..], &["--interface", "eth0"][..]] {
        let mut args = vec!["run", "--controller", "native:pid", "--duration", "0.1s"];
        args.extend_from_slice(extra);
        let (ok, _, err) = sim(&args);
        assert!(!ok, "{extra:?} accepted");
        assert!(
            err.contains(extra[0]) && err.contains("--backend ethercat"),
            "{err}"
        );
    }
    let (ok, _, err) = sim(&["exp", "experiments/feedforward.rhai", "--arm", "--dry-run"]);
    assert!(!ok);
    assert!(
        err.contains("--arm") && err.contains("--backend ethercat"),
        "{err}"
    );
    // The drives' cycle: a usage error before anything runs (the run stopped at t = 0 before),
    // and the dry run of an experiment refuses its points.
    let (ok, out, err) = sim(&[
        "run",
        "--backend",
        "emulated",
        "--controller",
        "native:pid",
        "--duration",
        "0.1s",
    ]);
    assert!(!ok);
    assert!(
        err.contains("--period") && err.contains("62.5 us") && err.contains("400 us"),
        "{err}"
    );
    assert!(!out.contains("slider"), "it ran: {out}");
    let (ok, out, err) = sim(&[
        "exp",
        "experiments/feedforward.rhai",
        "--backend",
        "emulated",
        "--dry-run",
    ]);
    assert!(!ok);
    assert!(
        out.contains("servo period for the emulated drives") && err.contains("cannot run"),
        "{out}{err}"
    );
}

/// Work nothing bounded (issue 15, item 11): a servo period of 1 ns, a hold of 1e30 s, a run of
/// 2.75e6 ticks (1,100 s at 0.4 ms) and an experiment of 11,000 points each ran for hours or
/// filled memory; each is refused at once with the numbers, and a limit raised on purpose lets
/// the same work through its check. Nothing is written.
#[test]
fn unbounded_work_is_refused_before_it_starts() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-work-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let out = dir.join("o");
    let out_s = out.to_str().expect("utf-8");
    for (args, why) in [
        (
            &["--period", "1e-9s"][..],
            "expected a servo period from 10 us to 10 ms",
        ),
        (&["--period", "1s"][..], "found 1 s"),
        (&["--hold", "1e30s"][..], "1.000e30 s of hold"),
        (
            &["--hold", "1000s", "--duration", "100s"][..],
            "2.750e6 ticks",
        ),
    ] {
        let mut all = vec!["run", "--controller", "native:pid", "--out", out_s];
        all.extend(args);
        let (ok, _, err) = sim(&all);
        assert!(!ok && err.contains(why), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: nothing written");
    }
    // The experiment: 11 x 1000 points against the 10,000 limit, refused before a point is built.
    std::fs::create_dir_all(&dir).expect("scratch");
    let exp = dir.join("big.rhai");
    std::fs::write(
        &exp,
        r#"fn experiment() {
  let seeds = [];
  for i in 0..1000 { seeds.push(i); }
  #{ name: "big", motion: #{ axis: "z", amplitude_mm: 10.0, frequency_hz: 0.5, cycles: 1.0 },
     controllers: [#{ label: "pid", script: "native:pid" }],
     sweep: #{ seed: seeds, "motion.amplitude_mm": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0] } }
}
"#,
    )
    .expect("experiment");
    let exp_s = exp.to_str().expect("utf-8");
    let (ok, _, err) = sim(&["exp", exp_s, "--dry-run"]);
    assert!(
        !ok && err.contains("11000 points") && err.contains("`max_points`"),
        "{err}"
    );
    // Raised on purpose, the count passes, and the check goes on to the points, whose tick limit
    // (lowered to 100 here) refuses each with its numbers.
    let (ok, out_text, err) = sim(&[
        "exp",
        exp_s,
        "--dry-run",
        "--set",
        "max_points=11000",
        "--set",
        "sweep.seed=[0]",
        "--set",
        "max_ticks=100",
    ]);
    assert!(!ok, "{out_text}");
    assert!(
        out_text.contains("the run is too long") && out_text.contains("the limit is 100 ticks"),
        "{out_text}\n{err}"
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// Two runs into one output folder (issue 15, item 7): the second is refused while the first
/// writes, naming the first (its pid and command); `sim run --out` and `sim merge` take the same
/// lock. After the first has finished, the folder is free again.
#[test]
fn a_second_run_into_a_folder_being_written_is_refused() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-lock-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let out_s = dir.to_str().expect("utf-8").to_string();
    let first = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args([
            "exp",
            "experiments/feedforward.rhai",
            "--out",
            &out_s,
            "--set",
            "motion.cycles=2",
            "--set",
            "plant=reduced",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("first run");
    // Wait until the first holds the folder (its lock file names it).
    let lock = dir.join(".sim-lock");
    let pid = format!("pid {}", first.id());
    let t0 = std::time::Instant::now();
    while !std::fs::read_to_string(&lock).is_ok_and(|t| t.contains(&pid)) {
        assert!(
            t0.elapsed().as_secs() < 60,
            "the first run never took the folder"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let (ok, _, err) = sim(&["exp", "experiments/feedforward.rhai", "--out", &out_s]);
    assert!(!ok, "{err}");
    assert!(
        err.contains("is being written by another run")
            && err.contains(&pid)
            && err.contains("experiments/feedforward.rhai"),
        "{err}"
    );
    let (ok, _, err) = sim(&[
        "run",
        "--controller",
        "native:pid",
        "--duration",
        "0.1s",
        "--out",
        &out_s,
    ]);
    assert!(!ok && err.contains("being written by another run"), "{err}");
    let mut first = first;
    assert!(first.wait().expect("first run").success());
    let (ok, _, err) = sim(&[
        "run",
        "--controller",
        "native:pid",
        "--duration",
        "0.1s",
        "--hold",
        "0.1s",
        "--out",
        &out_s,
        "--no-figures",
    ]);
    assert!(ok, "free again: {err}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// Messages (issue 15, item 14): `nanmm` said "found ``"; a NaN in an experiment read as a
/// missing field ("a translation takes amplitude_mm"); an error whose message holds its cause was
/// followed by the cause again (`--rerun` into a file's place printed it twice).
#[test]
fn messages_say_what_is_wrong_once() {
    for bad in ["nanmm", "NaNmm", "infmm"] {
        let (ok, _, err) = sim(&["run", "--amplitude", bad]);
        assert!(
            !ok && err.contains("found a NaN or an infinity"),
            "{bad}: {err}"
        );
    }
    let dir = std::env::temp_dir().join(format!("sim-e2e-msg-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("scratch");
    let exp = dir.join("nan.rhai");
    std::fs::write(
        &exp,
        "fn experiment() { #{ name: \"nan\", motion: #{ axis: \"z\", amplitude_mm: 0.0 / 0.0, frequency_hz: 1.0, cycles: 1.0 }, controllers: [#{ label: \"pid\", script: \"native:pid\" }] } }\n",
    )
    .expect("experiment");
    let (ok, _, err) = sim(&["exp", exp.to_str().expect("utf-8"), "--dry-run"]);
    assert!(
        !ok && err.contains("`motion.amplitude_mm` is NaN: expected a finite number"),
        "{err}"
    );
    // A file where the recording's folder should be.
    let file = dir.join("a-file");
    std::fs::write(&file, "x").expect("file");
    let rrd = file.join("run.rrd");
    let (ok, _, err) = sim(&[
        "run",
        "--controller",
        "native:pid",
        "--duration",
        "0.1s",
        "--hold",
        "0s",
        "--rerun",
        rrd.to_str().expect("utf-8"),
    ]);
    assert!(!ok, "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("error:"))
        .expect("an error line");
    assert_eq!(line.matches("os error").count(), 1, "{line}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// What the dry run approves, the run accepts, and nothing is ignored (issue 15, items 5 and 8):
/// a misspelt `params.NAME` in `--set` or in a sweep changed nothing and exited 0; `hold_s: -1`
/// passed the dry run and failed at once when run. Each is refused with the name or the value.
#[test]
fn misspelt_parameters_and_what_a_run_refuses_are_refused_by_the_dry_run() {
    let (ok, _, err) = sim(&[
        "exp",
        "experiments/feedforward.rhai",
        "--dry-run",
        "--set",
        "params.kp_n_per_mm=1",
    ]);
    assert!(
        !ok && err.contains("--set params.kp_n_per_mm: no controller of this experiment declares a parameter `kp_n_per_mm`")
            && err.contains("kp_n_per_m,"),
        "{err}"
    );
    let (ok, _, err) = sim(&[
        "exp",
        "experiments/controllers.rhai",
        "--dry-run",
        "--set",
        "sweep.params.integral_limt_n=[10, 20]",
    ]);
    assert!(
        !ok && err.contains("field `sweep.params.integral_limt_n`"),
        "{err}"
    );
    // Spelt right, it is taken.
    let (ok, _, err) = sim(&[
        "exp",
        "experiments/feedforward.rhai",
        "--dry-run",
        "--set",
        "params.kp_n_per_m=1e5",
    ]);
    assert!(ok, "{err}");
    for (set, why) in [
        (
            "hold_s=-1",
            "hold: expected zero or a positive time in s, found -1",
        ),
        ("max_ticks=10", "the limit is 10 ticks"),
    ] {
        let (ok, out, _) = sim(&[
            "exp",
            "experiments/feedforward.rhai",
            "--dry-run",
            "--set",
            set,
        ]);
        assert!(
            !ok && out.contains("FAIL") && out.contains(why),
            "{set}: {out}"
        );
    }
    // A SPLINE1 segment of no time: the experiment's and `sim run`'s refusal is the same rule.
    let (ok, out, _) = sim(&[
        "exp",
        "experiments/controllers.rhai",
        "--dry-run",
        "--set",
        "trajectory=spline1",
        "--set",
        "segment_ms=0",
    ]);
    let why = "the SPLINE1 segment time (--segment, or segment_ms in an experiment): expected a positive time, found 0 s";
    assert!(!ok && out.contains("FAIL") && out.contains(why), "{out}");
    let (ok, _, err) = sim(&[
        "run",
        "--trajectory",
        "spline1",
        "--segment",
        "0ms",
        "--duration",
        "0.1s",
    ]);
    assert!(!ok && err.contains(why), "{err}");
}

/// A run whose command saturates the drives on every tick exited 0 without a word (issue 16): it
/// warns, naming the slider and the share of ticks; a run that does not saturate says nothing.
#[test]
fn a_run_that_saturates_the_drives_warns() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-sat-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("scratch");
    let script = dir.join("dither.rhai");
    // Holds the platform on the model's force and adds +-150 N every other tick, while the
    // platform moves by micrometres. The stiff damping answers the dither: the commands settle at
    // +202 N and -91 N, so every other command is past the chain's 108.75 N: half the ticks.
    std::fs::write(
        &script,
        r#"fn params() { #{} }
fn init(p) { #{ model: model(), k: 0 } }
fn step(obs, p) {
    let r = obs.reference;
    let f = this.model.inverse_dynamics(r.pose, r.twist, r.accel)
        + (r.q_m - obs.q_m) * 2.0e5 - obs.q_dot_m_per_s * 2.0e3;
    this.k += 1;
    let d = if this.k % 2 == 0 { 150.0 } else { -150.0 };
    let v = zeros();
    for i in 0..6 { v[i] = d; }
    command(f + v, zeros())
}
"#,
    )
    .expect("script");
    let args = |c: &str| {
        vec![
            "run".to_string(),
            "--controller".into(),
            c.into(),
            "--duration".into(),
            "0.2s".into(),
            "--hold".into(),
            "0.1s".into(),
        ]
    };
    let run = |c: &str| {
        let a = args(c);
        sim(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let (ok, _, err) = run(script.to_str().expect("utf-8"));
    assert!(ok, "{err}");
    assert_eq!(err.matches("warning: slider").count(), 6, "{err}");
    assert!(
        err.contains("limited its current on 50 % of the measured ticks (250 of 500)"),
        "{err}"
    );
    let (ok, _, err) = run("native:pid");
    assert!(ok && !err.contains("warning"), "{err}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn a_successful_run_with_figures_keeps_stderr_clean_without_a_display() {
    // As on CI, Slurm or under nohup: no session, so Mesa's Vulkan device-select layer would
    // print "XDG_RUNTIME_DIR is invalid" twice while the figures are drawn.
    let dir = std::env::temp_dir().join(format!("sim-e2e-quiet-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(["run", "--controller", "native:pid", "--hold", "0.1s"])
        .args(["--duration", "0.2s", "--out", dir.to_str().expect("utf-8")])
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .env_remove("WGPU_BACKEND")
        .output()
        .expect("run sim");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("wrote 4 figures"), "{stdout}");
    assert_eq!(stderr, "", "a successful run says nothing on stderr");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// Runs `sim` in `cwd`.
fn sim_in(cwd: &std::path::Path, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run sim");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The first slider's peak following error from `sim run`'s table, as printed.
fn first_peak(stdout: &str) -> String {
    stdout
        .lines()
        .find(|l| l.trim_start().starts_with("1 "))
        .and_then(|l| l.split_whitespace().nth(1))
        .unwrap_or_else(|| panic!("no slider row in {stdout}"))
        .to_string()
}

#[test]
fn a_local_copy_of_a_shipped_file_is_what_runs_and_every_run_says_which() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = std::env::temp_dir().join(format!("sim-e2e-local-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    for sub in ["scripts", "assets/rigs"] {
        std::fs::create_dir_all(dir.join(sub)).expect("scratch");
    }
    let short = ["run", "--hold", "0.1s", "--duration", "0.2s"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = short.iter().chain(extra).copied().collect();
        sim_in(&dir, &args)
    };
    // Nothing local: the built-in copies, and the run says so for each kind of file.
    let (ok, builtin, err) = run(&[]);
    assert!(ok, "{err}");
    assert!(
        builtin.contains(
            "files: controller scripts/pid.rhai (built in), platform assets/platform.toml \
             (built in), rig assets/rigs/ideal.toml (built in), instruments \
             assets/instruments.toml (built in)"
        ),
        "{builtin}"
    );
    // A student edits scripts/pid.rhai (a 20 Hz loop): `--controller pid` runs the edit.
    let pid = std::fs::read_to_string(format!("{root}/scripts/pid.rhai")).expect("pid.rhai");
    let bandwidth = "let w = 2.0 * PI() * 40.0;";
    assert!(pid.contains(bandwidth), "the edit below needs {bandwidth}");
    let edited = pid.replace(bandwidth, "let w = 2.0 * PI() * 20.0;");
    std::fs::write(dir.join("scripts/pid.rhai"), edited).expect("edit");
    let (ok, local, err) = run(&[]);
    assert!(ok, "{err}");
    assert!(
        local.contains("files: controller scripts/pid.rhai, "),
        "{local}"
    );
    assert_ne!(first_peak(&local), first_peak(&builtin), "the edit ran");
    // builtin: takes the shipped copy back, whatever is local.
    let (ok, forced, err) = run(&["--controller", "builtin:pid"]);
    assert!(ok, "{err}");
    assert!(
        forced.contains("controller scripts/pid.rhai (built in)"),
        "{forced}"
    );
    assert_eq!(first_peak(&forced), first_peak(&builtin));
    // The platform, a rig and the instruments follow the same rule.
    for (from, to) in [
        ("assets/platform.toml", "assets/platform.toml"),
        ("assets/rigs/ideal.toml", "assets/rigs/ideal.toml"),
        ("assets/instruments.toml", "assets/instruments.toml"),
    ] {
        std::fs::copy(format!("{root}/{from}"), dir.join(to)).expect("copy");
    }
    let (ok, files, err) = run(&["--controller", "builtin:pid"]);
    assert!(ok, "{err}");
    assert!(
        files.contains(
            "files: controller scripts/pid.rhai (built in), platform assets/platform.toml, rig \
             assets/rigs/ideal.toml, instruments assets/instruments.toml\n"
        ),
        "{files}"
    );
    assert_eq!(first_peak(&files), first_peak(&builtin), "identical copies");
    // A broken local rig is refused with its path, not passed over for the built-in one.
    std::fs::write(
        dir.join("assets/rigs/ideal.toml"),
        "[slider]\nmoving_mass_kg = -1\n",
    )
    .expect("break");
    let (ok, _, err) = run(&[]);
    assert!(!ok);
    assert!(err.contains("assets/rigs/ideal.toml"), "{err}");
    let (ok, _, err) = run(&["--rig", "builtin:ideal"]);
    assert!(ok, "{err}");
    std::fs::remove_file(dir.join("assets/rigs/ideal.toml")).expect("unbreak");
    // An experiment names its controllers' files before it runs.
    let (ok, out, err) = sim_in(
        &dir,
        &[
            "exp",
            &format!("{root}/experiments/controllers.rhai"),
            "--dry-run",
        ],
    );
    assert!(ok, "{err}");
    assert!(out.contains("pid = scripts/pid.rhai\n"), "{out}");
    assert!(
        out.contains("feedforward = scripts/feedforward.rhai (built in)"),
        "{out}"
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// Standard output under `--json` is one JSON document; the human text is on standard error.
fn json_of(args: &[&str]) -> (serde_json::Value, String) {
    let (ok, out, err) = sim(args);
    assert!(ok, "{args:?}: {err}");
    let v = serde_json::from_str(&out)
        .unwrap_or_else(|e| panic!("{args:?}: stdout is not one JSON document ({e}): {out}"));
    (v, err)
}

#[test]
fn json_outputs_parse_back_with_the_numbers_the_text_gives() {
    let (v, err) = json_of(&[
        "run",
        "--json",
        "--controller",
        "native:pid",
        "--hold",
        "0.1s",
        "--duration",
        "0.2s",
    ]);
    let s = &v["summary"];
    assert_eq!(s["status"], "completed");
    assert_eq!(s["schema_version"], 2);
    assert_eq!(s["motion"]["sines"][0]["axis"], "z");
    assert_eq!(s["motion"]["sines"][0]["amplitude"], 0.01);
    assert_eq!(s["backend"]["kind"], "sim");
    assert_eq!(s["sliders"].as_array().map(Vec::len), Some(6));
    // The table on stderr says the same peak (printed in um with three decimals).
    let row = err
        .lines()
        .find(|l| l.trim_start().starts_with("1 "))
        .unwrap_or_else(|| panic!("the human table goes to stderr: {err}"));
    let printed: f64 = row
        .split_whitespace()
        .nth(1)
        .expect("peak")
        .parse()
        .expect("um");
    let peak_um = s["sliders"][0]["peak_error_m"].as_f64().expect("number") * 1e6;
    assert!(
        (printed - peak_um).abs() <= 0.0005 + 1e-12,
        "{printed} against {peak_um}"
    );

    let (v, _) = json_of(&["check", "--json"]);
    assert_eq!(v["ranges"].as_array().map(Vec::len), Some(6));
    // README: 9.463 N per slider at home without payload, 18.562 N with the rated 5 kg.
    let f0 = v["static_forces_n"]["no_payload"][0]
        .as_f64()
        .expect("number");
    let f5 = v["static_forces_n"]["rated_payload"][0]
        .as_f64()
        .expect("number");
    assert!(
        (f0 - 9.463).abs() < 5e-4 && (f5 - 18.562).abs() < 5e-4,
        "{f0} {f5}"
    );

    let (v, _) = json_of(&["bench", "--json", "--seconds", "0.05"]);
    let names: Vec<&str> = v["measurements"]
        .as_array()
        .expect("measurements")
        .iter()
        .map(|m| m["name"].as_str().expect("name"))
        .collect();
    for n in [
        "inverse_kinematics",
        "plant_rapier",
        "plant_reduced",
        "closed_loop_pid",
    ] {
        assert!(names.contains(&n), "{n} in {names:?}");
    }

    let dir = std::env::temp_dir().join(format!("sim-e2e-json-{}", std::process::id()));
    let (v, _) = json_of(&[
        "exp",
        "experiments/feedforward.rhai",
        "--json",
        "--no-figures",
        "--set",
        "motion.cycles=1",
        "--set",
        "sweep.motion.amplitude_mm=[10]",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    let on_disk: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("results.json")).expect("results.json"),
    )
    .expect("json");
    assert_eq!(v["results"], on_disk, "the document is results.json");
    std::fs::remove_dir_all(&dir).expect("clean up");

    // A command without a JSON output says so instead of printing something else.
    let (ok, out, err) = sim(&["invdyn", "--json"]);
    assert!(!ok && out.is_empty(), "{out}");
    assert!(err.contains("sim invdyn (its output is CSV"), "{err}");
}

#[test]
fn every_command_takes_the_platform_as_a_flag() {
    let (ok, positional, err) = sim(&["check", "assets/platform.toml"]);
    assert!(ok, "{err}");
    let (ok, flag, err) = sim(&["check", "--platform", "assets/platform.toml"]);
    assert!(ok, "{err}");
    assert_eq!(positional, flag);
    let (ok, _, err) = sim(&["check", "assets/platform.toml", "--platform", "other.toml"]);
    assert!(!ok && err.contains("cannot be used with"), "{err}");
    // sim exp: every point's platform, as --set platform=FILE; a missing file is named.
    let (ok, out, err) = sim(&[
        "exp",
        "experiments/controllers.rhai",
        "--platform",
        "assets/platform.toml",
        "--dry-run",
    ]);
    assert!(ok && out.contains("all points can run"), "{out}{err}");
    let (ok, out, _) = sim(&[
        "exp",
        "experiments/controllers.rhai",
        "--platform",
        "no-such-platform.toml",
        "--dry-run",
    ]);
    assert!(
        !ok && out.contains("no-such-platform.toml: No such file"),
        "{out}"
    );
}

#[test]
fn a_closed_standard_output_stops_the_printing_not_the_work() {
    // `sim exp ... | head -3`: the reader goes away after a few lines; the experiment still
    // writes its results, report and figures' data, and succeeds.
    let dir = std::env::temp_dir().join(format!("sim-e2e-pipe-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(["exp", "experiments/feedforward.rhai", "--no-figures"])
        .args([
            "--set",
            "motion.cycles=1",
            "--set",
            "sweep.motion.amplitude_mm=[10]",
        ])
        .args(["--out", dir.to_str().expect("utf-8")])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("run sim");
    drop(child.stdout.take());
    let status = child.wait().expect("waits");
    assert!(status.success(), "{status}");
    for f in ["results.json", "summary.csv", "report.md"] {
        assert!(dir.join(f).exists(), "{f} was not written");
    }
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn an_experiment_draws_positions_and_currents_with_the_limit() {
    let dir = std::env::temp_dir().join(format!("sim-e2e-series-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let figures = r#"figures=[{"kind":"series","title":"Positions","y":"position","where":{"controller":"PMAC"}},{"kind":"series","title":"Currents","y":"current","where":{"controller":"PMAC"}}]"#;
    let (ok, out, err) = sim(&[
        "exp",
        "experiments/feedforward.rhai",
        "--set",
        "motion.cycles=1",
        "--set",
        "sweep.motion.amplitude_mm=[10]",
        "--set",
        figures,
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    assert!(ok, "{out}{err}");
    let rows = |file: &str, series: &str| -> Vec<f64> {
        std::fs::read_to_string(dir.join("figures").join(file))
            .expect("the figure's data")
            .lines()
            .filter(|r| r.starts_with(&format!("slider 1,{series},")))
            .map(|r| r.split(',').nth(5).expect("y").parse().expect("number"))
            .collect()
    };
    // Reference and measured position in mm: the 10 mm motion on top of the home position, the
    // PMAC's millimetre of following error between them.
    let reference = rows("01-positions.csv", "PMAC: reference");
    let measured = rows("01-positions.csv", "PMAC: measured");
    let span = |v: &[f64]| {
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    assert!(reference.len() > 100 && measured.len() > 100);
    assert!(
        span(&reference) > 5.0 && span(&measured) > 5.0,
        "{} {}",
        span(&reference),
        span(&measured)
    );
    // Currents, and the chain's limit drawn at +-10 V x 0.145 A/V = 1.45 A, outside them all.
    let current = rows("02-currents.csv", "PMAC");
    let limit = rows("02-currents.csv", "limit: 1.45 A");
    assert!(!current.is_empty() && limit.len() == 4, "{limit:?}");
    assert!(
        limit.iter().all(|v| (v.abs() - 1.45).abs() < 1e-12),
        "{limit:?}"
    );
    assert!(
        current.iter().all(|c| c.abs() < 1.45),
        "the currents stay inside the limit"
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// The recording read back with rerun's Python SDK, as the README shows it, against the table
/// of docs/outputs.md and the run's timeseries.csv (tests/python/read_recording.py says how).
/// It needs a Python with rerun-sdk 0.36 and pandas, named by SIM_PYTHON: `.ci/run` installs one
/// into a virtual environment beside the build. Without SIM_PYTHON it says so and checks nothing
/// (the Rust reader's test, engine/rerun/tests/recording.rs, holds the same table either way).
#[test]
fn a_recording_reads_back_in_python_as_documented() {
    let Some(python) = std::env::var_os("SIM_PYTHON") else {
        eprintln!("skipped: SIM_PYTHON names no Python with rerun-sdk (see .ci/run)");
        return;
    };
    let dir = std::env::temp_dir().join(format!("sim-e2e-python-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let rrd = dir.join("run.rrd");
    let (ok, _, err) = sim(&[
        "run",
        "--duration",
        "0.5s",
        "--no-figures",
        "--out",
        dir.to_str().expect("utf-8 path"),
        "--rerun",
        rrd.to_str().expect("utf-8 path"),
    ]);
    assert!(ok, "{err}");
    let out = Command::new(&python)
        .arg("tests/python/read_recording.py")
        .arg(&rrd)
        .arg(dir.join("timeseries.csv"))
        .arg("docs/outputs.md")
        .output()
        .expect("SIM_PYTHON runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 26 entities (4 per slider, the accelerometer, the interferometer), every row checked.
    assert!(stdout.starts_with("26 entities"), "{stdout}");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// The options that put a run on the emulated wire, armed, in lockstep.
const LOCKSTEP_WIRE: [&str; 6] = [
    "--backend",
    "ethercat",
    "--interface",
    "emulated",
    "--arm",
    "--lockstep",
];

/// The runs of the lockstep test: its scratch folder and the gate folder the runs share.
struct LockstepRuns {
    dir: std::path::PathBuf,
    gate: String,
}

impl LockstepRuns {
    fn new() -> LockstepRuns {
        let dir = std::env::temp_dir().join(format!("sim-cli-lockstep-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        let gate = dir.join("gate").display().to_string();
        LockstepRuns { dir, gate }
    }

    /// A short PID-style run of `controller` on the reduced plant at 0.5 ms, its gate here.
    fn common(&self, controller: &str) -> Vec<String> {
        [
            "run",
            "--controller",
            controller,
            "--plant",
            "reduced",
            "--period",
            "0.5ms",
            "--duration",
            "0.5s",
            "--hold",
            "0.2s",
            "--no-figures",
            "--gate",
            &self.gate,
        ]
        .map(String::from)
        .to_vec()
    }

    /// `sim` with the common options, `extra`, and its record in the folder `out`.
    fn run(&self, controller: &str, extra: &[&str], out: &str) -> (bool, String, String) {
        let mut a = self.common(controller);
        a.extend(extra.iter().map(|s| s.to_string()));
        a.extend(["--out".into(), self.dir.join(out).display().to_string()]);
        sim(&a.iter().map(String::as_str).collect::<Vec<_>>())
    }

    /// The file `f` of the record in `out`.
    fn read(&self, out: &str, f: &str) -> String {
        std::fs::read_to_string(self.dir.join(out).join(f)).expect(f)
    }

    /// The record without the instruments' columns: on the wire the rig is behind the segment,
    /// and its interferometer and accelerometer are not read (NaN).
    fn without_instruments(&self, out: &str) -> Vec<String> {
        let csv = self.read(out, "timeseries.csv");
        let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
        let keep: Vec<usize> = (0..header.len())
            .filter(|&i| {
                !header[i].starts_with("interferometer") && !header[i].starts_with("accelerometer")
            })
            .collect();
        csv.lines()
            .map(|l| {
                let cells: Vec<&str> = l.split(',').collect();
                keep.iter().map(|&i| cells[i]).collect::<Vec<_>>().join(",")
            })
            .collect()
    }
}

/// `--lockstep` on the emulated wire: the segment's time advances one cycle per exchange, so an
/// armed run cannot stop on the host's scheduling (here it must complete), two runs write the
/// same record byte for byte, and the following errors are those of `--backend emulated` at the
/// same cycle within what the wire adds. The wire adds one cycle of measurement latency (the
/// LRW reads the inputs the drives latched before it, as a real segment does) and a few more
/// cycles of sag before the drives are enabled; with the per-mille rounding's own noise, about
/// 0.04 um RMS of error (drive_faults.rs derives it), 0.05 um bounds the difference of the RMS
/// errors. Lockstep is refused off the emulated segment.
#[test]
fn a_lockstep_run_on_the_emulated_wire_is_deterministic_and_matches_the_emulated_drives() {
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let runs = LockstepRuns::new();
    let with = |controller: &str, extra: &[&str], out: &str| runs.run(controller, extra, out);
    let wire = LOCKSTEP_WIRE;
    let read = |out: &str, f: &str| runs.read(out, f);
    let without_instruments = |out: &str| runs.without_instruments(out);
    // Every shipped script: the wire in lockstep and the process image (`--backend emulated`)
    // write the same record, sample for sample: both read inputs one cycle old, quantise to the
    // same per mille, and start the run when the drives take the parked rig. The PMAC law with the
    // paper's feedforward, as the paper ran it.
    for (controller, set) in [
        ("pid", None),
        ("feedforward", None),
        ("fuzzy_smc", None),
        ("computed_torque", None),
        ("pmac", Some("feedforward=paper")),
    ] {
        let extra = |base: &[&'static str]| {
            let mut a = base.to_vec();
            if let Some(s) = set {
                a.extend(["--set", s]);
            }
            a
        };
        let (ok, _, err) = with(
            controller,
            &extra(&["--backend", "emulated"]),
            &format!("{controller}-drives"),
        );
        assert!(ok, "{controller}: {err}");
        let (ok, stdout, err) = with(controller, &extra(&wire), &format!("{controller}-wire"));
        assert!(
            ok && stdout.contains("in lockstep"),
            "{controller}: {stdout}{err}"
        );
        let (a, b) = (
            without_instruments(&format!("{controller}-drives")),
            without_instruments(&format!("{controller}-wire")),
        );
        assert!(
            a.len() > 1000 && a.len() == b.len(),
            "{controller}: {} against {} rows",
            a.len(),
            b.len()
        );
        if let Some(k) = (0..a.len()).find(|&k| a[k] != b[k]) {
            panic!("{controller}: line {} differs:\n{}\n{}", k + 1, a[k], b[k]);
        }
    }
    // At its defaults (very weak, no feedforward) the PMAC law lets the platform sag past the
    // supervisor's following-error limit as the drives take it: its rehearsal on the emulated
    // drives trips, and so the gate refuses to arm it on the wire, with a runnable rehearsal.
    let (ok, _, err) = with("pmac", &["--backend", "emulated"], "pmac-defaults");
    assert!(!ok && err.contains("following error"), "{err}");
    let (ok, _, err) = with("pmac", &wire, "pmac-defaults-wire");
    assert!(
        !ok && err.contains("refused to arm") && err.contains("the simulated run failed"),
        "{err}"
    );
    let rehearsal = err
        .split("run it in simulation first: ")
        .nth(1)
        .expect("a rehearsal");
    assert!(
        !rehearsal.contains("--lockstep")
            && !rehearsal.contains("--arm")
            && rehearsal.contains("--backend emulated"),
        "the rehearsal must be a command the simulation accepts: {rehearsal}"
    );
    // Deterministic: a second run on the wire writes the same file.
    let (ok, _, err) = with("pid", &wire, "again");
    assert!(ok, "{err}");
    assert_eq!(
        read("pid-wire", "timeseries.csv"),
        read("again", "timeseries.csv")
    );
    // --json on the rig path: the armed run's document is its summary, the dry run's says so.
    let mut armed = runs.common("pid");
    armed.extend(wire.iter().map(|s| s.to_string()));
    armed.push("--json".into());
    let (v, _) = json_of(&armed.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(v["summary"]["status"], "completed", "{v}");
    let mut dry = runs.common("pid");
    dry.extend(["--backend", "ethercat", "--interface", "emulated", "--json"].map(String::from));
    let (v, _) = json_of(&dry.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        v["summary"].is_null() && v["dry_run"]["gate"].is_string(),
        "{v}"
    );
    // Refused off the emulated segment.
    let (ok, _, err) = with("pid", &["--backend", "emulated", "--lockstep"], "refused");
    assert!(!ok && err.contains("--lockstep goes only with"), "{err}");
    std::fs::remove_dir_all(&runs.dir).expect("clean up");
}
