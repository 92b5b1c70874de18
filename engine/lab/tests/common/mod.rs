//! Golden snapshots of shipped results: a run's numbers written once to `tests/golden/NAME.json` and
//! compared exactly afterwards, so that a change that moves a number is seen. Regenerate on purpose
//! with `SIM_UPDATE_GOLDEN=1 cargo test --release -p sim-lab`, and say in the commit why they moved.

use serde_json::Value;
use std::path::PathBuf;

/// The folder of the snapshots.
fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Removes what depends on where and with which build the test ran, not on the physics: the
/// experiment file's path (absolute in a test) and the simulator's version.
fn normalise(mut v: Value) -> Value {
    if let Some(map) = v.as_object_mut() {
        if let Some(Value::String(source)) = map.get("source") {
            let name = std::path::Path::new(source)
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            map.insert("source".into(), Value::String(name));
        }
        map.remove("sim_version");
    }
    v
}

/// Compares `value` with the snapshot `name`, exactly (every float to the last bit, as serde_json's
/// float_roundtrip writes it). With `SIM_UPDATE_GOLDEN=1` the snapshot is written instead.
pub fn assert_golden(name: &str, value: &impl serde::Serialize) {
    let value = normalise(serde_json::to_value(value).expect("serialisable"));
    let text = format!(
        "{}\n",
        serde_json::to_string_pretty(&value).expect("serialisable")
    );
    let path = golden_dir().join(format!("{name}.json"));
    if std::env::var_os("SIM_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden_dir()).expect("golden folder");
        std::fs::write(&path, &text).expect("write snapshot");
        return;
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "no snapshot {} ({e}); write it with SIM_UPDATE_GOLDEN=1",
            path.display()
        )
    });
    if expected != text {
        let first = expected
            .lines()
            .zip(text.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b);
        let at = match first {
            Some((k, (a, b))) => format!("line {}: snapshot `{a}`, now `{b}`", k + 1),
            None => format!(
                "lengths differ: {} against {} lines",
                expected.lines().count(),
                text.lines().count()
            ),
        };
        panic!(
            "{name}: the results moved from the golden snapshot {} ({at}). If the change is meant, \
             regenerate with SIM_UPDATE_GOLDEN=1 and give the reason in the commit.",
            path.display()
        );
    }
}
