// PMAC-style PID per slider: the paper's baseline servo.
//
//   F = kp e + ki I - kd v + kvff q_dot_ref + kaff q_ddot_ref      (N, each slider)
//
// e = q_ref - q is the following error (m), I its integral (m s), v the encoder's velocity
// estimate (m/s). As on a Turbo PMAC, the derivative acts on the measured velocity and the velocity
// feedforward on the commanded one: kvff = kd makes it a derivative of the error. Anti-windup: the
// integral is clamped so that |ki I| <= integral_limit_n, and frozen while the output is beyond the
// drive chain's force limit (obs.force_limit_n: the DAC's full scale on the paper's analogue chain,
// the peak current on EtherCAT) in the direction the error pushes it. scripts/README.md explains
// the tuning.

/// Parameter defaults; override any with `--set name=value`.
fn params() {
    // A 40 Hz position loop on the effective slider mass at home, 3.6 kg (the slider plus its share
    // of the legs and the platform): kp = m w^2, kd = 2 zeta m w with zeta = 0.7, and the integral
    // corner a decade below the bandwidth (ki = kp w / 10).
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
        velocity_filter_hz: 0.0, // extra low-pass on the velocity estimate; 0 = off
    }
}

/// The state: the integral of each slider's error and the filtered velocity.
fn init(p) {
    #{ integral_m_s: zeros(), velocity_m_per_s: zeros() }
}

/// One servo tick: the PID force as feedback, no feedforward.
fn step(obs, p) {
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
        // Anti-windup: past the chain's limit, keep the old integral on that slider.
        if abs(force[k]) > obs.force_limit_n && force[k] * e[k] > 0.0 {
            integral[k] = this.integral_m_s[k];
            force[k] = rest[k] + integral[k] * p.ki_n_per_m_s;
        }
    }
    this.integral_m_s = integral;
    command(force, zeros())
}
