// The Turbo PMAC's PID servo in its own units, the paper's prototype's servo, with the paper's
// inverse-dynamics feedforward added to its output as the paper's open servo did.
//
// Per motor and servo cycle, in 16-bit DAC bits (Turbo PMAC software reference, Ixx30-Ixx69):
//
//   DACout = 2^-19 Ix30 { Ix08 [ FE' + (Ix32 CV + Ix35 CA) / 128 + Ix33 IE / 2^23 ] - Ix31 Ix09 AV / 128 }
//            + Ix68 sign(CV), limited to +-Ix69 and rounded to the DAC's integer
//
// FE = commanded - actual position (encoder counts), CV and CA the commanded velocity and
// acceleration (counts per servo cycle, per cycle squared), AV the actual velocity (the counts moved
// over the last cycle), IE the sum of FE. FE' passes the deadband: inside +-Ix65/16 counts the gain is
// (Ix64 + 16) / 16. The integrator takes nothing while the output saturates, nor, with Ix34 = 1,
// while a move is commanded. Ix63 limits the integrator's share of the output (DAC bits, as read
// here). One DAC bit is one count of the 16-bit DAC as a force, dac_count_n(model) (3.32 mN on the
// paper's), on any chain: behind an EtherCAT drive the drive rounds it to its per-mille step, and the
// gains keep their meaning.
// scripts/README.md maps Ix values to SI gains and back. Twin: native:pmac.
//
// feedforward = "paper": the host's inverse dynamics at the SPLINE1 waypoints of the programmed
// poses every segment_s, interpolated linearly and delayed by delay_samples servo cycles, added to
// the servo's output (feedforward.rhai explains it); "full_rate": at every cycle; "off": none.

/// Parameter defaults: the manual's (Ix30 = 2000, "very weak"; no integral action), a 0.1 um count.
fn params() {
    #{
        ix08: 96.0, ix09: 96.0,     // position and velocity scale factors
        ix30: 2000.0,               // proportional gain
        ix31: 1280.0,               // derivative gain (on the actual velocity)
        ix32: 1280.0,               // velocity feedforward gain (Ix32 = Ix31: no velocity lag)
        ix33: 0.0,                  // integral gain
        ix34: 1.0,                  // 1: integrate only while no move is commanded
        ix35: 0.0,                  // acceleration feedforward gain
        ix63: 20480.0,              // limit of the integrator's output (DAC bits)
        ix64: 0.0, ix65: 0.0,       // deadband gain factor and size (1/16 count)
        ix68: 0.0,                  // friction feedforward (DAC bits, on the sign of CV)
        ix69: 20480.0,              // output limit (DAC bits): 6.25 V
        count_m: 1.0e-7,            // one encoder count (m)
        feedforward: choice("off", ["off", "paper", "full_rate"]),
        segment_s: 0.05,            // SPLINE1 segment time of the host's feedforward
        delay_samples: 3.0,         // servo cycles the paper-mode feedforward is delayed by
        model_mass_error: 0.0,      // relative error of every mass in the feedforward's model
        model_payload_error: 0.0,   // extra relative error of the payload
    }
}

fn init(p) {
    if p.count_m <= 0.0 {
        throw `count_m: expected a positive length in m, found ${p.count_m}`;
    }
    if p.ix34 != 0.0 && p.ix34 != 1.0 {
        throw `ix34: expected 0 or 1, found ${p.ix34}`;
    }
    // Sizes and limits (counts, DAC bits) are magnitudes; the servo equation clamps to +- them.
    for name in ["ix63", "ix65", "ix69"] {
        if !(p[name] >= 0.0) {
            throw `${name}: expected 0 or more, found ${p[name]}`;
        }
    }
    if p.segment_s <= 0.0 {
        throw `segment_s: expected a positive time, found ${p.segment_s}`;
    }
    let a = p.model_mass_error;
    let payload = (1.0 + a) * (1.0 + p.model_payload_error) - 1.0;
    let model = model(#{ plate: a, payload: payload, leg: a, slider: a });
    #{
        integrated: zeros(),      // IE, counts x cycles
        last_counts: zeros(),
        started: false,
        saturated: [false, false, false, false, false, false],
        model: model,
        count_n: dac_count_n(model), // one DAC bit (N)
        knot: -1.0e30,
        force_lo_n: zeros(),
        force_hi_n: zeros(),
    }
}

/// -1, 0 or +1 for each value as this language's own comparisons see it: Rhai compares floats
/// against an epsilon, so `x > 0.0` is false for x up to 2.2e-16 (f64::EPSILON), where `sign`
/// compares exactly. A spline's velocity at the end of a hold is such a residue (1e-25 counts per
/// cycle): it is no move, for the friction feedforward as for native:pmac.
fn rhai_sign(v) {
    let eps = 2.220446049250313e-16;
    sign(v - clamp(v, -eps, eps))
}

/// The servo equation for the six motors (DAC bits, before the limit).
fn output_bits(p, fe, cv, ca, av, ie) {
    let fe_eff = fe + rhai_sign(fe) * clamp(abs(fe), 0.0, p.ix65 / 16.0) * p.ix64 / 16.0;
    let integral = sat(ie * (p.ix30 * p.ix08 * p.ix33) / 4398046511104.0, p.ix63);   // 2^42
    let friction = rhai_sign(cv) * p.ix68;
    ((fe_eff + (cv * p.ix32 + ca * p.ix35) / 128.0) * p.ix08 - av * (p.ix31 * p.ix09) / 128.0)
        * (p.ix30 / 524288.0) + integral + friction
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

/// The feedforward force this cycle (N).
fn feedforward_force(obs, p) {
    let r = obs.reference;
    if p.feedforward == "off" {
        return zeros();
    }
    if p.feedforward == "full_rate" {
        return this.model.inverse_dynamics(r.pose, r.twist, r.accel);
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
    this.force_lo_n * (1.0 - u) + this.force_hi_n * u
}

fn step(obs, p) {
    let r = obs.reference;
    let counts = obs.q_m / p.count_m;
    if !this.started {
        this.last_counts = counts;
        this.started = true;
    }
    let dt = obs.dt_s;
    let fe = r.q_m / p.count_m - counts;
    let cv = r.q_dot_m_per_s * dt / p.count_m;
    let ca = r.q_ddot_m_per_s2 * dt * dt / p.count_m;
    let av = counts - this.last_counts;
    // The integrator takes nothing while its motor's output saturated, nor, with Ix34 = 1,
    // while a move is commanded. The servo equation itself runs on the six motors at once.
    let hold_moving = p.ix34 == 1.0;
    for k in 0..6 {
        if !(this.saturated[k] || (hold_moving && cv[k] != 0.0)) {
            this.integrated[k] += fe[k];
        }
    }
    let b = output_bits(p, fe, cv, ca, av, this.integrated);
    let limited = sat(b, p.ix69);
    let bits = zeros();
    for k in 0..6 {
        this.saturated[k] = abs(b[k]) >= p.ix69;
        bits[k] = round(limited[k]);
    }
    this.last_counts = counts;
    command(bits * this.count_n, this.feedforward_force(obs, p))
}
