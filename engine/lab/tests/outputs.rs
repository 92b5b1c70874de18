//! The documentation of the output files (docs/outputs.md) against the writers: each generated
//! table is `sim_lab::schema`'s, and each writer's header is the schema's names.

use sim_lab::schema;
use std::path::PathBuf;

fn doc_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/outputs.md")
}

/// `doc` with the table between `<!-- schema:NAME -->` and the next `<!-- /schema -->` replaced by
/// `table`; none when the marker is missing.
fn with_table(doc: &str, name: &str, table: &str) -> Option<String> {
    let open = format!("<!-- schema:{name} -->\n");
    let start = doc.find(&open)? + open.len();
    let end = start + doc[start..].find("<!-- /schema -->")?;
    Some(format!("{}{table}{}", &doc[..start], &doc[end..]))
}

#[test]
fn the_documented_columns_are_the_written_ones() {
    let path = doc_path();
    let doc = std::fs::read_to_string(&path).expect("docs/outputs.md");
    let mut generated = doc.clone();
    for (name, cols) in schema::tables() {
        generated = with_table(&generated, name, &schema::markdown(&cols))
            .unwrap_or_else(|| panic!("docs/outputs.md has no <!-- schema:{name} --> block"));
    }
    if std::env::var_os("SIM_UPDATE_DOCS").is_some() {
        std::fs::write(&path, &generated).expect("rewrite docs/outputs.md");
        return;
    }
    assert!(
        generated == doc,
        "docs/outputs.md differs from sim_lab::schema: SIM_UPDATE_DOCS=1 cargo test --release -p sim-lab --test outputs"
    );
}

#[test]
fn the_summary_json_fields_are_the_documented_ones() {
    let doc = std::fs::read_to_string(doc_path()).expect("docs/outputs.md");
    let section = doc
        .split("## `summary.json`")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("a summary.json section");
    let spec = common_run();
    let record = sim_lab::run_motion(&spec).expect("runs");
    let json = serde_json::to_value(&record.summary).expect("serialises");
    // Every key the writer emits, nested ones included, is named in the section.
    fn keys(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, v) in m {
                    out.push(k.clone());
                    if k != "parameters" {
                        keys(v, out);
                    }
                }
            }
            serde_json::Value::Array(a) => a.iter().for_each(|v| keys(v, out)),
            _ => {}
        }
    }
    let mut all = Vec::new();
    keys(&json, &mut all);
    for k in all {
        let named = section
            .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .any(|w| w == k);
        assert!(
            named,
            "summary.json writes `{k}`, which docs/outputs.md does not name"
        );
    }
    assert_eq!(
        json["schema_version"],
        serde_json::json!(sim_lab::record::SUMMARY_SCHEMA_VERSION)
    );
    assert!(section.contains(&format!(
        "schema_version: {}",
        sim_lab::record::SUMMARY_SCHEMA_VERSION
    )));
}

fn common_run() -> sim_lab::RunSpec {
    let platform = sim_model::Platform::default_platform().expect("platform");
    let motion = sim_model::Motion::sine(platform.home(), sim_model::Axis::Z, 0.005, 1.0, 0.0);
    let rig = sim_plant::RigConfig::default_for(&platform).expect("rig");
    sim_lab::RunSpec {
        platform: platform.into(),
        motion,
        motion_label: "z 5 mm 1 Hz".into(),
        duration_s: 0.2,
        hold_s: 0.1,
        discard_s: 0.05,
        controller: sim_lab::ControllerChoice::parse("native:pid").expect("native pid"),
        overrides: Vec::new(),
        trajectory: sim_control::plan::Trajectory::Exact,
        rig,
        backend: sim_lab::BackendChoice::Sim,
        max_ticks: sim_lab::run::MAX_TICKS,
    }
}

#[test]
fn the_time_series_has_the_schema_s_columns_and_marks_each_part_of_the_run() {
    let record = sim_lab::run_motion(&common_run()).expect("runs");
    let csv = record.csv();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header, schema::names(&schema::timeseries()));
    let phase = header.iter().position(|h| *h == "phase").expect("phase");
    let time = header.iter().position(|h| *h == "time_s").expect("time");
    let mut seen = Vec::new();
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), header.len(), "{line}");
        let t: f64 = fields[time].parse().expect("time");
        let expected = if t < 0.1 - 1e-9 {
            "hold"
        } else if t < 0.15 - 1e-9 {
            "discard"
        } else {
            "measure"
        };
        assert_eq!(fields[phase], expected, "at t = {t}");
        if seen.last() != Some(&fields[phase]) {
            seen.push(fields[phase]);
        }
    }
    assert_eq!(seen, ["hold", "discard", "measure"]);
    // The measured rows are the window the summary's figures cover.
    let measured = csv.lines().filter(|l| l.contains(",measure,")).count();
    let window = sim_lab::record::measured(&record.samples, record.summary.window_s[0]).count();
    assert_eq!(measured, window);
}

#[test]
fn summary_csv_quotes_what_needs_it_and_has_the_schema_s_columns() {
    use sim_lab::experiment::{PointResult, Results};
    let record = sim_lab::run_motion(&common_run()).expect("runs");
    let mut values = std::collections::BTreeMap::new();
    values.insert(
        "controller".to_string(),
        serde_json::json!("PID, \"stiff\" (40 Hz)"),
    );
    let point = PointResult {
        index: 0,
        values,
        status: sim_lab::RunStatus::Failed,
        error: Some("line 1, col 2: it broke\nsecond line".into()),
        window_s: record.summary.window_s,
        sliders: record.summary.sliders.clone(),
        metrics: [("harmonic_distortion_ratio".to_string(), 0.01)].into(),
    };
    let results = Results {
        schema_version: sim_lab::experiment::RESULTS_SCHEMA_VERSION,
        experiment: "t".into(),
        title: String::new(),
        source: "t.rhai".into(),
        sim_version: "0".into(),
        declaration_hash: "0".into(),
        points_total: 1,
        shard: None,
        points: vec![point],
    };
    let text = results.summary_csv();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let mut expected = vec!["index".to_string(), "controller".into(), "status".into()];
    for q in ["peak_error", "rms_error", "peak_current"] {
        let unit = if q == "peak_current" { "a" } else { "m" };
        expected.extend((1..=6).map(|i| format!("{q}_{i}_{unit}")));
    }
    expected.extend((1..=6).map(|i| format!("current_limit_ticks_{i}")));
    expected.extend(["harmonic_distortion_ratio".to_string(), "error".into()]);
    assert_eq!(header, expected);
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.expect("row")).collect();
    assert_eq!(rows.len(), 1);
    let row = &rows[0];
    // The label and the message come back whole: commas, quotes and the newline kept.
    assert_eq!(&row[1], "PID, \"stiff\" (40 Hz)");
    assert_eq!(
        &row[header.len() - 1],
        "line 1, col 2: it broke\nsecond line"
    );
    let peak_1: f64 = row[3].parse().expect("number");
    assert!((peak_1 - record.summary.sliders[0].peak_error_m).abs() <= 1e-6 * peak_1);
    let ticks_6: usize = row[3 + 23].parse().expect("count");
    assert_eq!(ticks_6, record.summary.sliders[5].current_limit_ticks);
}
