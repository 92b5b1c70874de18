//! The plants against the virtual-work model, and against each other (issue 3's measured accuracy).
//! Bounds live in `sim_plant::validate::bounds`, each with where it comes from; `sim validate` prints
//! the same figures.

use sim_model::Platform;
use sim_plant::validate::{
    WeakPd, bounds, compare_plants, paper_motion, six_axis_motion, static_acceleration,
    substep_study, track,
};
use sim_plant::{PlantKind, PlantSettings};

fn platform() -> Platform {
    Platform::default_platform().expect("default platform")
}

#[test]
fn loop_closure_stays_below_a_micrometre() {
    let p = platform();
    let s = PlantSettings::default();
    for amplitude in [0.01, 0.06] {
        let fig = track(
            &p,
            PlantKind::Rapier,
            &s,
            &paper_motion(&p, amplitude),
            4.0,
            Some(WeakPd::default()),
        )
        .expect("run");
        assert!(
            fig.max_closure_gap_m < bounds::CLOSURE_GAP_M,
            "A = {amplitude}: {:e} m",
            fig.max_closure_gap_m
        );
    }
    let fig = track(
        &p,
        PlantKind::Rapier,
        &s,
        &six_axis_motion(&p),
        4.0,
        Some(WeakPd::default()),
    )
    .expect("run");
    assert!(
        fig.max_closure_gap_m < bounds::CLOSURE_GAP_M,
        "six-axis: {:e} m",
        fig.max_closure_gap_m
    );
}

#[test]
fn rapier_follows_the_model_open_loop() {
    let p = platform();
    let s = PlantSettings::default();
    let z = track(
        &p,
        PlantKind::Rapier,
        &s,
        &paper_motion(&p, 0.01),
        0.5,
        None,
    )
    .expect("run");
    assert!(
        z.max_slider_error_m < bounds::OPEN_LOOP_Z_M,
        "z: {:e} m",
        z.max_slider_error_m
    );
    let six = track(&p, PlantKind::Rapier, &s, &six_axis_motion(&p), 0.5, None).expect("run");
    assert!(
        six.max_slider_error_m < bounds::OPEN_LOOP_SIX_AXIS_M,
        "six-axis: {:e} m",
        six.max_slider_error_m
    );
}

/// Rapier integrates to first order: doubling the substeps halves the open-loop deviation. The ratio
/// measured is 1.99-2.03; between 1.7 and 2.3 says "first order" and nothing else.
#[test]
fn rapier_deviation_halves_with_each_doubling_of_substeps() {
    let p = platform();
    let study = substep_study(&p, &PlantSettings::default(), &[1, 2, 4, 8]).expect("runs");
    for pair in study.windows(2) {
        let ratio = pair[0].1 / pair[1].1;
        assert!(
            (1.7..2.3).contains(&ratio),
            "{} -> {} substeps: ratio {ratio}",
            pair[0].0,
            pair[1].0
        );
    }
}

#[test]
fn model_explains_what_the_plant_needs_with_a_weak_loop() {
    let p = platform();
    let s = PlantSettings::default();
    for (name, motion) in [
        ("z", paper_motion(&p, 0.01)),
        ("six-axis", six_axis_motion(&p)),
    ] {
        let fig = track(
            &p,
            PlantKind::Rapier,
            &s,
            &motion,
            4.0,
            Some(WeakPd::default()),
        )
        .expect("run");
        assert!(
            fig.pd_share < bounds::PD_SHARE,
            "{name}: PD share {}",
            fig.pd_share
        );
        assert!(
            fig.max_slider_error_m < bounds::STABILISED_ERROR_M,
            "{name}: {:e} m",
            fig.max_slider_error_m
        );
    }
}

#[test]
fn gravity_forces_are_an_equilibrium_of_both_plants() {
    let p = platform();
    let s = PlantSettings::default();
    for kind in [PlantKind::Rapier, PlantKind::Reduced] {
        let a = static_acceleration(&p, kind, &s).expect("step");
        assert!(a < bounds::STATIC_ACCEL_M_PER_S2, "{kind:?}: {a:e} m/s^2");
    }
    let rated = p
        .with_payload(p.rated_payload_scaled(5.0))
        .expect("rated payload");
    let a = static_acceleration(&rated, PlantKind::Rapier, &s).expect("step");
    assert!(
        a < bounds::STATIC_ACCEL_M_PER_S2,
        "rapier, 5 kg: {a:e} m/s^2"
    );
}

#[test]
fn reduced_plant_tracks_the_model_far_closer_than_rapier() {
    let p = platform();
    let s = PlantSettings::default();
    for motion in [paper_motion(&p, 0.01), six_axis_motion(&p)] {
        let fig = track(&p, PlantKind::Reduced, &s, &motion, 0.5, None).expect("run");
        assert!(
            fig.max_slider_error_m < bounds::REDUCED_OPEN_LOOP_M,
            "{:e} m",
            fig.max_slider_error_m
        );
    }
}

#[test]
fn rapier_and_reduced_plants_agree_under_the_same_forces() {
    let p = platform();
    let s = PlantSettings::default();
    let z = compare_plants(&p, &s, &paper_motion(&p, 0.01), 0.5, None).expect("run");
    assert!(z < bounds::PLANTS_OPEN_LOOP_M, "z open loop: {z:e} m");
    let six = compare_plants(&p, &s, &six_axis_motion(&p), 0.5, None).expect("run");
    assert!(
        six < bounds::PLANTS_OPEN_LOOP_SIX_AXIS_M,
        "six-axis open loop: {six:e} m"
    );
    for motion in [paper_motion(&p, 0.01), six_axis_motion(&p)] {
        let d = compare_plants(&p, &s, &motion, 4.0, Some(WeakPd::default())).expect("run");
        assert!(d < bounds::PLANTS_STABILISED_M, "stabilised: {d:e} m");
    }
}
