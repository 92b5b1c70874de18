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
