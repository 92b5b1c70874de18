//! The machine as built in closed loop: each imperfection leaves its textbook signature in the
//! following error of a position loop, computed here from the rig's parameters and the drawing's
//! statics, independently of the code that models the imperfection. Friction and a constant force
//! against a loop without integral action, cogging periodic in the slider's position, the command
//! chain's gain and offset, and the paper's machine on both plants. Plant-level and kinematic
//! signatures are in `engine/sim/tests/as_built.rs`.
//!
//! The loops here are native:pid without integral action (ki = 0), kvff = kd so that the damping
//! acts on the error's rate: F = K_p e + K_d e_dot (+ the feedforward). The following error is
//! e = q_ref - q as the servo reads it (encoder counts). Every force is along the rail direction
//! +e_i (NOTATION.md): a force along +e pushes the slider ahead, so the loop needs less and the
//! error drops.
//!
//! A PD loop's rest position is not quite G / K_p: the mechanism's gravity load changes with the
//! slider positions (G(q) with dG/dq = K_g, the negative geometric stiffness README's "Accuracy of
//! the plants" speaks of), so the loop and the mechanism together have the stiffness
//! K = K_p I + K_g. [`loop_stiffness`] computes K_g from the drawing's statics by central
//! differences; its share of K_p (1.5-1.7 % at K_p = 10 kN/m) is how far the textbook F / K_p
//! is from the exact K^-1 F, and both are checked.

use nalgebra::{Matrix6, Vector6};
use sim_control::{Backend, Command, Observation};
use sim_lab::{ControllerChoice, RunRecord, RunSpec, SimBackend, run_motion};
use sim_model::dynamics::static_forces;
use sim_model::kinematics::{forward_kinematics, inverse_kinematics};
use sim_model::{Axis, Motion, Platform};
use sim_plant::{MachineAsBuilt, PlantKind, Rig, RigConfig};
use std::f64::consts::PI;
use std::sync::Arc;

fn platform() -> Platform {
    Platform::default_platform().expect("the built-in platform is valid")
}

/// The PD loop of the friction, cable and chain tests: K_p = 10 kN/m (8.4 Hz on the 3.6 kg
/// effective slider mass at home) and K_d = 270 N s/m (damping ratio 0.71 there).
const KP_N_PER_M: f64 = 1e4;
const KD_N_S_PER_M: f64 = 270.0;

/// Where a PD loop comes to rest is read to one encoder count (0.1 um) and held by a force
/// quantised to DAC counts (3.3 mN: 0.33 um over 10 kN/m, 0.37 um over 9 kN/m); their sum,
/// rounded up. (Measured: within 0.1 um.)
const QUANTISATION_M: f64 = 0.5e-6;

/// native:pid as a PD loop: no integral action, kvff = kd.
fn pd(kp: f64, kd: f64) -> Vec<String> {
    vec![
        format!("kp_n_per_m={kp}"),
        format!("kd_n_s_per_m={kd}"),
        format!("kvff_n_s_per_m={kd}"),
        "ki_n_per_m_s=0".into(),
        "integral_limit_n=0".into(),
    ]
}

fn rig(text: &str) -> MachineAsBuilt {
    MachineAsBuilt::from_toml_str(text, "test rig", None, &toml::Table::new()).expect("a valid rig")
}

/// A run of `controller` on the reduced plant of `machine` (the drawing: the built-in platform).
fn spec(
    controller: &str,
    motion: Motion,
    hold_s: f64,
    duration_s: f64,
    set: &[String],
    machine: MachineAsBuilt,
) -> RunSpec {
    let p = platform();
    let mut rig = RigConfig::default_for(&p).expect("rig");
    rig.plant = PlantKind::Reduced;
    rig.machine = Arc::new(machine);
    RunSpec {
        motion_label: "as-built test".into(),
        platform: p.into(),
        motion,
        duration_s,
        hold_s,
        discard_s: 0.0,
        controller: ControllerChoice::parse(controller).expect("controller"),
        overrides: sim_control::Override::parse_all(set).expect("name=value"),
        trajectory: Default::default(),
        rig,
        backend: sim_lab::BackendChoice::Sim,
        max_ticks: sim_lab::run::MAX_TICKS,
    }
}

fn run(spec: &RunSpec) -> RunRecord {
    let r = run_motion(spec).expect("the run starts");
    assert_eq!(
        r.summary.status,
        sim_lab::RunStatus::Completed,
        "{:?}",
        r.summary.error
    );
    r
}

/// The home pose held: a zero-amplitude motion.
fn at_rest(p: &Platform) -> Motion {
    Motion::sine(p.home(), Axis::Z, 0.0, 0.5, 0.0)
}

/// K = k_loop I + dG/dq at `pose`: the loop's stiffness and the geometric stiffness of the
/// drawing's gravity load, G(q) = static_forces(FK(q)), by central differences (h = 10 um:
/// truncation ~ h^2 G''' ~ 1e-8 N/m, rounding ~ eps G / h ~ 2e-10 N/m).
fn loop_stiffness(p: &Platform, pose: &nalgebra::Vector6<f64>, k_loop: f64) -> Matrix6<f64> {
    let q0 = inverse_kinematics(p, pose).expect("reachable").q_m();
    let h = 1e-5;
    let g_at = |q: &Vector6<f64>| {
        static_forces(p, &forward_kinematics(p, q, pose).expect("assembles")).expect("statics")
    };
    let mut k = Matrix6::identity() * k_loop;
    for j in 0..6 {
        let (mut up, mut down) = (q0, q0);
        up[j] += h;
        down[j] -= h;
        let column = k.column(j) + (g_at(&up) - g_at(&down)) / (2.0 * h);
        k.set_column(j, &column);
    }
    k
}

/// The geometric stiffness's share of the loop's: the largest row sum of |K - k_loop I| over
/// k_loop, how far K^-1 F can be from F / k_loop relative to the largest |F|.
fn geometric_share(k: &Matrix6<f64>, k_loop: f64) -> f64 {
    let kg = k - Matrix6::identity() * k_loop;
    (0..6)
        .map(|i| kg.row(i).iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
        / k_loop
}

// ---------------------------------------------------------------------------------------------
// Friction against a PD loop.

/// One tick of a run whose reference stops: the reference and the servo's reading.
struct Tick {
    time_s: f64,
    pose_ref: Vector6<f64>,
    q_dot_ref_m_per_s: Vector6<f64>,
    /// The following error as the servo reads it (m).
    error_m: Vector6<f64>,
}

/// Runs `spec` to `end_s` of run time with the reference stopped from `stop_s` on: from then the
/// controller is given the plan's pose at `stop_s` at rest (zero rates). The motion must be at
/// rest there (a cosine at its half period) so that the reference stays continuous.
fn run_then_stop(spec: &RunSpec, stop_s: f64, end_s: f64) -> Vec<Tick> {
    let dt = spec.rig.servo_period_s();
    let plan = Arc::new(spec.plan());
    let mut params = spec.controller.defaults().expect("defaults");
    params.apply_overrides(&spec.overrides).expect("overrides");
    let mut controller = spec
        .controller
        .build(&params, &plan, dt)
        .expect("controller");
    let start = plan.start_pose();
    let rig = Rig::new(&spec.platform, &spec.rig, &start, &Vector6::zeros()).expect("rig");
    let mut backend = SimBackend::new(rig, "reduced");
    backend.configure().expect("configure");
    backend.activate().expect("activate");
    let mut stopped = plan.at(stop_s).expect("reachable");
    assert!(
        stopped.q_dot_m_per_s.amax() < 1e-12,
        "the motion is at rest at {stop_s} s"
    );
    for rate in [
        &mut stopped.pose_rate,
        &mut stopped.pose_acc,
        &mut stopped.twist,
        &mut stopped.accel,
        &mut stopped.q_dot_m_per_s,
        &mut stopped.q_ddot_m_per_s2,
    ] {
        *rate = Vector6::zeros();
    }
    let mut previous = Command::default();
    let mut ticks = Vec::new();
    for _ in 0..(end_s / dt).round() as usize {
        let state = backend.read().expect("read");
        let mut reference = if state.time_s < stop_s {
            plan.at(state.time_s).expect("reachable")
        } else {
            stopped
        };
        reference.time_s = state.time_s;
        let observation = Observation {
            time_s: state.time_s,
            dt_s: dt,
            chain: backend.chain_limits(),
            q_m: state.q_m,
            q_dot_m_per_s: state.q_dot_m_per_s,
            reference,
            previous,
        };
        let command = controller.step(&observation).expect("controller");
        backend.write(&command).expect("step");
        previous = command;
        ticks.push(Tick {
            time_s: state.time_s,
            pose_ref: reference.pose,
            q_dot_ref_m_per_s: reference.q_dot_m_per_s,
            error_m: reference.q_m - state.q_m,
        });
    }
    ticks
}

/// Coulomb level per slider (N), the breakaway force over it, the breakaway velocity (m/s) and the
/// viscous coefficient (N s/m) of the friction tests: profile-rail carriages with seals.
const COULOMB_N: [f64; 6] = [1.5, 1.0, 2.0, 1.2, 1.8, 0.8];
const BREAKAWAY_OVER_COULOMB: f64 = 1.3;
const BREAKAWAY_VELOCITY_M_PER_S: f64 = 5e-3;
const VISCOUS_N_S_PER_M: f64 = 20.0;

/// The friction rig of `model` with a breakaway `ratio` times the Coulomb level.
fn friction_rig(model: &str, ratio: f64) -> MachineAsBuilt {
    rig(&format!(
        "[sliders.friction]\nmodel = \"{model}\"\ncoulomb_n = {:?}\nbreakaway_n = {:?}\n\
         breakaway_velocity_m_per_s = {BREAKAWAY_VELOCITY_M_PER_S}\nviscous_n_s_per_m = {VISCOUS_N_S_PER_M}\n",
        COULOMB_N,
        COULOMB_N.map(|c| c * ratio)
    ))
}

/// z = 20 mm cos(pi t / 2) after a 0.5 s hold: the sliders pass home at 28 mm/s at 1.5 s of run
/// time (a quarter period in), at rest again at 2.5 s (half a period).
fn slow_sine(p: &Platform) -> Motion {
    Motion::sine(p.home(), Axis::Z, 0.02, 0.25, 0.0)
}
const HOLD_S: f64 = 0.5;
const PEAK_SPEED_AT_S: f64 = 1.5;
const STOPS_AT_S: f64 = 2.5;

/// Half-width of the window around the speed peak (s): there the reference's acceleration stays
/// below A w^2 sin(w 25 ms) = 1.9 mm/s^2, an inertial force below 7 mN on 3.6 kg (0.3 % of the
/// friction).
const PEAK_WINDOW_S: f64 = 0.025;

/// What the quasi-static balance leaves out near the speed peak: the inertial force (0.3 %, see
/// [`PEAK_WINDOW_S`]), the servo's one period of delay on a load changing at 1 N/s, and the
/// encoder count (0.05 % of 200 um). Measured: 0.53 % at most; 1 % of the friction's share.
const FRICTION_SHARE: f64 = 0.01;

/// While the sliders slide (a slow sine, near its speed peak of 28 mm/s, sixty times the friction
/// curve's smoothing velocity v_brk / 10 = 0.5 mm/s), a PD loop without integral action carries
/// the friction, F_C sign(v) + f v, with its error: e = (F_C + f |v|) / K_p on top of the gravity
/// load's share, for the Stribeck and the LuGre model alike (in steady sliding LuGre's force is
/// g(v) + f v, and g is F_C once v is well above v_brk; the Stribeck hump has died out likewise).
///
/// Expected, from the rig's parameters and the drawing's statics: the loop balances
/// K_p e + K_d e_dot = G(q) + F_f with G(q) = G(q_ref) - K_g e, so K e = G(q_ref) + F_f - K_d e_dot,
/// where e_dot = K^-1 dG/dt (the gravity load changes as the platform moves; F_f is constant at
/// constant speed). The friction's share of the error, e - K^-1 (G - K_d K^-1 dG/dt), is checked
/// against K^-1 F_f and against the textbook (F_C + f |v|) / K_p.
#[test]
fn friction_adds_its_force_over_kp_to_the_following_error_while_sliding() {
    let p = platform();
    let k = loop_stiffness(&p, &p.home(), KP_N_PER_M);
    let k_inv = k.try_inverse().expect("regular");
    let share = geometric_share(&k, KP_N_PER_M);
    for model in ["stribeck", "lugre"] {
        let s = spec(
            "native:pid",
            slow_sine(&p),
            HOLD_S,
            2.0,
            &pd(KP_N_PER_M, KD_N_S_PER_M),
            friction_rig(model, BREAKAWAY_OVER_COULOMB),
        );
        let plan = s.plan();
        let gravity_at =
            |t: f64| static_forces(&p, &plan.at(t).expect("ik").pose).expect("statics");
        let ticks = run_then_stop(&s, STOPS_AT_S, PEAK_SPEED_AT_S + PEAK_WINDOW_S + 0.01);
        let (mut worst, mut count) = (0.0f64, 0);
        for t in ticks
            .iter()
            .filter(|t| (t.time_s - PEAK_SPEED_AT_S).abs() <= PEAK_WINDOW_S)
        {
            let v = t.q_dot_ref_m_per_s;
            assert!(v.amin() > 50.0 * BREAKAWAY_VELOCITY_M_PER_S / 10.0, "{v}");
            let h = 1e-3;
            let g_dot = (gravity_at(t.time_s + h) - gravity_at(t.time_s - h)) / (2.0 * h);
            let g = static_forces(&p, &t.pose_ref).expect("statics");
            let load_share = k_inv * (g - k_inv * g_dot * KD_N_S_PER_M);
            let friction_n =
                Vector6::from_fn(|i, _| COULOMB_N[i] * v[i].signum() + VISCOUS_N_S_PER_M * v[i]);
            let measured = t.error_m - load_share;
            let exact = k_inv * friction_n;
            for i in 0..6 {
                let textbook = friction_n[i] / KP_N_PER_M;
                let miss = (measured[i] - exact[i]).abs() / textbook.abs();
                worst = worst.max(miss);
                assert!(
                    miss < FRICTION_SHARE,
                    "{model}, t = {:.4} s, slider {}: friction's share {:.3} um, expected \
                     K^-1 F_f = {:.3} um",
                    t.time_s,
                    i + 1,
                    measured[i] * 1e6,
                    exact[i] * 1e6
                );
                assert!(
                    (measured[i] - textbook).abs()
                        < (FRICTION_SHARE + share) * friction_n.amax() / KP_N_PER_M,
                    "{model}, slider {}: {:.3} um vs (F_C + f |v|) / K_p = {:.3} um",
                    i + 1,
                    measured[i] * 1e6,
                    textbook * 1e6
                );
            }
            count += 1;
        }
        assert!(count > 100, "{count} ticks in the window");
        eprintln!(
            "{model}: the friction's share of the error within {:.2} % of K^-1 F_f \
             (geometric stiffness {:.2} % of K_p)",
            worst * 100.0,
            share * 100.0
        );
    }
}

/// A friction force held at rest is at most the breakaway force; the LuGre slider's measured hold
/// may drift by this share of it over the last second (LuGre's bristles creep a little under a
/// force below breakaway, the model's known drift); measured 1.9 % at most.
const LUGRE_DRIFT: f64 = 0.05;
/// The hold is read through the error: one encoder count times K (1 mN) and a DAC count (3.3 mN).
const HOLD_READING_N: f64 = 5e-3;

/// After the motion stops, the slider rests where the loop's force minus the gravity load is a
/// friction force the bearing can hold at rest: |K e - G| <= F_brk, i.e. the slider rests within
/// +-F_brk / K_p of its reference plus the gravity offset (with no Stribeck hump, F_brk = F_C:
/// +-F_C / K_p). LuGre sticks there: its bristles hold any force below g(0) = F_brk, so the slider
/// stops short of the reference, where the sliding friction left it (more than half F_C away from
/// the centre), and stays. The Stribeck model cannot stick: it is a smooth function of velocity, a
/// steep viscous term near rest (slope 1.7-4.2 kN s/m here), so under the loop's spring the
/// slider creeps on to the centre with a time constant slope / K_p = 0.17-0.42 s. That is why the test of
/// the band is LuGre's; the Stribeck creep is asserted as the contrast.
#[test]
fn after_the_motion_stops_lugre_friction_holds_the_slider_inside_its_breakaway_band() {
    let p = platform();
    let s = spec(
        "native:pid",
        slow_sine(&p),
        HOLD_S,
        2.0,
        &pd(KP_N_PER_M, KD_N_S_PER_M),
        MachineAsBuilt::ideal(),
    );
    let rest_pose = s.plan().at(STOPS_AT_S).expect("ik").pose;
    let k = loop_stiffness(&p, &rest_pose, KP_N_PER_M);
    let g = static_forces(&p, &rest_pose).expect("statics");
    let end_s = STOPS_AT_S + 1.5;
    // The friction force the bearing holds, read from the error: K e - G(q_ref).
    let held = |t: &Tick| k * t.error_m - g;
    for (model, ratio) in [
        ("lugre", BREAKAWAY_OVER_COULOMB),
        ("lugre", 1.0),
        ("stribeck", BREAKAWAY_OVER_COULOMB),
    ] {
        let mut s = s.clone();
        s.rig.machine = Arc::new(friction_rig(model, ratio));
        let ticks = run_then_stop(&s, STOPS_AT_S, end_s);
        let last_second: Vec<&Tick> = ticks.iter().filter(|t| t.time_s >= end_s - 1.0).collect();
        let first = held(last_second[0]);
        let last = held(last_second[last_second.len() - 1]);
        let label = format!("{model}, F_brk = {ratio} F_C");
        eprintln!(
            "{label}: held at rest, over F_brk: {:.3?} (1 s earlier {:.3?})",
            last.iter()
                .zip(COULOMB_N)
                .map(|(f, c)| f / (c * ratio))
                .collect::<Vec<_>>(),
            first
                .iter()
                .zip(COULOMB_N)
                .map(|(f, c)| f / (c * ratio))
                .collect::<Vec<_>>()
        );
        for i in 0..6 {
            let breakaway = COULOMB_N[i] * ratio;
            if model == "stribeck" {
                assert!(
                    last[i].abs() < 0.1 * breakaway,
                    "{label}, slider {}: {} N held, it should have crept on",
                    i + 1,
                    last[i]
                );
                continue;
            }
            for t in &last_second {
                let f = held(t)[i];
                assert!(
                    f.abs() <= breakaway + HOLD_READING_N,
                    "{label}, t = {:.3} s, slider {}: {f} N held, beyond F_brk = {breakaway} N",
                    t.time_s,
                    i + 1
                );
            }
            assert!(
                last[i].abs() > 0.5 * COULOMB_N[i],
                "{label}, slider {}: {} N held: it did not stick",
                i + 1,
                last[i]
            );
            assert!(
                (last[i] - first[i]).abs() < LUGRE_DRIFT * breakaway + HOLD_READING_N,
                "{label}, slider {}: drifted from {} N to {} N",
                i + 1,
                first[i],
                last[i]
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// A constant force, and the command chain, against a PD loop at rest.

/// The last following error of a run (m): the loop at rest after 1 s.
fn rest_error(r: &RunRecord) -> Vector6<f64> {
    r.samples.last().expect("samples").error_m
}

/// Holds home for 1 s (0.5 s hold, 0.5 s of zero motion: the PD loop settles in 0.2 s) under
/// `controller` with `set` on `machine`.
fn held_at_home(controller: &str, set: &[String], machine: MachineAsBuilt) -> Vector6<f64> {
    let p = platform();
    rest_error(&run(&spec(controller, at_rest(&p), 0.5, 0.5, set, machine)))
}

fn assert_within(what: &str, got: &Vector6<f64>, expected: &Vector6<f64>, tol_m: f64) {
    for i in 0..6 {
        assert!(
            (got[i] - expected[i]).abs() < tol_m,
            "{what}, slider {}: {:.3} um, expected {:.3} um (within {:.3} um)",
            i + 1,
            got[i] * 1e6,
            expected[i] * 1e6,
            tol_m * 1e6
        );
    }
}

/// A constant force F along +e on each slider (a cable chain with force_n = F, no stiffness or
/// drag) moves a PD loop's rest position by F / K_p along +e: the error q_ref - q drops by F / K_p
/// against the ideal rig's (K^-1 F exactly, to the quantisation; F / K_p to the geometric
/// stiffness's share of the largest F). The ideal rig's own rest error is the gravity load's,
/// K^-1 G (G / K_p = 946 um; K^-1 G = 949 um).
#[test]
fn a_constant_cable_force_moves_the_rest_position_by_its_force_over_kp() {
    let p = platform();
    let k = loop_stiffness(&p, &p.home(), KP_N_PER_M);
    let k_inv = k.try_inverse().expect("regular");
    let g = static_forces(&p, &p.home()).expect("statics");
    let set = pd(KP_N_PER_M, KD_N_S_PER_M);
    let ideal = held_at_home("native:pid", &set, MachineAsBuilt::ideal());
    assert_within("ideal rig", &ideal, &(k_inv * g), QUANTISATION_M);
    let f = Vector6::new(0.8, -0.5, 1.2, 0.3, -1.0, 0.6);
    let cable = held_at_home(
        "native:pid",
        &set,
        rig(&format!("[sliders.cable]\nforce_n = {:?}\n", f.as_slice())),
    );
    let change = cable - ideal;
    eprintln!(
        "error change {:.3?} um; -F / K_p {:.3?} um",
        (change * 1e6).as_slice(),
        (-f / KP_N_PER_M * 1e6).as_slice()
    );
    assert_within("K^-1 F", &change, &-(k_inv * f), QUANTISATION_M);
    let share = geometric_share(&k, KP_N_PER_M);
    assert_within(
        "F / K_p",
        &change,
        &(-f / KP_N_PER_M),
        share * f.amax() / KP_N_PER_M + QUANTISATION_M,
    );
}

/// The command chain as built scales every force the controller commands by its gain k before the
/// current loop, and adds offset_v x analog_a_per_v x K_f of force (the drive input's offset turned
/// into current, times the motor's force constant). What is tested, at rest at home under gravity
/// G with a PD loop without integral action:
/// (a) nominal chain: e = K^-1 G (G / K_p to the geometric share);
/// (b) gain k: the loop's stiffness scales with k, e = (k K_p I + K_g)^-1 G, i.e. G / (k K_p);
/// (b') gain k with the exact full-rate inverse-dynamics feedforward G added (native:feedforward,
///     ki = 0): the chain delivers k G, the loop makes up (1 - k) G, e = (k K_p I + K_g)^-1 (1 - k) G,
///     i.e. (1 - k) G / (k K_p); with k > 1 the feedforward pushes too hard and e turns negative;
/// (c) offset o on top of gain k: e changes by -(k K_p I + K_g)^-1 o a K_f against (b), i.e.
///     -o a K_f / (k K_p): the offset's force along +e.
#[test]
fn a_command_gain_scales_the_loop_and_an_offset_adds_its_force_over_the_scaled_stiffness() {
    let p = platform();
    let g = static_forces(&p, &p.home()).expect("statics");
    let a_per_v = p.actuation().analog_a_per_v;
    let kf = p.actuation().force_constant_n_per_a;
    let pd_set = pd(KP_N_PER_M, KD_N_S_PER_M);
    let mut ff_set = pd_set.clone();
    ff_set.push("mode=full_rate".into());
    let nominal = held_at_home("native:pid", &pd_set, MachineAsBuilt::ideal());
    let k_nominal = loop_stiffness(&p, &p.home(), KP_N_PER_M);
    assert_within(
        "(a) nominal",
        &nominal,
        &(k_nominal.try_inverse().expect("regular") * g),
        QUANTISATION_M,
    );
    let geometric = geometric_share(&k_nominal, KP_N_PER_M);
    for gain in [0.9, 1.1] {
        let k = loop_stiffness(&p, &p.home(), gain * KP_N_PER_M);
        let k_inv = k.try_inverse().expect("regular");
        // The geometric share of the weaker loop, on the largest force the test holds.
        let share = geometric / gain;
        let chain = rig(&format!("[chain]\ncommand_gain = {gain}\n"));
        let pd_only = held_at_home("native:pid", &pd_set, chain.clone());
        assert_within(
            &format!("(b) k = {gain}"),
            &pd_only,
            &(k_inv * g),
            QUANTISATION_M,
        );
        assert_within(
            &format!("(b) k = {gain}, G / (k K_p)"),
            &pd_only,
            &(g / (gain * KP_N_PER_M)),
            share * g.amax() / (gain * KP_N_PER_M) + QUANTISATION_M,
        );
        let with_ff = held_at_home("native:feedforward", &ff_set, chain);
        let rest = g * (1.0 - gain);
        assert_within(
            &format!("(b') k = {gain}"),
            &with_ff,
            &(k_inv * rest),
            QUANTISATION_M,
        );
        assert_within(
            &format!("(b') k = {gain}, (1 - k) G / (k K_p)"),
            &with_ff,
            &(rest / (gain * KP_N_PER_M)),
            share * rest.amax() / (gain * KP_N_PER_M) + QUANTISATION_M,
        );
        eprintln!(
            "k = {gain}: PD {:.2} um (G / (k K_p) = {:.2}); with feedforward {:.2} um \
             ((1 - k) G / (k K_p) = {:.2})",
            pd_only[0] * 1e6,
            g[0] / (gain * KP_N_PER_M) * 1e6,
            with_ff[0] * 1e6,
            rest[0] / (gain * KP_N_PER_M) * 1e6
        );
        let offset_v = [0.02, -0.015, 0.01, 0.0, -0.03, 0.025];
        let offset = held_at_home(
            "native:pid",
            &pd_set,
            rig(&format!(
                "[chain]\ncommand_gain = {gain}\ncommand_offset_v = {offset_v:?}\n"
            )),
        );
        let force = Vector6::from_fn(|i, _| offset_v[i] * a_per_v * kf);
        let change = offset - pd_only;
        eprintln!(
            "k = {gain}: offsets change the error by {:.2?} um (-o a K_f / (k K_p) = {:.2?})",
            (change * 1e6).as_slice(),
            (-force / (gain * KP_N_PER_M) * 1e6).as_slice()
        );
        assert_within(
            &format!("(c) k = {gain}"),
            &change,
            &-(k_inv * force),
            QUANTISATION_M,
        );
        assert_within(
            &format!("(c) k = {gain}, -o a K_f / (k K_p)"),
            &change,
            &(-force / (gain * KP_N_PER_M)),
            share * force.amax() / (gain * KP_N_PER_M) + QUANTISATION_M,
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Cogging in closed loop.

/// The stiff PD loop of the cogging test: K_p = 100 kN/m and K_d = 840 N s/m (26.5 Hz, damping
/// ratio 0.7 on 3.6 kg), so that the cogging force, which changes at up to 2.4 Hz as the slider
/// crosses the poles, is answered nearly statically.
const COGGING_KP_N_PER_M: f64 = 1e5;
const COGGING_KD_N_S_PER_M: f64 = 840.0;

/// The loop answers a slowly changing force F(t) with e = -F(t - tau) / K_p, tau = K_d / K_p
/// (1 / (K_p + K_d s) to first order); what is left is second order in w tau and w^2 m / K_p,
/// which nearly cancel at a damping ratio of 0.7, and the encoder count on a 20 um signal.
/// Measured: 0.52 % RMS of the cogging's share (8 % without the lag); 2 %.
const COGGING_SHARE: f64 = 0.02;

/// Cogging in closed loop: while the platform moves slowly (the sliders cross three 12 mm pole
/// pitches), the error minus the ideal rig's is -F_cog(q) / K_p at the slider's position q, the
/// minus because the cogging force acts along +e and the loop needs that much less; a force that
/// changes as the slider moves reaches the error after the loop's lag K_d / K_p (21 servo
/// periods here). The cogging force is computed here from the rig's pitch, amplitude and phases.
#[test]
fn cogging_shows_in_the_following_error_as_its_force_over_kp_at_the_sliders_position() {
    let p = platform();
    let pitch_m = 0.012;
    let amplitude_n = 2.0;
    let phases = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
    let cogging = rig(&format!(
        "[sliders.cogging]\npitch_m = {pitch_m}\n[[sliders.cogging.harmonic]]\norder = 1\n\
         amplitude_n = {amplitude_n}\nphase_rad = {phases:?}\n"
    ));
    let cogging_n = |q: f64, i: usize| amplitude_n * (2.0 * PI * q / pitch_m + phases[i]).sin();
    let set = pd(COGGING_KP_N_PER_M, COGGING_KD_N_S_PER_M);
    let as_built = run(&spec(
        "native:pid",
        slow_sine(&p),
        HOLD_S,
        2.0,
        &set,
        cogging,
    ));
    let ideal = run(&spec(
        "native:pid",
        slow_sine(&p),
        HOLD_S,
        2.0,
        &set,
        MachineAsBuilt::ideal(),
    ));
    let dt = as_built.summary.servo_period_s;
    let lag = (COGGING_KD_N_S_PER_M / COGGING_KP_N_PER_M / dt).round() as usize;
    let (mut residual, mut signal) = (0.0, 0.0);
    let (mut travel_lo, mut travel_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in lag..as_built.samples.len() {
        let (now, then) = (&as_built.samples[k], &as_built.samples[k - lag]);
        if now.time_s < 0.3 {
            continue; // the start: the drives take up the load
        }
        travel_lo = travel_lo.min(now.q_m[0]);
        travel_hi = travel_hi.max(now.q_m[0]);
        for i in 0..6 {
            let change = now.error_m[i] - ideal.samples[k].error_m[i];
            let expected = -cogging_n(then.q_m[i], i) / COGGING_KP_N_PER_M;
            residual += (change - expected).powi(2);
            signal += expected.powi(2);
        }
    }
    let share = (residual / signal).sqrt();
    eprintln!(
        "cogging: the sliders travel {:.1} pole pitches; the error's change misses \
         -F_cog(q) / K_p by {:.2} % RMS",
        (travel_hi - travel_lo) / pitch_m,
        share * 100.0
    );
    assert!(
        (travel_hi - travel_lo) > 2.5 * pitch_m,
        "the sliders cross the poles"
    );
    assert!(share < COGGING_SHARE, "{:.2} % RMS", share * 100.0);
}

// ---------------------------------------------------------------------------------------------
// Both plants, the paper's machine.

/// The plants' slider errors may differ by this over the motion: measured 0.20 um, two encoder
/// counts (the ideal rig: 0.10 um), so under the loop the plants agree to the encoder's
/// quantisation; rapier's first-order integration (2.5 um open loop over 0.5 s, README) is held
/// by the servo's 10 N/mm. 1 um is five times the measurement.
const PLANTS_MOTION_M: f64 = 1e-6;
/// ... and over the hold, which starts with the platform falling for half a millisecond until the
/// drives deliver (rig.rs): measured 1.0 um, rapier's first-order error on that jolt; 3 um, the
/// README's bound for rapier's open-loop error on the paper's motion.
const PLANTS_HOLD_M: f64 = 3e-6;

/// The rapier and the reduced plant carry every imperfection of the paper's machine as built
/// (zhai2024) the same way: under the PMAC servo with the paper's feedforward, the SPLINE1
/// reference and the 0.442 ms servo period, z = 20 mm cos(pi t) for 2 s after a 0.5 s hold, their
/// slider errors agree within the bounds above, while the imperfections themselves move the error
/// by hundreds of micrometres against the ideal rig.
#[test]
fn both_plants_carry_the_paper_machine_alike_in_closed_loop() {
    let p = platform();
    let set: Vec<String> = ["ix30=1650", "ix31=9700", "ix32=9572", "feedforward=paper"]
        .map(String::from)
        .to_vec();
    let record = |plant: PlantKind, machine: MachineAsBuilt| {
        let motion = Motion::sine(p.home(), Axis::Z, 0.02, 0.5, 0.0);
        let mut s = spec("native:pmac", motion, 0.5, 2.0, &set, machine);
        s.rig.plant = plant;
        s.rig.settings = sim_lab::run::servo_settings(0.442e-3).expect("0.442 ms");
        s.trajectory = sim_control::plan::Trajectory::Spline1 { segment_s: 0.05 };
        run(&s)
    };
    let zhai = MachineAsBuilt::load("zhai2024").expect("shipped rig");
    let rapier = record(PlantKind::Rapier, zhai.clone());
    let reduced = record(PlantKind::Reduced, zhai);
    let ideal = record(PlantKind::Reduced, MachineAsBuilt::ideal());
    assert_eq!(rapier.samples.len(), reduced.samples.len());
    let (mut hold, mut motion, mut effect) = (0.0f64, 0.0f64, 0.0f64);
    for ((a, b), c) in rapier
        .samples
        .iter()
        .zip(&reduced.samples)
        .zip(&ideal.samples)
    {
        let d = (a.error_m - b.error_m).amax();
        if a.time_s < 0.5 {
            hold = hold.max(d);
        } else {
            motion = motion.max(d);
        }
        effect = effect.max((b.error_m - c.error_m).amax());
    }
    eprintln!(
        "rapier - reduced: {:.3} um over the hold, {:.3} um over the motion; the machine as \
         built against the ideal rig: {:.1} um",
        hold * 1e6,
        motion * 1e6,
        effect * 1e6
    );
    assert!(motion < PLANTS_MOTION_M, "{motion:e} m over the motion");
    assert!(hold < PLANTS_HOLD_M, "{hold:e} m over the hold");
    assert!(
        effect > 100.0 * PLANTS_MOTION_M,
        "the imperfections show: {effect:e} m"
    );
}
