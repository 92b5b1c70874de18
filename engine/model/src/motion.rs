//! Planned platform motions (sums of sines about the home pose) and the check that refuses an
//! unreachable or over-limit motion before anything runs.

use nalgebra::Vector6;

use crate::description::Platform;
use crate::dynamics::inverse_dynamics_at;
use crate::error::{LimitError, MotionError, Quantity};
use crate::kinematics::{
    self, accel_from_pose_rates, check_pose, inverse_kinematics, jacobian, twist_from_pose_rates,
};

/// One of the six pose coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Platform-origin x in the base frame (m); pose index 0.
    X,
    /// Platform-origin y in the base frame (m); pose index 1.
    Y,
    /// Platform-origin z in the base frame (m); pose index 2.
    Z,
    /// Rotation alpha about x in R = Rz(gamma) Ry(beta) Rx(alpha) (rad); pose index 3.
    Alpha,
    /// Rotation beta about y (rad); pose index 4.
    Beta,
    /// Rotation gamma about z (rad); pose index 5.
    Gamma,
}

impl Axis {
    /// The six axes in pose order.
    pub const ALL: [Axis; 6] = [
        Axis::X,
        Axis::Y,
        Axis::Z,
        Axis::Alpha,
        Axis::Beta,
        Axis::Gamma,
    ];

    /// Index into a pose vector.
    pub fn index(self) -> usize {
        self as usize
    }
    /// True for alpha, beta, gamma (amplitudes in rad).
    pub fn is_rotation(self) -> bool {
        self.index() >= 3
    }
    /// The lowercase name used in files, messages and on the command line (`x`, ..., `gamma`).
    pub fn name(self) -> &'static str {
        ["x", "y", "z", "alpha", "beta", "gamma"][self.index()]
    }
    /// Parses `x`, `y`, `z`, `alpha`, `beta`, `gamma`.
    pub fn parse(s: &str) -> Option<Axis> {
        Axis::ALL.into_iter().find(|a| a.name() == s)
    }
}

/// One sinusoidal component: `amplitude * cos(2 pi f t + phase)` on one pose coordinate.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Sine {
    /// The pose coordinate it moves.
    pub axis: Axis,
    /// m for x, y, z; rad for alpha, beta, gamma.
    pub amplitude: f64,
    /// Frequency f (Hz); zero or more, as the motion check requires.
    pub freq_hz: f64,
    /// Phase at t = 0 (rad).
    pub phase_rad: f64,
}

/// A motion about a centre pose: the sum of its sines, in the paper's form `home + A cos(2 pi f t)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Motion {
    /// The pose the sines are added to (m, rad), usually the platform's home.
    #[serde(serialize_with = "crate::canonical::vector")]
    pub centre: Vector6<f64>,
    /// The components, summed; several may share an axis.
    pub sines: Vec<Sine>,
}

/// Pose, pose rates and the twist and its derivative at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionSample {
    /// Pose (x, y, z in m; alpha, beta, gamma in rad).
    pub pose: Vector6<f64>,
    /// Time derivative of the pose coordinates (m/s, rad/s); the Euler-angle rates, not omega.
    pub pose_rate: Vector6<f64>,
    /// Second time derivative of the pose coordinates (m/s^2, rad/s^2).
    pub pose_acc: Vector6<f64>,
    /// [v; omega], base frame.
    pub twist: Vector6<f64>,
    /// [a; omega_dot], base frame.
    pub accel: Vector6<f64>,
}

impl Motion {
    /// A single sine on one axis about `centre`.
    pub fn sine(
        centre: Vector6<f64>,
        axis: Axis,
        amplitude: f64,
        freq_hz: f64,
        phase_rad: f64,
    ) -> Motion {
        Motion {
            centre,
            sines: vec![Sine {
                axis,
                amplitude,
                freq_hz,
                phase_rad,
            }],
        }
    }

    /// The pose alone at time `t_s` (the same numbers as `sample(t_s).pose`, without the rates).
    pub fn pose(&self, t_s: f64) -> Vector6<f64> {
        let mut pose = self.centre;
        for s in &self.sines {
            let w = 2.0 * std::f64::consts::PI * s.freq_hz;
            // sin_cos, as `sample` takes it: cos alone can differ in the last bit.
            let (_, cs) = (w * t_s + s.phase_rad).sin_cos();
            pose[s.axis.index()] += s.amplitude * cs;
        }
        pose
    }

    /// The motion's state at time `t_s`.
    pub fn sample(&self, t_s: f64) -> MotionSample {
        let mut pose = self.centre;
        let mut rate = Vector6::zeros();
        let mut acc = Vector6::zeros();
        for s in &self.sines {
            let w = 2.0 * std::f64::consts::PI * s.freq_hz;
            let (sn, cs) = (w * t_s + s.phase_rad).sin_cos();
            let i = s.axis.index();
            pose[i] += s.amplitude * cs;
            rate[i] -= s.amplitude * w * sn;
            acc[i] -= s.amplitude * w * w * cs;
        }
        MotionSample {
            pose,
            pose_rate: rate,
            pose_acc: acc,
            twist: twist_from_pose_rates(&pose, &rate),
            accel: accel_from_pose_rates(&pose, &rate, &acc),
        }
    }
}

/// The extremes a motion reaches, reported with the limits so a user sees the margins.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionReport {
    /// Samples checked over `[0, duration_s]`, both ends included.
    pub samples: usize,
    /// Each slider's lowest position (m), indexed by slider 0 to 5.
    pub q_min_m: Vector6<f64>,
    /// Each slider's highest position (m), indexed by slider 0 to 5.
    pub q_max_m: Vector6<f64>,
    /// The largest |q_dot| of any slider.
    pub max_slider_speed_m_per_s: f64,
    /// The largest |q_ddot| of any slider.
    pub max_slider_acceleration_m_per_s2: f64,
    /// The largest |tau| of any slider in the inverse dynamics.
    pub max_force_n: f64,
    /// The smallest |n.e| of any leg.
    pub min_leg_rail_cos: f64,
    /// The largest scaled condition number of the Jacobian.
    pub max_condition_number: f64,
    /// The largest speed of the platform origin, base frame.
    pub max_platform_speed_m_per_s: f64,
    /// The largest acceleration of the platform origin, base frame.
    pub max_platform_acceleration_m_per_s2: f64,
}

/// The most samples a motion check walks: 2.5e7, 10,000 s (2.8 h) at the paper's 2500 Hz servo
/// rate. A longer motion (or a duration and rate whose product overflows, or is not a number)
/// is refused before anything runs, instead of running for hours or counting to nothing.
pub const MAX_CHECKED_SAMPLES: f64 = 2.5e7;

/// Checks a motion: its sinusoids' values first (a frequency of zero or more, a finite amplitude
/// and phase: the one rule, whoever gave the motion), then over `[0, duration_s]` sampled at
/// `rate_hz`: reach, stroke, leg-to-rail angle,
/// condition number, translation and rotation range, platform and slider speed and acceleration, and
/// the slider force of the inverse dynamics against the drive chain's force limit. The first failure is
/// returned with its time, leg and quantity.
pub fn check_motion(
    p: &Platform,
    motion: &Motion,
    duration_s: f64,
    rate_hz: f64,
) -> Result<MotionReport, MotionError> {
    check_sines(motion)?;
    let n = sample_count(duration_s, rate_hz)?;
    let force_limit = p.actuation.force_limit_n();
    let mut rep = MotionReport {
        samples: n,
        q_min_m: Vector6::repeat(f64::INFINITY),
        q_max_m: Vector6::repeat(f64::NEG_INFINITY),
        max_slider_speed_m_per_s: 0.0,
        max_slider_acceleration_m_per_s2: 0.0,
        max_force_n: 0.0,
        min_leg_rail_cos: f64::INFINITY,
        max_condition_number: 0.0,
        max_platform_speed_m_per_s: 0.0,
        max_platform_acceleration_m_per_s2: 0.0,
    };
    for k in 0..n {
        let t = k as f64 / rate_hz;
        check_sample(p, motion, t, force_limit, &mut rep)?;
    }
    Ok(rep)
}

/// Checks each sinusoid's values: a frequency of zero or more, a finite amplitude and phase.
fn check_sines(motion: &Motion) -> Result<(), MotionError> {
    for (k, s) in motion.sines.iter().enumerate() {
        let refuse = |what, expected, found| MotionError::Sine {
            index: k + 1,
            axis: s.axis.name(),
            what,
            expected,
            found,
        };
        if !(s.freq_hz.is_finite() && s.freq_hz >= 0.0) {
            return Err(refuse(
                "frequency",
                "zero or a positive value in Hz",
                s.freq_hz,
            ));
        }
        if !s.amplitude.is_finite() {
            return Err(refuse("amplitude", "a finite value", s.amplitude));
        }
        if !s.phase_rad.is_finite() {
            return Err(refuse("phase", "a finite angle", s.phase_rad));
        }
    }
    Ok(())
}

/// The number of samples over `[0, duration_s]` at `rate_hz`, both ends included; refused past
/// [`MAX_CHECKED_SAMPLES`] or when the count is not a number.
fn sample_count(duration_s: f64, rate_hz: f64) -> Result<usize, MotionError> {
    let count = duration_s * rate_hz;
    if !(count.is_finite() && (0.0..=MAX_CHECKED_SAMPLES).contains(&count)) {
        return Err(MotionError::TooLong {
            duration_s,
            rate_hz,
            samples: count,
            max_samples: MAX_CHECKED_SAMPLES,
            max_s: MAX_CHECKED_SAMPLES / rate_hz,
        });
    }
    Ok(count.round() as usize + 1)
}

/// The error of a limit broken at `time_s`: `quantity` (of `leg`, 1-based, or of the platform)
/// at `value` beyond `limit`, both in `unit`.
fn limit_error(
    time_s: f64,
    leg: Option<usize>,
    quantity: Quantity,
    value: f64,
    limit: f64,
    unit: &'static str,
) -> MotionError {
    MotionError::Limit(LimitError {
        time_s: Some(time_s),
        leg,
        quantity,
        value,
        limit,
        unit,
    })
}

/// Checks the motion at time `t` (s): translation and rotation range, the pose (reach, stroke,
/// leg-to-rail angle, condition number), platform speed and acceleration, then each slider's
/// speed, acceleration and force; and widens the report's extremes by what the sample reaches.
fn check_sample(
    p: &Platform,
    motion: &Motion,
    t: f64,
    force_limit: f64,
    rep: &mut MotionReport,
) -> Result<(), MotionError> {
    let lim = &p.limits;
    let s = motion.sample(t);
    let at = |e: LimitError| {
        MotionError::Limit(LimitError {
            time_s: Some(t),
            ..e
        })
    };
    check_range(p, &s.pose, t)?;
    let cfg = inverse_kinematics(p, &s.pose)
        .map_err(|reason| MotionError::Kinematics { time_s: t, reason })?;
    let margins = check_pose(p, &cfg).map_err(at)?;
    let speed = s.twist.fixed_rows::<3>(0).norm();
    if speed > lim.platform_speed_m_per_s {
        return Err(limit_error(
            t,
            None,
            Quantity::PlatformSpeed,
            speed,
            lim.platform_speed_m_per_s,
            "m/s",
        ));
    }
    let acc = s.accel.fixed_rows::<3>(0).norm();
    if acc > lim.platform_acceleration_m_per_s2 {
        return Err(limit_error(
            t,
            None,
            Quantity::PlatformAcceleration,
            acc,
            lim.platform_acceleration_m_per_s2,
            "m/s^2",
        ));
    }
    let jac = jacobian(&cfg);
    let q_dot = jac * s.twist;
    let q_ddot = jac * s.accel + kinematics::bias_acceleration(p, &cfg, &s.twist);
    let force = inverse_dynamics_at(p, &cfg, &s.twist, &s.accel)
        .map_err(|reason| MotionError::Kinematics { time_s: t, reason })?;
    for i in 0..6 {
        let leg = Some(i + 1);
        if q_dot[i].abs() > lim.slider_speed_m_per_s {
            return Err(limit_error(
                t,
                leg,
                Quantity::SliderSpeed,
                q_dot[i],
                lim.slider_speed_m_per_s,
                "m/s",
            ));
        }
        if q_ddot[i].abs() > lim.slider_acceleration_m_per_s2 {
            return Err(limit_error(
                t,
                leg,
                Quantity::SliderAcceleration,
                q_ddot[i],
                lim.slider_acceleration_m_per_s2,
                "m/s^2",
            ));
        }
        if force[i].is_nan() || force[i].abs() > force_limit {
            return Err(limit_error(
                t,
                leg,
                Quantity::SliderForce,
                force[i],
                force_limit,
                "N",
            ));
        }
        rep.q_min_m[i] = rep.q_min_m[i].min(cfg.legs[i].q_m);
        rep.q_max_m[i] = rep.q_max_m[i].max(cfg.legs[i].q_m);
    }
    rep.max_slider_speed_m_per_s = rep.max_slider_speed_m_per_s.max(q_dot.amax());
    rep.max_slider_acceleration_m_per_s2 = rep.max_slider_acceleration_m_per_s2.max(q_ddot.amax());
    rep.max_force_n = rep.max_force_n.max(force.amax());
    rep.min_leg_rail_cos = rep.min_leg_rail_cos.min(margins.min_leg_rail_cos);
    rep.max_condition_number = rep.max_condition_number.max(margins.condition_number);
    rep.max_platform_speed_m_per_s = rep.max_platform_speed_m_per_s.max(speed);
    rep.max_platform_acceleration_m_per_s2 = rep.max_platform_acceleration_m_per_s2.max(acc);
    Ok(())
}

/// Checks the translation (m) and rotation (rad) of `pose` from home at time `t` (s) against
/// the limits' ranges, axis by axis.
fn check_range(p: &Platform, pose: &Vector6<f64>, t: f64) -> Result<(), MotionError> {
    let lim = &p.limits;
    for a in 0..3 {
        let d = pose[a] - p.home[a];
        if d.abs() > lim.translation_range_m[a] * (1.0 + 1e-12) {
            return Err(limit_error(
                t,
                None,
                Quantity::Translation,
                d,
                lim.translation_range_m[a].copysign(d),
                "m",
            ));
        }
        let r = pose[a + 3] - p.home[a + 3];
        if r.abs() > lim.rotation_range_rad[a] * (1.0 + 1e-12) {
            return Err(limit_error(
                t,
                None,
                Quantity::Rotation,
                r,
                lim.rotation_range_rad[a].copysign(r),
                "rad",
            ));
        }
    }
    Ok(())
}

/// How far the platform can go from home along one axis, in one direction, before a single-pose check
/// (reach, stroke, leg-to-rail angle, condition number) fails: bisection to 1e-6 of the search span.
pub fn reachable_extent(p: &Platform, axis: Axis, direction: f64, span: f64) -> f64 {
    let ok = |d: f64| {
        let mut pose = p.home;
        pose[axis.index()] += direction * d;
        inverse_kinematics(p, &pose)
            .ok()
            .is_some_and(|cfg| check_pose(p, &cfg).is_ok())
    };
    if ok(span) {
        return span;
    }
    // Scan first so a pocket of failure near home is not jumped over, then bisect the first failure.
    let steps = 200;
    let mut good = 0.0;
    for k in 1..=steps {
        let d = span * k as f64 / steps as f64;
        if !ok(d) {
            let (mut lo, mut hi) = (good, d);
            while hi - lo > 1e-6 * span {
                let mid = 0.5 * (lo + hi);
                if ok(mid) { lo = mid } else { hi = mid }
            }
            return lo;
        }
        good = d;
    }
    span
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_motion_passes_with_margins() {
        let p = Platform::default_platform().expect("default");
        let m = Motion::sine(p.home, Axis::Z, 0.06, 0.5, 0.0);
        let rep = check_motion(&p, &m, 2.0, 500.0).expect("z = 60 mm cos(pi t) is within limits");
        assert!(rep.max_force_n > 9.0 && rep.max_force_n < p.actuation.force_limit_n());
    }

    #[test]
    fn a_sinusoid_no_motion_can_have_is_refused_naming_it_and_zero_hz_is_a_hold() {
        let p = Platform::default_platform().expect("default");
        // 0 Hz: the platform held at +A, a motion like any other.
        assert!(
            check_motion(
                &p,
                &Motion::sine(p.home, Axis::Z, 0.01, 0.0, 0.0),
                1.0,
                500.0
            )
            .is_ok()
        );
        let mut two = Motion::sine(p.home, Axis::Z, 0.01, 0.5, 0.0);
        two.sines.push(Sine {
            axis: Axis::Alpha,
            amplitude: 0.01,
            freq_hz: 1.0,
            phase_rad: 0.0,
        });
        for (k, what, set) in [
            (
                0,
                "frequency",
                (|s: &mut Sine| s.freq_hz = -1.0) as fn(&mut Sine),
            ),
            (0, "frequency", |s: &mut Sine| s.freq_hz = f64::NAN),
            (1, "frequency", |s: &mut Sine| s.freq_hz = f64::INFINITY),
            (1, "amplitude", |s: &mut Sine| s.amplitude = f64::NAN),
            (0, "phase", |s: &mut Sine| s.phase_rad = f64::INFINITY),
        ] {
            let mut m = two.clone();
            set(&mut m.sines[k]);
            let e = check_motion(&p, &m, 1.0, 500.0)
                .expect_err(what)
                .to_string();
            let axis = if k == 0 { "z" } else { "alpha" };
            assert!(
                e.contains(&format!("sinusoid {} ({axis}): {what}", k + 1)),
                "{e}"
            );
        }
    }

    #[test]
    fn a_duration_too_long_to_check_or_count_is_refused_with_the_numbers() {
        let p = Platform::default_platform().expect("default");
        let m = Motion::sine(p.home, Axis::Z, 0.01, 0.5, 0.0);
        // 1e16 s at 2500 Hz overflowed the sample count to zero ("wrote 0 samples", exit 0); 1e9 s
        // ran for hours; NaN, infinity and a negative duration have no count.
        for (d, rate) in [
            (1e16, 2500.0),
            (1e9, 2500.0),
            (1.0, 1e12),
            (f64::NAN, 2500.0),
            (f64::INFINITY, 2500.0),
            (-1.0, 2500.0),
        ] {
            match check_motion(&p, &m, d, rate) {
                Err(e @ MotionError::TooLong { .. }) => {
                    let msg = e.to_string();
                    assert!(msg.contains("shorten the duration"), "{msg}");
                }
                other => panic!("{d} s at {rate} Hz: expected a refusal, got {other:?}"),
            }
        }
        // The limit itself passes: 10,000 s at 2500 Hz is the most.
        assert!((MAX_CHECKED_SAMPLES / 2500.0 - 10_000.0).abs() < 1e-9);
        assert!(check_motion(&p, &m, 2.0, 2500.0).is_ok());
    }

    #[test]
    fn over_stroke_is_refused_with_time_leg_and_quantity() {
        let p = Platform::default_platform().expect("default");
        let mut p2 = p.clone();
        p2.limits.translation_range_m.x = 1.0; // let the stroke be what fails
        let m = Motion::sine(p.home, Axis::X, 0.25, 0.5, 0.0);
        match check_motion(&p2, &m, 2.0, 500.0) {
            Err(MotionError::Limit(e)) => {
                assert_eq!(e.quantity, Quantity::Stroke);
                assert_eq!(e.time_s, Some(0.0));
                assert!(e.leg.is_some());
            }
            other => panic!("expected a stroke refusal, got {other:?}"),
        }
    }

    #[test]
    fn over_acceleration_is_refused() {
        let p = Platform::default_platform().expect("default");
        // 10 mm at 10 Hz: a = 0.01 (20 pi)^2 = 39.5 m/s^2 > 10 m/s^2.
        let m = Motion::sine(p.home, Axis::Z, 0.01, 10.0, 0.0);
        let e = check_motion(&p, &m, 1.0, 2500.0).expect_err("too fast");
        assert!(e.to_string().contains("acceleration"), "{e}");
    }
}
