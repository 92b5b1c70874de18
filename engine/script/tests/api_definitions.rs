//! `scripts/api.d.rhai` is the script API as the engine registers it: regenerated on purpose with
//! `SIM_UPDATE_API=1 cargo test -p sim-script --test api_definitions`, never edited by hand, and
//! this test fails when a registration changes without it.

#[test]
fn checked_in_definitions_match_the_registered_api() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scripts/api.d.rhai");
    let generated = sim_script::api_definitions();
    if std::env::var_os("SIM_UPDATE_API").is_some() {
        std::fs::write(path, &generated).expect("write scripts/api.d.rhai");
    }
    let checked_in = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        checked_in == generated,
        "scripts/api.d.rhai is out of date: regenerate it with \
         `SIM_UPDATE_API=1 cargo test -p sim-script --test api_definitions` and review the diff"
    );
    // The API a student reads about is the one the shipped scripts use.
    for f in [
        "fn inverse_dynamics(",
        "fn reference_at(",
        "fn fuzzy_table(",
        "fn command(",
    ] {
        assert!(generated.contains(f), "{f} missing from the definitions");
    }
}

/// Regression: the definitions showed Rust's types where Rhai's were registered implicitly
/// (`fn index$get$(_: Vec6, _: int) -> EvalAltResult>>;`); every declaration now reads in the names
/// a script uses, with indexers and properties written the way a script writes them.
#[test]
fn definitions_use_the_names_a_script_uses() {
    let generated = sim_script::api_definitions();
    let declarations: Vec<&str> = generated
        .lines()
        .filter(|l| !l.trim_start().starts_with("//") && !l.trim().is_empty())
        .collect();
    for line in &declarations {
        for rust in [
            "$",
            "EvalAltResult",
            "Result<",
            "f64",
            "i64",
            "FLOAT",
            "INT",
            "Array",
            "Map",
            "?",
            "_:",
            "&",
        ] {
            assert!(!line.contains(rust), "`{rust}` in `{line}`");
        }
    }
    for expected in [
        "index Vec6[i: int] -> float;",
        "index Vec6[i: int] = x: float;",
        "property Observation.q_m: Vec6;",
        "property Reference.pose: Vec6;",
        "fn memberships5(x: float) -> array;",
        "fn model(mass_errors: map) -> Model;",
        "op +(Vec6, Vec6) -> Vec6;",
    ] {
        assert!(
            declarations.contains(&expected),
            "`{expected}` missing:\n{generated}"
        );
    }
}
