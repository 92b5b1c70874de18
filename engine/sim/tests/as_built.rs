//! The machine as built at plant and kinematic level: each imperfection against its textbook
//! signature, computed here independently of the code that models it (a Fourier series of the
//! cogging force, the virtual-work slider term of a moving mass, the first-order pose map through
//! the Jacobian), and rig files and machines that are wrong, refused with the file, the field or
//! slider, and what is wrong. The closed-loop signatures are in `engine/lab/tests/as_built.rs`.

use nalgebra::{Matrix6, Vector3, Vector6};
use sim_model::dynamics::inverse_dynamics;
use sim_model::kinematics::{
    bias_acceleration, euler_rate_matrix, forward_kinematics, inverse_kinematics, jacobian,
};
use sim_model::{ChainDeviations, Platform};
use sim_plant::as_built::{Cogging, Harmonic, SliderAsBuilt, SliderLoad};
use sim_plant::validate::{bounds, planned, six_axis_motion, track};
use sim_plant::{MachineAsBuilt, PlantKind, PlantSettings, Rig, RigConfig, build_plant};
use std::f64::consts::PI;
use std::sync::Arc;

fn platform() -> Platform {
    Platform::default_platform().expect("the built-in platform is valid")
}

// ---------------------------------------------------------------------------------------------
// Cogging: periodic in position with the pole pitch.

/// Rounding of a 64-term sum of forces of order 1 N (64 x 2.2e-16 ~ 1.4e-14 N), with margin.
const FOURIER_ROUNDING_N: f64 = 1e-12;

/// The cogging force a slider feels is periodic in its position with the pole pitch, the same at
/// any velocity, and its Fourier series over one pitch (a discrete transform of 64 samples, exact
/// for harmonics below order 32) has exactly the harmonics the rig states, with their amplitudes
/// and phases, and nothing at the other orders. The load is only cogging, so what it returns is
/// only cogging.
#[test]
fn cogging_is_periodic_in_position_with_the_pole_pitch() {
    let pitch_m = 0.024;
    let harmonics = [(1, 0.8, 0.3), (3, 0.25, -1.0), (4, 0.1, 2.5)];
    let slider = SliderAsBuilt {
        cogging: Cogging {
            pitch_m,
            harmonics: harmonics
                .iter()
                .map(|&(order, amplitude_n, phase_rad)| Harmonic {
                    order,
                    amplitude_n,
                    phase_rad,
                })
                .collect(),
        },
        ..SliderAsBuilt::ideal()
    };
    let mut load = SliderLoad::new(&slider, 0.013);
    let dt = 0.4e-3;
    let n = 64;
    let q0 = -0.0517;
    let samples: Vec<f64> = (0..n)
        .map(|k| load.force_n(q0 + pitch_m * k as f64 / n as f64, 0.0, dt))
        .collect();
    for (k, f) in samples.iter().enumerate() {
        let q = q0 + pitch_m * k as f64 / n as f64;
        for (shift, v) in [(1.0, 0.3), (-2.0, -0.2), (5.0, 1e-4)] {
            let there = load.force_n(q + shift * pitch_m, v, dt);
            assert!(
                (there - f).abs() < FOURIER_ROUNDING_N,
                "q = {q}: {f} N, {shift} pitches on at {v} m/s: {there} N"
            );
        }
    }
    let mut worst: f64 = 0.0;
    for order in 0..8u32 {
        // F = sum A sin(theta + phi) = sum A (cos phi sin theta + sin phi cos theta):
        // b_n = (2/N) sum F sin(theta_n) = A cos phi, a_n = (2/N) sum F cos(theta_n) = A sin phi.
        let (mut a, mut b) = (0.0, 0.0);
        for (k, f) in samples.iter().enumerate() {
            let q = q0 + pitch_m * k as f64 / n as f64;
            let theta = 2.0 * PI * f64::from(order) * q / pitch_m;
            a += f * theta.cos();
            b += f * theta.sin();
        }
        let scale = if order == 0 { 1.0 } else { 2.0 } / n as f64;
        let (a, b) = (a * scale, b * scale);
        let (amplitude, phase) = harmonics
            .iter()
            .find(|h| h.0 == order)
            .map_or((0.0, 0.0), |h| (h.1, h.2));
        let (want_a, want_b) = if order == 0 {
            (0.0, 0.0)
        } else {
            (amplitude * f64::sin(phase), amplitude * f64::cos(phase))
        };
        worst = worst.max((a - want_a).abs()).max((b - want_b).abs());
        assert!(
            (a - want_a).abs() < FOURIER_ROUNDING_N && (b - want_b).abs() < FOURIER_ROUNDING_N,
            "order {order}: a = {a}, b = {b}; expected {want_a}, {want_b}"
        );
    }
    eprintln!("Fourier coefficients within {worst:.1e} N");
}

// ---------------------------------------------------------------------------------------------
// Moving mass: the virtual-work term of a slider, exactly.

/// Rounding of the inverse dynamics (forces of 10-100 N from sums of a few dozen products):
/// 1e-9 of the largest force is far above it and far below any modelling difference.
const INVERSE_DYNAMICS_ROUNDING: f64 = 1e-9;

/// The drawing's platform with only the sliders' masses changed.
fn heavier_sliders(p: &Platform) -> (Platform, [f64; 6]) {
    let masses = [2.6, 2.0, 1.7, 3.1, 2.25, 2.0];
    let mut d = ChainDeviations::none();
    d.slider_mass_kg = masses.map(Some);
    let built = p.as_built(&d, "test masses").expect("assembles");
    (built, masses.map(|m| m - p.joints()[0].slider_mass_kg))
}

/// A slider's moving mass enters the virtual-work inverse dynamics only through the slider's own
/// term m (q_ddot - g . e), eq. (20): the as-built forces minus the drawing's are
/// delta_m (q_ddot_i - g . e_i) for each slider, with q_ddot = J X_ddot + J_dot X_dot from the
/// kinematics, to rounding, along a six-axis motion. (The rails are horizontal, so g . e = 0 here;
/// the term is kept as the equation has it.)
#[test]
fn a_moving_mass_change_shows_in_the_inverse_dynamics_exactly() {
    let p = platform();
    assert!(p.joints().iter().all(|j| j.slider_mass_kg == 2.0));
    let (built, delta) = heavier_sliders(&p);
    let motion = six_axis_motion(&p);
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for k in 0..40 {
        let t = 0.037 + k as f64 * 0.049;
        let s = motion.sample(t);
        let cfg = inverse_kinematics(&p, &s.pose).expect("reachable");
        let q_ddot = jacobian(&cfg) * s.accel + bias_acceleration(&p, &cfg, &s.twist);
        let drawn = inverse_dynamics(&p, &s.pose, &s.twist, &s.accel).expect("drawing");
        let as_built = inverse_dynamics(&built, &s.pose, &s.twist, &s.accel).expect("as built");
        let tol = INVERSE_DYNAMICS_ROUNDING * drawn.amax();
        for i in 0..6 {
            let g_e = p.gravity_m_per_s2().dot(&p.joints()[i].rail_dir_in_base);
            let expected = delta[i] * (q_ddot[i] - g_e);
            let got = as_built[i] - drawn[i];
            worst = worst.max((got - expected).abs() / drawn.amax());
            assert!(
                (got - expected).abs() < tol,
                "t = {t}, slider {}: {got} N vs delta_m (q_ddot - g.e) = {expected} N",
                i + 1
            );
        }
        checked += usize::from(q_ddot.amax() > 0.1);
    }
    eprintln!("largest residual {worst:.1e} of the largest force");
    assert!(checked > 30, "the motion accelerates the sliders");
}

/// The reduced plant of the heavier machine, driven open loop by the heavier machine's
/// inverse-dynamics forces, follows the motion as closely as the reduced plant follows the drawing
/// (below the reduced plant's open-loop bound, 0.1 um in 0.5 s); driven by the drawing's forces it
/// misses by far more, which is what a moving-mass error does.
#[test]
fn the_reduced_plant_follows_a_motion_with_the_as_built_inverse_dynamics() {
    let p = platform();
    let (built, _) = heavier_sliders(&p);
    let settings = PlantSettings::default();
    let motion = six_axis_motion(&p);
    let duration_s = 0.5;
    let own = track(
        &built,
        PlantKind::Reduced,
        &settings,
        &motion,
        duration_s,
        None,
    )
    .expect("runs")
    .max_slider_error_m;
    assert!(own < bounds::REDUCED_OPEN_LOOP_M, "{own:e} m");
    // The drawing's forces on the heavier plant, the midpoint force held over each step as in
    // `track`.
    let s0 = motion.sample(0.0);
    let mut plant =
        build_plant(PlantKind::Reduced, &built, &settings, &s0.pose, &s0.twist).expect("plant");
    let dt = plant.dt_s();
    let mut worst: f64 = 0.0;
    for k in 0..(duration_s / dt).round() as usize {
        let f = planned(&p, &motion, (k as f64 + 0.5) * dt).expect("planned");
        plant.set_forces(&f.force_n).expect("finite");
        plant.step().expect("step");
        let st = plant.state();
        worst = worst.max((st.q_m - planned(&p, &motion, st.time_s).expect("planned").q_m).amax());
    }
    eprintln!("as-built forces: {own:e} m; the drawing's forces: {worst:e} m");
    assert!(worst > 100.0 * bounds::REDUCED_OPEN_LOOP_M, "{worst:e} m");
}

// ---------------------------------------------------------------------------------------------
// Geometry: the first-order pose map through the Jacobian.

/// The first-order map leaves out terms of the deviation's size over the mechanism's (tens of
/// micrometres over 0.2-0.9 m: 1e-4) and the drawing's Jacobian in place of the as-built one (the
/// same order); 1 % of the pose error is the bound asked of the map, a hundred times that.
const FIRST_ORDER_POSE: f64 = 0.01;

/// Deviations of the size machining and assembly leave: 10-50 um, 50-100 urad.
fn small_deviations() -> ChainDeviations {
    let um = 1e-6;
    let v = |x: f64, y: f64, z: f64| Vector3::new(x, y, z) * um;
    ChainDeviations {
        rail_origin_m: [
            v(42.0, -18.0, 11.0),
            v(-25.0, 33.0, -14.0),
            v(17.0, 48.0, 10.0),
            v(-39.0, -12.0, -20.0),
            v(10.0, -45.0, 27.0),
            v(-30.0, 22.0, -36.0),
        ],
        rail_rotation_rad: [
            v(60.0, 80.0, -95.0),
            v(-55.0, -70.0, 85.0),
            v(75.0, 90.0, 50.0),
            v(-90.0, -60.0, -65.0),
            v(50.0, 70.0, 100.0),
            v(-80.0, -50.0, -75.0),
        ],
        platform_joint_m: [
            v(-35.0, 20.0, 12.0),
            v(19.0, -44.0, -10.0),
            v(33.0, 17.0, 25.0),
            v(-18.0, -31.0, -15.0),
            v(20.0, 42.0, 30.0),
            v(-47.0, -19.0, -11.0),
        ],
        leg_length_m: [38.0, -22.0, 19.0, -50.0, 24.0, -17.0].map(|x| x * um),
        slider_mass_kg: [None; 6],
    }
}

/// A pose error in one length (m): rotations weighed by the characteristic length.
fn pose_norm(p: &Platform, d: &Vector6<f64>) -> f64 {
    let l = p.characteristic_length_m();
    Vector6::new(d[0], d[1], d[2], d[3] * l, d[4] * l, d[5] * l).norm()
}

/// dq / d(pose) = J [I 0; 0 E] of the drawing at `pose` (E maps Euler rates to omega).
fn dq_dpose(p: &Platform, pose: &Vector6<f64>) -> Matrix6<f64> {
    let cfg = inverse_kinematics(p, pose).expect("reachable");
    let mut m = jacobian(&cfg);
    let e = euler_rate_matrix(&pose.fixed_rows::<3>(3).into_owned());
    let rot = m.fixed_columns::<3>(3) * e;
    m.fixed_columns_mut::<3>(3).copy_from(&rot);
    m
}

/// Where the as-built platform sits with the drawing's slider positions for `pose`: the true pose
/// by forward kinematics of the machine as built, and the first-order prediction
/// pose - (dq/dpose)^-1 dq with dq = IK_as_built(pose) - IK_drawing(pose). Returns
/// (|true - predicted|, |true - pose|) in the weighted norm.
fn first_order_miss(p: &Platform, built: &Platform, pose: &Vector6<f64>) -> (f64, f64) {
    let q = inverse_kinematics(p, pose).expect("drawing").q_m();
    let truth = forward_kinematics(built, &q, pose).expect("assembles");
    let dq = inverse_kinematics(built, pose).expect("as built").q_m() - q;
    let step = dq_dpose(p, pose).lu().solve(&dq).expect("regular");
    let predicted = pose - step;
    (
        pose_norm(p, &(truth - predicted)),
        pose_norm(p, &(truth - pose)),
    )
}

/// Small geometric deviations move the platform, at the drawing's slider positions, by what the
/// first-order map through the Jacobian predicts, within 1 %: at home, and at a displaced and
/// rotated pose (where the Euler-rate matrix E is not the identity and must be in the map).
#[test]
fn geometric_deviations_move_the_pose_as_the_jacobian_predicts() {
    let p = platform();
    let built = p
        .as_built(&small_deviations(), "test geometry")
        .expect("assembles");
    let mut displaced = p.home();
    displaced += Vector6::new(0.03, -0.02, 0.04, 0.05, -0.04, 0.06);
    for (name, pose) in [("home", p.home()), ("displaced", displaced)] {
        let (miss, moved) = first_order_miss(&p, &built, &pose);
        eprintln!(
            "{name}: pose moved {:.3} um, first-order miss {:.2e} of it",
            moved * 1e6,
            miss / moved
        );
        assert!(
            moved > 10e-6,
            "{name}: the deviations move the pose ({moved:e} m)"
        );
        assert!(
            miss < FIRST_ORDER_POSE * moved,
            "{name}: miss {miss:e} m of {moved:e} m"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Rig files and machines that are wrong.

fn refused(text: &str) -> String {
    match MachineAsBuilt::from_toml_str(text, "bad.toml", None, &toml::Table::new()) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_says(message: &str, parts: &[&str]) {
    for part in parts {
        assert!(message.contains(part), "`{part}` not in: {message}");
    }
}

#[test]
fn a_rig_file_with_an_unknown_field_is_refused_with_its_place_and_the_known_fields() {
    let m = refused("[sliders]\nmoving_mass_kg = 2.5\nmass_kg = 2.0\n");
    assert_says(
        &m,
        &[
            "bad.toml:3:1",
            "unknown field `mass_kg`",
            "`moving_mass_kg`",
        ],
    );
    let m = refused("[chain]\ncommand_gain = 1.0\ncommand_ofset_v = 0.01\n");
    assert_says(
        &m,
        &["bad.toml:3:1", "`command_ofset_v`", "`command_offset_v`"],
    );
}

#[test]
fn negative_friction_and_breakaway_below_coulomb_are_refused_with_the_slider() {
    let m = refused("[sliders.friction]\ncoulomb_n = [1.0, 1.0, 1.0, 1.0, -0.5, 1.0]\n");
    assert_says(
        &m,
        &[
            "bad.toml",
            "sliders.friction.coulomb_n (slider 5)",
            "expected zero or a positive number, found -0.5",
        ],
    );
    let m = refused("[sliders.friction]\nviscous_n_s_per_m = -3.0\n");
    assert_says(&m, &["sliders.friction.viscous_n_s_per_m (slider 1)", "-3"]);
    let m = refused(
        "[sliders.friction]\ncoulomb_n = 2.0\nbreakaway_n = [2.5, 2.5, 1.5, 2.5, 2.5, 2.5]\n",
    );
    assert_says(
        &m,
        &[
            "bad.toml",
            "sliders.friction.breakaway_n (slider 3)",
            "at least the Coulomb level 2 N, found 1.5 N",
        ],
    );
}

#[test]
fn a_cogging_harmonic_without_a_pole_pitch_is_refused() {
    let m = refused("[[sliders.cogging.harmonic]]\norder = 2\namplitude_n = 0.5\n");
    assert_says(
        &m,
        &[
            "bad.toml",
            "sliders.cogging.harmonic[1]",
            "needs the magnet pole pitch",
            "sliders.cogging.pitch_m",
        ],
    );
}

/// A per-slider list must have one value or six: five is refused at its line and column (the
/// field's place; the TOML reader's message does not carry the key), saying both forms.
#[test]
fn a_per_slider_list_of_five_is_refused_at_its_place() {
    let m = refused("[sliders.friction]\ncoulomb_n = [1.0, 2.0, 3.0, 4.0, 5.0]\n");
    assert_says(
        &m,
        &[
            "bad.toml:2:13",
            "one value for all six sliders or a list of six",
            "[1.0, 2.0, 3.0, 4.0, 5.0]",
            "invalid length 5",
        ],
    );
    let m = refused("[geometry]\nleg_length_um = [1.0, 2.0, 3.0, 4.0, 5.0]\n");
    assert_says(&m, &["bad.toml:2:17", "list of six", "length 5"]);
}

/// A geometric deviation past the 5 mm (50 mrad) sanity bound is another machine: refused in the
/// file, with the slider, the bound and the value. A leg shortened by 0.5 m is one.
#[test]
fn geometry_beyond_the_sanity_bound_is_refused_in_the_file() {
    let m = refused("[geometry]\nleg_length_um = [0.0, 0.0, 0.0, -500000.0, 0.0, 0.0]\n");
    assert_says(
        &m,
        &[
            "bad.toml",
            "geometry.leg_length_um (slider 4)",
            "at most 5000 um, found -500000",
        ],
    );
    let m = refused("[geometry]\nrail_origin_um = [0.0, 6000.0, 0.0]\n");
    assert_says(
        &m,
        &[
            "geometry.rail_origin_um (slider 1)",
            "at most 5000 (um)",
            "[0.0, 6000.0, 0.0]",
        ],
    );
    let m = refused("[geometry]\nrail_rotation_urad = [0.0, 0.0, 60000.0]\n");
    assert_says(
        &m,
        &[
            "geometry.rail_rotation_urad (slider 1)",
            "at most 50000 (urad)",
        ],
    );
}

/// Builds the rig of `machine` on the drawing `p` at home (reduced plant) and returns the error.
fn rig_refuses(p: &Platform, machine: MachineAsBuilt) -> String {
    let mut cfg = RigConfig::default_for(p).expect("config");
    cfg.plant = PlantKind::Reduced;
    cfg.machine = Arc::new(machine);
    match Rig::new(p, &cfg, &p.home(), &Vector6::zeros()) {
        Ok(_) => panic!("the rig was built"),
        Err(e) => e.to_string(),
    }
}

fn rig_file(text: &str) -> MachineAsBuilt {
    MachineAsBuilt::from_toml_str(text, "bad.toml", None, &toml::Table::new())
        .expect("a valid file")
}

/// A machine whose chains no longer close is refused when its rig is built, naming the rig and
/// the slider or stroke: a leg 0.5 m short (shorter than its centre of mass is from its lower
/// joint), a leg 0.3 m short (it cannot reach its rail), and a rail origin moved 4 mm along its
/// rail on a drawing whose stroke leaves 2 mm at home (the as-built home sits 4 mm down the rail).
/// The same 4 mm on the shipped drawing (200 mm of stroke) is an ordinary machine.
#[test]
fn a_machine_that_does_not_assemble_is_refused_by_the_rig() {
    let p = platform();
    let mut m = MachineAsBuilt::ideal();
    m.source = "short-leg rig".into();
    m.deviations.leg_length_m[3] = -0.5;
    let msg = rig_refuses(&p, m.clone());
    assert_says(
        &msg,
        &[
            "short-leg rig",
            "geometry.leg_length_um (slider 4)",
            "0.4 m",
            "centre of mass",
        ],
    );
    m.deviations.leg_length_m[3] = -0.3;
    let msg = rig_refuses(&p, m);
    assert_says(
        &msg,
        &[
            "short-leg rig",
            "does not assemble at home",
            "leg 4 cannot reach its rail",
        ],
    );
    // Rail 1 points along -x: moving its origin 4 mm along -x moves the home slider 4 mm down it.
    let moved = "[geometry]\nrail_origin_um = [[-4000.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], \
                 [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]\n";
    let tight_text = sim_model::description::DEFAULT_PLATFORM_TOML.replacen(
        "stroke_m = [-0.2, 0.2]",
        "stroke_m = [-0.002, 0.2]",
        1,
    );
    let tight = Platform::from_toml_str(&tight_text, "tight.toml").expect("home inside 2 mm");
    let msg = rig_refuses(&tight, rig_file(moved));
    assert_says(
        &msg,
        &[
            "bad.toml",
            "does not assemble at home",
            "joint[1].stroke_m",
            "q = -0.004000 m",
        ],
    );
    let mut cfg = RigConfig::default_for(&p).expect("config");
    cfg.plant = PlantKind::Reduced;
    cfg.machine = Arc::new(rig_file(moved));
    assert!(Rig::new(&p, &cfg, &p.home(), &Vector6::zeros()).is_ok());
}

/// Friction whose slope at rest times the servo period exceeds the slider's mass would make the
/// explicit friction step overshoot: the rig refuses it with the slider, the slope, the period,
/// the mass and what to change. Stribeck: F_C / (v_brk / 10) = 5 N / 0.1 mm/s = 50,000 N s/m against
/// 2 kg / 0.4 ms = 5,000; LuGre: its bristle damping 6,000 N s/m, or bristles stiffer than
/// m / dt^2 = 12.5 MN/m.
#[test]
fn friction_too_steep_for_the_servo_step_is_refused_by_the_rig_with_the_numbers() {
    let p = platform();
    let msg = rig_refuses(
        &p,
        rig_file("[sliders.friction]\ncoulomb_n = [0.1, 0.1, 5.0, 0.1, 0.1, 0.1]\n"),
    );
    assert_says(
        &msg,
        &[
            "the rig bad.toml",
            "slider 3",
            "50000 N s/m",
            "0.400 ms",
            "2 kg",
            "5000 N s/m",
            "raise breakaway_velocity_m_per_s",
        ],
    );
    let msg = rig_refuses(
        &p,
        rig_file(
            "[sliders.friction]\nmodel = \"lugre\"\ncoulomb_n = 1.0\nlugre_damping_n_s_per_m = 6000.0\n",
        ),
    );
    assert_says(
        &msg,
        &[
            "slider 1",
            "6000 N s/m",
            "5000 N s/m",
            "lower lugre_damping_n_s_per_m",
        ],
    );
    let msg = rig_refuses(
        &p,
        rig_file(
            "[sliders.friction]\nmodel = \"lugre\"\ncoulomb_n = 1.0\nlugre_stiffness_n_per_m = 2e7\n",
        ),
    );
    assert_says(&msg, &["slider 1", "20000000 N/m", "12500000 N/m"]);
}

/// Regression: LuGre friction with a cable drag too steep for the step was accepted. The drag is
/// smoothed as a Stribeck Coulomb level below v_brk / 10 whatever the bearing's model, but the
/// check added it to the LuGre model's Coulomb level, which does not enter LuGre's slope at rest
/// (sigma1 + f): 0.6 N over 0.1 mm/s = 6,000 N s/m passed the 5,000 N s/m bound unseen.
#[test]
fn lugre_friction_with_a_steep_cable_drag_is_refused() {
    let p = platform();
    let msg = rig_refuses(
        &p,
        rig_file(
            "[sliders.friction]\nmodel = \"lugre\"\ncoulomb_n = 1.0\n[sliders.cable]\ndrag_n = 0.6\n",
        ),
    );
    assert_says(
        &msg,
        &[
            "slider 1",
            "6300 N s/m",
            "6000 N s/m of it the cable drag's",
            "5000 N s/m",
        ],
    );
}
