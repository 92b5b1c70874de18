//! Accuracy checks of the plants against the virtual-work model, each a figure beside its bound.
//! `sim validate` prints them; the crate's tests assert them.
//!
//! Know the physics first: held at constant slider forces the mechanism is unstable (negative geometric
//! stiffness; at home the tilt, yaw, heave and lateral modes grow at about 5.7, 4.0, 3.2 and 1.9 per
//! second). Open-loop agreement is therefore only meaningful over short windows (0.5 s); the 4 s checks
//! add a weak PD loop on the sliders and measure how little it has to do.

use nalgebra::Vector6;
use sim_model::dynamics::{inverse_dynamics_at, static_forces};
use sim_model::kinematics::{inverse_kinematics, jacobian};
use sim_model::motion::Sine;
use sim_model::{Axis, Motion, Platform};

use crate::plant::{PlantError, PlantKind, PlantState};
use crate::{PlantSettings, build_plant};

/// The planned slider motion and the inverse-dynamics forces at time t.
pub struct Planned {
    /// Slider positions along their rails (m), by inverse kinematics of the motion's pose.
    pub q_m: Vector6<f64>,
    /// Slider velocities (m/s): the Jacobian times the motion's twist.
    pub q_dot: Vector6<f64>,
    /// Slider forces of the virtual-work inverse dynamics (N, along each rail).
    pub force_n: Vector6<f64>,
}

/// Planned slider positions, speeds and forces of a motion at `t_s`.
pub fn planned(p: &Platform, motion: &Motion, t_s: f64) -> Result<Planned, PlantError> {
    let s = motion.sample(t_s);
    let at = |reason| PlantError::Kinematics {
        time_s: t_s,
        reason,
    };
    let cfg = inverse_kinematics(p, &s.pose).map_err(at)?;
    let force_n = inverse_dynamics_at(p, &cfg, &s.twist, &s.accel).map_err(at)?;
    Ok(Planned {
        q_m: cfg.q_m(),
        q_dot: jacobian(&cfg) * s.twist,
        force_n,
    })
}

/// A weak slider PD loop: about 30 rad/s on a few kilograms, five times the fastest unstable mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeakPd {
    /// Position gain on each slider's error (N/m); 4000 by default.
    pub kp_n_per_m: f64,
    /// Velocity gain on each slider's speed error (N s/m); 250 by default.
    pub kd_n_s_per_m: f64,
}

impl Default for WeakPd {
    fn default() -> Self {
        WeakPd {
            kp_n_per_m: 4000.0,
            kd_n_s_per_m: 250.0,
        }
    }
}

impl WeakPd {
    /// The loop's slider forces (N) for the planned motion `reference` and the plant's state.
    pub fn force(&self, reference: &Planned, state: &PlantState) -> Vector6<f64> {
        (reference.q_m - state.q_m) * self.kp_n_per_m
            + (reference.q_dot - state.q_dot_m_per_s) * self.kd_n_s_per_m
    }
}

/// What a tracking run measured.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TrackingFigures {
    /// Largest |q_plant - q_planned| over sliders and time (m).
    pub max_slider_error_m: f64,
    /// Largest leg-top to platform-joint distance (m).
    pub max_closure_gap_m: f64,
    /// Largest |PD force| over the largest |inverse-dynamics force| (0 without PD).
    pub pd_share: f64,
    /// Largest |inverse-dynamics force| over sliders and time (N).
    pub peak_model_force_n: f64,
    /// Plant steps taken: the duration over the step length, rounded.
    pub steps: usize,
}

/// Drives a plant with the inverse-dynamics forces of `motion` from its initial state for `duration_s`,
/// with an optional PD loop on the slider errors. The force of each step is the model's at the middle
/// of the step (a zero-order hold of the midpoint is second-order accurate).
pub fn track(
    p: &Platform,
    kind: PlantKind,
    settings: &PlantSettings,
    motion: &Motion,
    duration_s: f64,
    pd: Option<WeakPd>,
) -> Result<TrackingFigures, PlantError> {
    let s0 = motion.sample(0.0);
    let mut plant = build_plant(kind, p, settings, &s0.pose, &s0.twist)?;
    let dt = plant.dt_s();
    let steps = (duration_s / dt).round() as usize;
    let mut fig = TrackingFigures {
        steps,
        ..TrackingFigures::default()
    };
    let mut peak_pd: f64 = 0.0;
    // The reference at the start of each step is the one measured against at the end of the last.
    let mut reference = planned(p, motion, 0.0)?;
    for k in 0..steps {
        let t = k as f64 * dt;
        let model = planned(p, motion, t + 0.5 * dt)?.force_n;
        let mut force = model;
        if let Some(g) = pd {
            let fb = g.force(&reference, &plant.state());
            peak_pd = peak_pd.max(fb.amax());
            force += fb;
        }
        fig.peak_model_force_n = fig.peak_model_force_n.max(model.amax());
        plant.set_forces(&force)?;
        plant.step()?;
        let st = plant.state();
        reference = planned(p, motion, st.time_s)?;
        fig.max_slider_error_m = fig.max_slider_error_m.max((st.q_m - reference.q_m).amax());
        fig.max_closure_gap_m = fig.max_closure_gap_m.max(plant.closure_gap_m());
    }
    fig.pd_share = if fig.peak_model_force_n > 0.0 {
        peak_pd / fig.peak_model_force_n
    } else {
        0.0
    };
    Ok(fig)
}

/// Drives the rapier and the reduced plant with the same forces (the model's, plus each one's own weak
/// PD loop when `pd` is given) and returns the largest slider-position difference between them (m).
pub fn compare_plants(
    p: &Platform,
    settings: &PlantSettings,
    motion: &Motion,
    duration_s: f64,
    pd: Option<WeakPd>,
) -> Result<f64, PlantError> {
    let s0 = motion.sample(0.0);
    let mut a = build_plant(PlantKind::Rapier, p, settings, &s0.pose, &s0.twist)?;
    let mut b = build_plant(PlantKind::Reduced, p, settings, &s0.pose, &s0.twist)?;
    let dt = a.dt_s();
    let mut worst: f64 = 0.0;
    for k in 0..(duration_s / dt).round() as usize {
        let t = k as f64 * dt;
        let model = planned(p, motion, t + 0.5 * dt)?.force_n;
        let now = planned(p, motion, t)?;
        for plant in [&mut a, &mut b] {
            let mut f = model;
            if let Some(g) = pd {
                f += g.force(&now, &plant.state());
            }
            plant.set_forces(&f)?;
            plant.step()?;
        }
        worst = worst.max((a.state().q_m - b.state().q_m).amax());
    }
    Ok(worst)
}

/// Largest acceleration of any body after one step held at the static forces of the home pose
/// (m/s^2; the angular part of the platform is weighted by the characteristic length).
pub fn static_acceleration(
    p: &Platform,
    kind: PlantKind,
    settings: &PlantSettings,
) -> Result<f64, PlantError> {
    let mut plant = build_plant(kind, p, settings, &p.home(), &Vector6::zeros())?;
    let f = static_forces(p, &p.home()).map_err(|reason| PlantError::Kinematics {
        time_s: 0.0,
        reason,
    })?;
    plant.set_forces(&f)?;
    plant.step()?;
    let st = plant.state();
    let dt = plant.dt_s();
    let lin = st.accel.fixed_rows::<3>(0).amax();
    let ang = st.accel.fixed_rows::<3>(3).amax() * p.characteristic_length_m();
    // Sliders (and through the kinematics the legs) start at rest: their speed after one step over dt.
    let slider = st.q_dot_m_per_s.amax() / dt;
    Ok(lin.max(ang).max(slider))
}

/// The paper's tracking motion z = A cos(pi t) about home.
pub fn paper_motion(p: &Platform, amplitude_m: f64) -> Motion {
    Motion::sine(p.home(), Axis::Z, amplitude_m, 0.5, 0.0)
}

/// A combined motion on all six axes, starting at rest (all cosines).
pub fn six_axis_motion(p: &Platform) -> Motion {
    let mut m = Motion::sine(p.home(), Axis::X, 0.010, 0.7, 0.0);
    for (axis, amplitude, freq_hz) in [
        (Axis::Y, 0.008, 0.9),
        (Axis::Z, 0.010, 0.5),
        (Axis::Alpha, 1f64.to_radians(), 0.6),
        (Axis::Beta, 1f64.to_radians(), 0.8),
        (Axis::Gamma, 1.5f64.to_radians(), 0.45),
    ] {
        m.sines.push(Sine {
            axis,
            amplitude,
            freq_hz,
            phase_rad: 0.0,
        });
    }
    m
}

/// One line of the validation report.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// What was checked: the plant, the motion, the duration and the figure.
    pub name: String,
    /// The figure measured, in `unit`.
    pub value: f64,
    /// The largest value that passes, in `unit` (a constant of [`bounds`]).
    pub bound: f64,
    /// The unit of `value` and `bound` (`m`, `m/s^2`); empty for a ratio.
    pub unit: &'static str,
}

impl Check {
    /// Whether the figure is within its bound (value <= bound).
    pub fn passed(&self) -> bool {
        self.value <= self.bound
    }
}

/// The accuracy bounds the plants are held to, each with where it comes from.
pub mod bounds {
    /// Loop closure during the paper's and six-axis motions: 1 um.
    pub const CLOSURE_GAP_M: f64 = 1e-6;
    /// Open loop, z = 10 mm cos(pi t), 0.5 s: 3 um.
    pub const OPEN_LOOP_Z_M: f64 = 3e-6;
    /// Open loop, six-axis motion, 0.5 s: 20 um.
    pub const OPEN_LOOP_SIX_AXIS_M: f64 = 20e-6;
    /// Stabilised, 4 s: the PD part stays below 1 % of the peak model force ...
    pub const PD_SHARE: f64 = 0.01;
    /// ... and the slider error below 10 um.
    pub const STABILISED_ERROR_M: f64 = 10e-6;
    /// Statics at home: every body's acceleration below 1e-6 m/s^2 at the first step.
    pub const STATIC_ACCEL_M_PER_S2: f64 = 1e-6;
    /// Rapier against reduced: 3 um over 0.5 s open loop on the paper's motion, 10 um over 4 s
    /// stabilised. The reduced plant sits within 0.01 um of the model, so on the six-axis motion the
    /// comparison measures rapier's own first-order error and takes the six-axis model bound (20 um).
    pub const PLANTS_OPEN_LOOP_M: f64 = 3e-6;
    /// Rapier against reduced, six-axis motion, 0.5 s open loop: the six-axis model bound (20 um).
    pub const PLANTS_OPEN_LOOP_SIX_AXIS_M: f64 = OPEN_LOOP_SIX_AXIS_M;
    /// Rapier against reduced, six-axis motion with the weak PD loop, 4 s: 10 um.
    pub const PLANTS_STABILISED_M: f64 = 10e-6;
    /// The reduced plant against the model, open loop 0.5 s: well under 0.1 um.
    pub const REDUCED_OPEN_LOOP_M: f64 = 0.1e-6;
}

/// The motions the checks run: the paper's at 10 mm and 60 mm, the six-axis one, and the weak PD
/// loop of the stabilised runs.
struct Motions {
    z: Motion,
    z60: Motion,
    six: Motion,
    pd: Option<WeakPd>,
}

/// The lines of the validation report, in the order their checks ran.
struct Report {
    out: Vec<Check>,
}

impl Report {
    /// Adds the line `name`: the figure `value` beside its `bound`, both in `unit`.
    fn add(&mut self, name: &str, value: f64, bound: f64, unit: &'static str) {
        self.out.push(Check {
            name: name.to_string(),
            value,
            bound,
            unit,
        });
    }
}

/// Runs every check at the given settings.
pub fn run_all(p: &Platform, settings: &PlantSettings) -> Result<Vec<Check>, PlantError> {
    let m = Motions {
        z: paper_motion(p, 0.010),
        z60: paper_motion(p, 0.060),
        six: six_axis_motion(p),
        pd: Some(WeakPd::default()),
    };
    let mut report = Report { out: Vec::new() };
    rapier_checks(p, settings, &m, &mut report)?;
    reduced_checks(p, settings, &m, &mut report)?;
    Ok(report.out)
}

/// The rapier plant's checks: open loop and stabilised tracking of the paper's and the six-axis
/// motions, loop closure, and statics at home.
fn rapier_checks(
    p: &Platform,
    settings: &PlantSettings,
    m: &Motions,
    report: &mut Report,
) -> Result<(), PlantError> {
    use bounds::*;
    let (z, z60, six, pd) = (&m.z, &m.z60, &m.six, m.pd);
    let rz = track(p, PlantKind::Rapier, settings, z, 0.5, None)?;
    report.add(
        "rapier open loop, z = 10 mm cos(pi t), 0.5 s: slider error",
        rz.max_slider_error_m,
        OPEN_LOOP_Z_M,
        "m",
    );
    let r6 = track(p, PlantKind::Rapier, settings, six, 0.5, None)?;
    report.add(
        "rapier open loop, six-axis motion, 0.5 s: slider error",
        r6.max_slider_error_m,
        OPEN_LOOP_SIX_AXIS_M,
        "m",
    );
    let sz = track(p, PlantKind::Rapier, settings, z60, 4.0, pd)?;
    report.add(
        "rapier closure gap, z = 60 mm cos(pi t), 4 s",
        sz.max_closure_gap_m,
        CLOSURE_GAP_M,
        "m",
    );
    let sz10 = track(p, PlantKind::Rapier, settings, z, 4.0, pd)?;
    report.add(
        "rapier stabilised, z = 10 mm, 4 s: PD share of peak force",
        sz10.pd_share,
        PD_SHARE,
        "",
    );
    report.add(
        "rapier stabilised, z = 10 mm, 4 s: slider error",
        sz10.max_slider_error_m,
        STABILISED_ERROR_M,
        "m",
    );
    let s6 = track(p, PlantKind::Rapier, settings, six, 4.0, pd)?;
    report.add(
        "rapier closure gap, six-axis motion, 4 s",
        s6.max_closure_gap_m,
        CLOSURE_GAP_M,
        "m",
    );
    report.add(
        "rapier stabilised, six-axis, 4 s: PD share of peak force",
        s6.pd_share,
        PD_SHARE,
        "",
    );
    report.add(
        "rapier stabilised, six-axis, 4 s: slider error",
        s6.max_slider_error_m,
        STABILISED_ERROR_M,
        "m",
    );
    let st = static_acceleration(p, PlantKind::Rapier, settings)?;
    report.add(
        "rapier statics at home: largest body acceleration, first step",
        st,
        STATIC_ACCEL_M_PER_S2,
        "m/s^2",
    );
    Ok(())
}

/// The reduced plant's checks, open loop against the model, and the two plants against each other
/// under the same forces.
fn reduced_checks(
    p: &Platform,
    settings: &PlantSettings,
    m: &Motions,
    report: &mut Report,
) -> Result<(), PlantError> {
    use bounds::*;
    let (z, six, pd) = (&m.z, &m.six, m.pd);
    let red = track(p, PlantKind::Reduced, settings, z, 0.5, None)?;
    report.add(
        "reduced open loop, z = 10 mm cos(pi t), 0.5 s: slider error",
        red.max_slider_error_m,
        REDUCED_OPEN_LOOP_M,
        "m",
    );
    let red6 = track(p, PlantKind::Reduced, settings, six, 0.5, None)?;
    report.add(
        "reduced open loop, six-axis motion, 0.5 s: slider error",
        red6.max_slider_error_m,
        REDUCED_OPEN_LOOP_M,
        "m",
    );
    let cz = compare_plants(p, settings, z, 0.5, None)?;
    report.add(
        "rapier vs reduced, same forces, z = 10 mm, 0.5 s open loop",
        cz,
        PLANTS_OPEN_LOOP_M,
        "m",
    );
    let c6 = compare_plants(p, settings, six, 0.5, None)?;
    report.add(
        "rapier vs reduced, same forces, six-axis, 0.5 s open loop",
        c6,
        PLANTS_OPEN_LOOP_SIX_AXIS_M,
        "m",
    );
    let cs = compare_plants(p, settings, six, 4.0, pd)?;
    report.add(
        "rapier vs reduced, weak PD, six-axis, 4 s",
        cs,
        PLANTS_STABILISED_M,
        "m",
    );
    Ok(())
}

/// Open-loop slider error of the rapier plant on z = 10 mm cos(pi t) over 0.5 s for each substep count.
pub fn substep_study(
    p: &Platform,
    settings: &PlantSettings,
    substeps: &[usize],
) -> Result<Vec<(usize, f64)>, PlantError> {
    let z = paper_motion(p, 0.010);
    substeps
        .iter()
        .map(|&n| {
            let mut s = *settings;
            s.rapier.substeps = n;
            Ok((
                n,
                track(p, PlantKind::Rapier, &s, &z, 0.5, None)?.max_slider_error_m,
            ))
        })
        .collect()
}
