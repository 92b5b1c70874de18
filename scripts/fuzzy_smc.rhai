// Fuzzy sliding-mode control per slider.
//
//   s = e_dot + lambda e                       sliding variable (m/s), e = q_ref - q
//   F = F_eq + m lambda e_dot + K(s, s_dot) sat(s / phi)
//
// The equivalent part F_eq is the inverse dynamics of the reference (the force that keeps the
// motion on s = 0 if the model is right) plus m lambda e_dot, with m the effective slider mass. The
// switching part drives s to zero: its gain K comes from a 5x5 fuzzy rule base on (s, s_dot), large
// while s grows away from zero and small while it returns, and sat(s / phi) replaces sign(s) inside
// a boundary layer of width phi, which removes the chattering of plain sign switching. Set
// `--set switching=sign` for the plain law K_max sign(s), to see the difference.

/// Parameter defaults; override any with `--set name=value`.
fn params() {
    #{
        lambda_per_s: 120.0,          // slope of the sliding line
        effective_mass_kg: 3.6,       // slider plus its share of legs and platform, at home
        gain_n: 50.0,                 // K_max, the largest switching force
        boundary_m_per_s: 0.02,       // phi, the boundary layer's half-width
        s_scale_m_per_s: 0.02,        // |s| at which s counts as big (fuzzy input scaling)
        s_dot_scale_m_per_s2: 2.0,    // |s_dot| at which s_dot counts as big
        s_dot_filter_hz: 100.0,       // low-pass on the differentiated s
        switching: choice("fuzzy", ["fuzzy", "sign"]),   // the host refuses any other value
        model_mass_error: 0.0,        // relative error of every mass in the model
    }
}

fn init(p) {
    let a = p.model_mass_error;
    #{
        model: model(#{ plate: a, payload: a, leg: a, slider: a }),
        // Gain factor of K_max; rows: s is NB, NS, ZE, PS, PB; columns: s_dot is NB ... PB.
        // Big where s and s_dot share a sign (moving away from the sliding line), smaller where
        // they differ (returning), never below one half so the loop keeps its stiffness.
        rules: fuzzy_table([
            [1.00, 0.90, 0.80, 0.65, 0.50],
            [0.90, 0.75, 0.65, 0.55, 0.50],
            [0.70, 0.60, 0.50, 0.60, 0.70],
            [0.50, 0.55, 0.65, 0.75, 0.90],
            [0.50, 0.65, 0.80, 0.90, 1.00],
        ]),
        s_prev: zeros(),
        s_dot: zeros(),
        started: false,
    }
}

fn step(obs, p) {
    let r = obs.reference;
    let e = r.q_m - obs.q_m;
    let e_dot = r.q_dot_m_per_s - obs.q_dot_m_per_s;
    let s = e_dot + e * p.lambda_per_s;
    if this.started {
        let a = lowpass_alpha(p.s_dot_filter_hz, obs.dt_s);
        this.s_dot += ((s - this.s_prev) / obs.dt_s - this.s_dot) * a;
    }
    this.s_prev = s;
    this.started = true;

    let equivalent = this.model.inverse_dynamics(r.pose, r.twist, r.accel);
    let switching = if p.switching == "sign" {
        sign(s) * p.gain_n
    } else {
        let k = this.rules.infer(s / p.s_scale_m_per_s, this.s_dot / p.s_dot_scale_m_per_s2);
        k * sat(s / p.boundary_m_per_s) * p.gain_n
    };
    command(switching + e_dot * (p.effective_mass_kg * p.lambda_per_s), equivalent)
}
