// PID plus inverse-dynamics force feedforward, the paper's controller (sec. 3, Fig. 3).
//
// The PID is pid.rhai's, line for line (each script stands alone, so a copy can be edited freely).
// The feedforward is the force the controller's model says the planned motion needs, added at the
// drive's current loop. Two modes:
// - "paper": what the paper's Turbo PMAC could do. The planned pose is sampled every segment_s
//   (50 ms) at knots t_i = i T; the PVT SPLINE1 move through those points passes each knot at the
//   uniform-spline waypoint WP_i = (P_(i-1) + 4 P_i + P_(i+1)) / 6 (eq. 26), with pose rate
//   (P_(i+1) - P_(i-1)) / 2T and pose acceleration (P_(i+1) - 2 P_i + P_(i-1)) / T^2. The host computes
//   the inverse dynamics at each waypoint; the force is interpolated linearly to the servo rate and
//   delayed by delay_samples servo periods (3 in the paper).
// - "full_rate": the inverse dynamics of the reference at every servo period, no delay.
// The model's masses can be wrong on purpose: model_mass_error on every body (+0.1 = 10 % heavy),
// model_payload_error on the payload on top of it.

fn pid_params() {
    let m = 3.6;
    let w = 2.0 * PI() * 40.0;
    let kp = m * w * w;
    let kd = 2.0 * 0.7 * m * w;
    #{
        kp_n_per_m: kp,
        ki_n_per_m_s: kp * w / 10.0,
        kd_n_s_per_m: kd,
        kvff_n_s_per_m: kd,
        kaff_n_s2_per_m: 0.0,
        integral_limit_n: 50.0,
        velocity_filter_hz: 0.0,
    }
}

/// Parameter defaults: the PID's (see pid.rhai) and the feedforward's.
fn params() {
    let p = pid_params();
    p.mode = choice("paper", ["paper", "full_rate"]);  // the host refuses any other value
    p.segment_s = 0.05;          // SPLINE1 segment time
    p.delay_samples = 3.0;       // servo periods the paper-mode force is delayed by
    p.model_mass_error = 0.0;    // relative error of every mass in the model
    p.model_payload_error = 0.0; // extra relative error of the payload
    p
}

fn init(p) {
    if p.segment_s <= 0.0 {
        throw `segment_s: expected a positive time, found ${p.segment_s}`;
    }
    let a = p.model_mass_error;
    let payload = (1.0 + a) * (1.0 + p.model_payload_error) - 1.0;
    #{
        integral_m_s: zeros(),
        velocity_m_per_s: zeros(),
        model: model(#{ plate: a, payload: payload, leg: a, slider: a }),
        knot: -1.0e30,            // index of the segment the forces below belong to (none yet)
        force_lo_n: zeros(),     // waypoint force at the segment's start
        force_hi_n: zeros(),     // and at its end
    }
}

/// The PID force (pid.rhai's step without the command).
fn pid_force(obs, p) {
    let r = obs.reference;
    let e = r.q_m - obs.q_m;
    if p.velocity_filter_hz > 0.0 {
        let a = lowpass_alpha(p.velocity_filter_hz, obs.dt_s);
        this.velocity_m_per_s += (obs.q_dot_m_per_s - this.velocity_m_per_s) * a;
    } else {
        this.velocity_m_per_s = obs.q_dot_m_per_s;
    }
    let rest = e * p.kp_n_per_m - this.velocity_m_per_s * p.kd_n_s_per_m
        + r.q_dot_m_per_s * p.kvff_n_s_per_m + r.q_ddot_m_per_s2 * p.kaff_n_s2_per_m;
    let i_max = if p.ki_n_per_m_s > 0.0 { p.integral_limit_n / p.ki_n_per_m_s } else { 0.0 };
    let integral = clamp(this.integral_m_s + e * obs.dt_s, -i_max, i_max);
    let force = rest + integral * p.ki_n_per_m_s;
    for k in 0..6 {
        if abs(force[k]) > obs.force_limit_n && force[k] * e[k] > 0.0 {
            integral[k] = this.integral_m_s[k];
            force[k] = rest[k] + integral[k] * p.ki_n_per_m_s;
        }
    }
    this.integral_m_s = integral;
    force
}

/// The inverse-dynamics force at the spline waypoint of knot i (N), from the programmed poses.
fn knot_force(m, i, t) {
    let pm = programmed_pose_at((i - 1.0) * t);
    let p0 = programmed_pose_at(i * t);
    let pp = programmed_pose_at((i + 1.0) * t);
    let wp = (pm + p0 * 4.0 + pp) / 6.0;
    let rate = (pp - pm) / (2.0 * t);
    let acc = (pp - p0 * 2.0 + pm) / (t * t);
    m.inverse_dynamics(wp, twist_from_pose_rates(wp, rate), accel_from_pose_rates(wp, rate, acc))
}

fn step(obs, p) {
    let feedback = this.pid_force(obs, p);
    let r = obs.reference;
    if p.mode == "full_rate" {
        return command(feedback, this.model.inverse_dynamics(r.pose, r.twist, r.accel));
    }
    let s = (obs.time_s - round(p.delay_samples) * obs.dt_s) / p.segment_s;
    let i = floor(s);
    let u = s - i;
    if this.knot != i {
        if this.knot == i - 1.0 {
            this.force_lo_n = this.force_hi_n;
        } else {
            this.force_lo_n = knot_force(this.model, i, p.segment_s);
        }
        this.force_hi_n = knot_force(this.model, i + 1.0, p.segment_s);
        this.knot = i;
    }
    command(feedback, this.force_lo_n * (1.0 - u) + this.force_hi_n * u)
}
