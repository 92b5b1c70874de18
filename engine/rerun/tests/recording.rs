//! Short real runs written to `.rrd` files and read back with rerun's own decoder: the entity tree,
//! the decimated row counts (computed here from the tick times, independently of `decimate`), the
//! values, two runs in one file, a failed run, and the errors a user can meet.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use sim_control::run::Phase;
use sim_lab::{BackendChoice, ControllerChoice, RunRecord, RunSpec, run_motion};
use sim_model::{Axis, Motion, Platform};
use sim_plant::RigConfig;
use sim_rerun::{
    Contents, RecordingOptions, RerunError, RunLogged, create_recording, finish_recording, log_run,
    read_back,
};

/// Motion of the test run (s) and the hold before it (s): short, but long enough for tens of poses.
const DURATION_S: f64 = 0.4;
const HOLD_S: f64 = 0.1;
/// Tick times are accumulated periods; their drift over 10^3 ticks is ~1e-15 s, far below this.
const TICK_TIME_TOLERANCE_S: f64 = 1e-9;
/// Times are stored in whole nanoseconds, so a read-back time is within half of one of the tick's.
const STORED_TIME_TOLERANCE_S: f64 = 0.5e-9;
/// A drawn leg's length against the description's: the encoder's 0.1 um counts, the rapier loop
/// closure (~0.07 um), and f32 coordinates near 1 m (0.06 um per point) sum to well under 1 um.
const LEG_LENGTH_TOLERANCE_M: f64 = 1e-6;

/// The series entities below `<root>/series` and how many lines (values per row) each has.
fn series_entities() -> Vec<(String, usize)> {
    let mut all = Vec::new();
    for n in 1..=6 {
        all.push((format!("slider_{n}/position_mm"), 2));
        all.push((format!("slider_{n}/following_error_um"), 1));
        all.push((format!("slider_{n}/command_n"), 2));
        all.push((format!("slider_{n}/current_a"), 1));
    }
    all.push(("accelerometer_v".into(), 3));
    all.push(("interferometer_mm".into(), 1));
    all
}

/// A folder of its own under the system's temporary folder, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .expect("clock after 1970")
            .as_nanos();
        let dir =
            std::env::temp_dir().join(format!("sim-rerun-{name}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temporary folder");
        TempDir(dir)
    }
    fn path(&self, file: &str) -> PathBuf {
        self.0.join(file)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

/// A real run, as `sim run` builds it: the built-in platform, native PID, a z sine about home.
fn simulate(axis: Axis, amplitude: f64, duration_s: f64, hold_s: f64) -> (Platform, RunRecord) {
    let platform = Platform::default_platform().expect("built-in platform");
    let spec = RunSpec {
        motion: Motion::sine(platform.home(), axis, amplitude, 2.0, 0.0),
        motion_label: format!("{} {amplitude} (SI) 2 Hz phase 0 deg", axis.name()),
        duration_s,
        hold_s,
        discard_s: 0.0,
        controller: ControllerChoice::parse("native:pid").expect("native:pid"),
        overrides: Vec::new(),
        trajectory: Default::default(),
        rig: RigConfig::default_for(&platform).expect("default rig"),
        backend: BackendChoice::Sim,
        max_ticks: sim_lab::run::MAX_TICKS,
        platform: Arc::new(platform.clone()),
    };
    let record = run_motion(&spec).expect("the run starts");
    assert_eq!(
        record.summary.status,
        sim_lab::RunStatus::Completed,
        "{:?}",
        record.summary
    );
    (platform, record)
}

/// The two runs the tests share (simulated once): z 5 mm, and alpha 2 deg (a tilt, so that the
/// rotation convention shows in the legs).
fn runs() -> &'static [(Platform, RunRecord); 2] {
    static RUNS: OnceLock<[(Platform, RunRecord); 2]> = OnceLock::new();
    RUNS.get_or_init(|| {
        [
            simulate(Axis::Z, 0.005, DURATION_S, HOLD_S),
            simulate(Axis::Alpha, 2f64.to_radians(), DURATION_S, HOLD_S),
        ]
    })
}

/// The rows decimation to `rate_hz` must give, from the tick times alone: the ticks are uniform
/// (checked), the grid falls on every m-th tick, m = 1 / (rate * period), and the last tick is
/// added when it is not on the grid.
fn expected_rows(record: &RunRecord, rate_hz: f64) -> usize {
    let period_s = record.summary.servo_period_s;
    let t0 = record.samples[0].time_s;
    for (j, s) in record.samples.iter().enumerate() {
        assert!(
            (s.time_s - t0 - j as f64 * period_s).abs() < TICK_TIME_TOLERANCE_S,
            "tick {j} at {} s",
            s.time_s
        );
    }
    let m = (1.0 / (rate_hz * period_s)).round() as usize;
    assert!(
        (m as f64 * rate_hz * period_s - 1.0).abs() < 1e-9,
        "{rate_hz} Hz is not a whole number of ticks"
    );
    let last = record.samples.len() - 1;
    last / m + 1 + usize::from(!last.is_multiple_of(m))
}

/// The indices of the ticks the test expects at `rate_hz` (same rule as [`expected_rows`]).
fn expected_ticks(record: &RunRecord, rate_hz: f64) -> Vec<usize> {
    let m = (1.0 / (rate_hz * record.summary.servo_period_s)).round() as usize;
    let last = record.samples.len() - 1;
    let mut ticks: Vec<usize> = (0..=last).step_by(m).collect();
    if !last.is_multiple_of(m) {
        ticks.push(last);
    }
    ticks
}

/// Writes `runs` (root, platform, record) into one file and reads it back.
fn write_and_read(
    path: &Path,
    runs: &[(&str, &Platform, &RunRecord)],
    opts: &RecordingOptions,
) -> (Vec<RunLogged>, Contents) {
    let rec = create_recording(path, "sim-rerun test").expect("create the recording");
    let logged = runs
        .iter()
        .map(|(root, platform, record)| log_run(&rec, root, platform, record, opts).expect("log"))
        .collect();
    finish_recording(rec, path).expect("finish the recording");
    (logged, read_back(path).expect("read the recording back"))
}

/// Checks one run's entities and row counts under `root`.
fn check_run(contents: &Contents, root: &str, record: &RunRecord, logged: &RunLogged) {
    let opts = RecordingOptions::default();
    let pose_rows = expected_rows(record, opts.pose_rate_hz);
    let series_rows = expected_rows(record, opts.series_rate_hz);
    assert_eq!(logged.pose_rows, pose_rows);
    assert_eq!(logged.series_rows, series_rows);
    for entity in &logged.entities {
        assert!(contents.entities.contains_key(entity), "{entity} missing");
    }

    let rows = |e: &str| contents.time_rows(&format!("{root}/{e}"));
    let has_static = |e: &str| {
        contents
            .entities
            .get(&format!("{root}/{e}"))
            .is_some_and(|r| r.has_static)
    };
    for e in [
        "world",
        "world/base/outline",
        "world/base/rails",
        "world/base/interferometer",
        "world/base/platform/outline",
        "world/base/platform/joints",
        "world/base/platform/accelerometer",
        "summary",
    ] {
        assert!(has_static(e), "{root}/{e} has no static data");
        assert_eq!(rows(e), 0, "{root}/{e} is static only");
    }
    assert_eq!(rows("world/base/platform"), pose_rows);
    for n in 1..=6 {
        for part in ["sliders", "legs"] {
            let e = format!("world/base/{part}/{n}");
            assert_eq!(rows(&e), pose_rows, "{root}/{e}");
            assert!(has_static(&e), "{root}/{e}: its looks are static");
        }
    }
    for (e, lines) in series_entities() {
        let e = format!("series/{e}");
        assert_eq!(rows(&e), series_rows, "{root}/{e}");
        assert!(has_static(&e), "{root}/{e}: its line names are static");
        let values = contents.scalars(&format!("{root}/{e}"));
        assert!(values.iter().all(|(_, v)| v.len() == lines), "{root}/{e}");
    }
    assert_eq!(
        rows("events"),
        1 + usize::from(record.summary.status.is_failed())
    );
    assert_eq!(rows("events"), logged.events);
}

/// The values read back are the samples': the platform's translation per pose row (f32, as rerun
/// stores transforms) and the following error per series row (f64, exactly).
fn check_values(contents: &Contents, root: &str, platform: &Platform, record: &RunRecord) {
    let opts = RecordingOptions::default();
    let translations = contents.translations(&format!("{root}/world/base/platform"));
    let ticks = expected_ticks(record, opts.pose_rate_hz);
    assert_eq!(translations.len(), ticks.len());
    for ((t, xyz), &k) in translations.iter().zip(&ticks) {
        let s = &record.samples[k];
        assert!(
            (t - s.time_s).abs() <= STORED_TIME_TOLERANCE_S,
            "{t} vs {}",
            s.time_s
        );
        for (c, v) in xyz.iter().enumerate() {
            // Exactly the pose rounded to f32: within half an f32 step, 0.03 um at z = 0.6 m.
            assert_eq!(*v, s.pose[c] as f32, "tick {k} axis {c}");
            let half_ulp_m = f64::from(f32::EPSILON) * 0.5 * s.pose[c].abs();
            assert!((f64::from(*v) - s.pose[c]).abs() <= half_ulp_m);
        }
    }

    // Each leg as drawn, from the slider's ball joint (encoder position) to the platform's (true
    // pose, R = Rz Ry Rx), has the leg's length: the mechanism closes in the picture.
    for n in 1..=6 {
        let legs = contents.line_strips(&format!("{root}/world/base/legs/{n}"));
        assert_eq!(legs.len(), translations.len());
        for (t, strips) in &legs {
            let [a, b] = [strips[0][0], strips[0][1]].map(|p| p.map(f64::from));
            let length_m =
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            assert!(
                (length_m - platform.joints()[n - 1].leg_length_m).abs() < LEG_LENGTH_TOLERANCE_M,
                "{root} leg {n} at {t} s: {length_m} m"
            );
        }
    }

    let ticks = expected_ticks(record, opts.series_rate_hz);
    for n in 1..=6 {
        let errors = contents.scalars(&format!("{root}/series/slider_{n}/following_error_um"));
        assert_eq!(errors.len(), ticks.len());
        for ((t, v), &k) in errors.iter().zip(&ticks) {
            let s = &record.samples[k];
            assert!((t - s.time_s).abs() <= STORED_TIME_TOLERANCE_S);
            assert_eq!(v[0], s.error_m[n - 1] * 1e6, "slider {n} tick {k}");
        }
        let positions = contents.scalars(&format!("{root}/series/slider_{n}/position_mm"));
        let (_, last) = positions.last().expect("positions");
        let s = record.samples.last().expect("samples");
        assert_eq!(last, &vec![s.q_ref_m[n - 1] * 1e3, s.q_m[n - 1] * 1e3]);
    }
}

#[test]
fn two_runs_share_one_file_with_their_scenes_series_and_values() {
    let dir = TempDir::new("two-runs");
    let path = dir.path("runs.rrd");
    let [(p0, r0), (p1, r1)] = runs();
    let (logged, contents) = write_and_read(
        &path,
        &[("run", p0, r0), ("points/p0003", p1, r1)],
        &RecordingOptions::default(),
    );
    check_run(&contents, "run", r0, &logged[0]);
    check_run(&contents, "points/p0003", r1, &logged[1]);
    check_values(&contents, "run", p0, r0);
    check_values(&contents, "points/p0003", p1, r1);
    // 0.5 s at 2500 Hz: 1251 ticks, or one fewer; 50 Hz keeps every 50th and the last.
    assert!(
        (25..=27).contains(&logged[0].pose_rows),
        "{}",
        logged[0].pose_rows
    );
    // The first run moves z by millimetres, the second stays at the home height (tilting).
    let z = |root: &str| -> Vec<f32> {
        contents
            .translations(&format!("{root}/world/base/platform"))
            .iter()
            .map(|(_, xyz)| xyz[2])
            .collect()
    };
    let (z0, z1) = (z("run"), z("points/p0003"));
    let span = |z: &[f32]| {
        z.iter().fold(f32::MIN, |a, &b| a.max(b)) - z.iter().fold(f32::MAX, |a, &b| a.min(b))
    };
    assert!(span(&z0) > 1e-3, "{z0:?}");
    assert!(span(&z1) < 1e-4, "{z1:?}");
}

#[test]
fn other_rates_give_their_own_row_counts() {
    let dir = TempDir::new("rates");
    let path = dir.path("rates.rrd");
    let [(platform, record), _] = runs();
    let opts = RecordingOptions {
        pose_rate_hz: 25.0,
        series_rate_hz: 2500.0,
        ..RecordingOptions::default()
    };
    let (logged, contents) = write_and_read(&path, &[("run", platform, record)], &opts);
    assert_eq!(logged[0].pose_rows, expected_rows(record, 25.0));
    assert_eq!(logged[0].series_rows, record.samples.len());
    assert_eq!(
        contents.time_rows("run/world/base/platform"),
        expected_rows(record, 25.0)
    );
    assert_eq!(
        contents.time_rows("run/series/interferometer_mm"),
        record.samples.len()
    );
}

#[test]
fn a_failed_run_keeps_its_samples_and_marks_the_failure() {
    // A record cut as a failed run leaves it: the control ticks up to the failure, then a
    // ramp-down.
    let [(platform, record), _] = runs();
    let mut failed = record.clone();
    failed.samples.truncate(777);
    for s in &mut failed.samples[700..] {
        s.phase = Phase::RampDown;
    }
    failed.summary.status = sim_lab::RunStatus::Failed;
    failed.summary.error = Some("controller error at t = 0.2800 s (test)".into());
    let dir = TempDir::new("failed");
    let path = dir.path("failed.rrd");
    let (logged, contents) = write_and_read(
        &path,
        &[("run", platform, &failed)],
        &RecordingOptions::default(),
    );
    check_run(&contents, "run", &failed, &logged[0]);
    assert_eq!(logged[0].events, 2);
    // Every tick is there up to the last one of the ramp-down.
    let last = failed.samples.last().expect("samples").time_s;
    let translations = contents.translations("run/world/base/platform");
    let (t, _) = translations.last().expect("poses");
    assert!((t - last).abs() <= STORED_TIME_TOLERANCE_S);
}

#[test]
fn an_unwritable_path_is_a_clear_error() {
    let dir = TempDir::new("unwritable");
    let file = dir.path("a-file");
    std::fs::write(&file, "not a folder").expect("write");
    // A folder that cannot be made: a file is in the way.
    let below_file = file.join("run.rrd");
    let err = create_recording(&below_file, "test").expect_err("a file in the way");
    assert!(matches!(err, RerunError::CreateFolder { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains(&file.display().to_string()), "{msg}");
    assert!(msg.contains("cannot create the folder"), "{msg}");
    // A file that cannot be created: the path is a folder.
    let err = create_recording(&dir.0, "test").expect_err("a folder");
    assert!(matches!(err, RerunError::Create { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!("{}: cannot create the recording", dir.0.display())),
        "{msg}"
    );
}

#[test]
fn reading_something_that_is_not_a_recording_is_a_clear_error() {
    let dir = TempDir::new("not-rrd");
    let missing = dir.path("missing.rrd");
    let err = read_back(&missing).expect_err("missing");
    assert!(matches!(err, RerunError::Open { .. }), "{err:?}");
    assert!(err.to_string().contains("missing.rrd"), "{err}");
    let text = dir.path("text.rrd");
    std::fs::write(&text, "timeseries.csv is not an rrd file\n").expect("write");
    let err = read_back(&text).expect_err("not rrd");
    assert!(matches!(err, RerunError::Decode { .. }), "{err:?}");
    assert!(err.to_string().contains("text.rrd: cannot decode"), "{err}");
}

#[test]
fn a_rate_that_is_not_positive_is_refused() {
    let dir = TempDir::new("rate");
    let path = dir.path("rate.rrd");
    let [(platform, record), _] = runs();
    let rec = create_recording(&path, "test").expect("create");
    for bad in [0.0, -50.0, f64::NAN, f64::INFINITY] {
        let opts = RecordingOptions {
            pose_rate_hz: bad,
            ..RecordingOptions::default()
        };
        let err = log_run(&rec, "run", platform, record, &opts).expect_err("bad rate");
        assert!(
            err.to_string()
                .starts_with("pose_rate_hz: expected a positive rate"),
            "{err}"
        );
    }
    finish_recording(rec, &path).expect("finish");
}

/// Size and write time of the recording of a 4 s run after the CLI's default 1 s hold (printed; run
/// with `--ignored --nocapture`).
#[test]
#[ignore = "a 4 s simulation; a measurement, not a check"]
fn four_second_run_size_and_write_time() {
    let (platform, record) = simulate(Axis::Z, 0.01, 4.0, 1.0);
    let dir = TempDir::new("four-seconds");
    let path = dir.path("run.rrd");
    let start = std::time::Instant::now();
    let rec = create_recording(&path, "4 s").expect("create");
    let logged = log_run(
        &rec,
        "run",
        &platform,
        &record,
        &RecordingOptions::default(),
    )
    .expect("log");
    finish_recording(rec, &path).expect("finish");
    let write_s = start.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&path).expect("metadata").len();
    let start = std::time::Instant::now();
    let contents = read_back(&path).expect("read");
    let read_s = start.elapsed().as_secs_f64();
    println!(
        "4 s run: {} ticks, {} poses, {} series rows, {} entities; {bytes} bytes; \
         written in {write_s:.3} s, read in {read_s:.3} s",
        record.samples.len(),
        logged.pose_rows,
        logged.series_rows,
        contents.entities.len()
    );
}

/// docs/outputs.md's table of the recording names the entities this test finds in a recording
/// (`series_entities`, checked against the file above), each with as many lines as it says.
#[test]
fn the_documented_entities_are_the_recorded_ones() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/outputs.md");
    let text = std::fs::read_to_string(&path).expect("docs/outputs.md");
    let table = text
        .split_once("<!-- recording -->")
        .and_then(|(_, rest)| rest.split_once("<!-- /recording -->"))
        .map(|(table, _)| table)
        .expect("a <!-- recording --> table");
    let mut documented = Vec::new();
    for row in table.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
        let entity = cells[0].split('`').nth(1).expect("`entity`");
        let lines = cells[1].split(',').count();
        let columns = cells[2].matches('`').count() / 2;
        assert_eq!(lines, columns, "{row}: a column per line");
        if cells[0].contains("(i = 1..6)") {
            for i in 1..=6 {
                documented.push((entity.replace("slider_i/", &format!("slider_{i}/")), lines));
            }
        } else {
            documented.push((entity.to_string(), lines));
        }
    }
    documented.sort();
    let mut recorded = series_entities();
    recorded.sort();
    assert_eq!(documented, recorded);
}
