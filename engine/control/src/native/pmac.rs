//! The Turbo PMAC's PID servo in its own units (twin of `scripts/pmac.rhai`), with the paper's
//! inverse-dynamics feedforward added to its output as the paper's open servo did.
//!
//! The servo equation of the Turbo PMAC software reference (Ixx30-Ixx35, Ixx63-Ixx69), per motor
//! and servo cycle, in 16-bit DAC bits:
//!
//! DACout = 2^-19 Ix30 { Ix08 [ FE' + (Ix32 CV + Ix35 CA) / 128 + Ix33 IE / 2^23 ] - Ix31 Ix09 AV / 128 }
//!          + Ix68 sign(CV), limited to +-Ix69,
//!
//! with FE = commanded - actual position (counts), CV and CA the commanded velocity and acceleration
//! (counts per servo cycle, and per cycle squared), AV the actual velocity (the difference of the
//! encoder counts over the last cycle) and IE the sum of FE over the cycles. FE' is FE through the
//! deadband: inside +-Ix65 / 16 counts the gain is (Ix64 + 16) / 16, outside it approaches Ix30
//! (FE' = FE + sign(FE) min(|FE|, Ix65/16) Ix64/16). The integrator takes no error while the output
//! saturates at Ix69, nor, with Ix34 = 1, while a move is commanded (CV != 0). Ix63 limits the
//! integrator's contribution to the output, in DAC bits as read here (the manual states the limit on
//! the integrated error in firmware-specific units). The output is the integer the 16-bit DAC takes;
//! one bit is one count of that DAC as a force (`Actuation::dac_count_n`): on the paper's chain,
//! 10 V / 32768 x 0.145 A/V x 75 N/A = 3.32 mN. It stays that on an EtherCAT chain, whose drive
//! then rounds the force to its own per-mille step, so the gains keep their meaning.
//!
//! Stiffness in SI: K_p = Ix30 Ix08 / 2^19 x (N per bit) / (m per count); damping
//! K_d = Ix30 Ix31 Ix09 / (2^19 128) x (N per bit) x T_servo / (m per count); Ix32 = Ix31 leaves no
//! velocity lag (scripts/README.md maps both ways).

use nalgebra::Vector6;

use super::feedforward::{FeedforwardMode, ModelFeedforward, feedforward_mode};
use crate::command::{Command, ControlError, Controller, Observation};
use crate::params::{Param, ParamError, Params};
use crate::plan::Plan;

const NAME: &str = "native:pmac";

/// A commanded velocity at or below this (counts per servo cycle) is no move, for Ix34 and Ix68.
/// The PMAC's fixed-point velocity is zero long before; and Rhai compares a float with zero against
/// this absolute epsilon (2.2e-16), so the script and its twin agree where a spline's velocity is
/// a rounding residue (1e-25 counts per cycle at the end of a hold).
const MOVING_COUNTS_PER_CYCLE: f64 = f64::EPSILON;

/// The PMAC servo's I-variables of one motor (all six motors share them) and its encoder count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmacGains {
    /// Ix08, position scale factor: multiplies the following error, feedforward and integral terms.
    pub ix08: f64,
    /// Ix09, velocity-loop scale factor: multiplies the actual velocity in the derivative term.
    pub ix09: f64,
    /// Ix30, proportional gain: scales the whole output but the friction feedforward.
    pub ix30: f64,
    /// Ix31, derivative gain, on the actual velocity.
    pub ix31: f64,
    /// Ix32, velocity feedforward gain, on the commanded velocity.
    pub ix32: f64,
    /// Ix33, integral gain, on the sum of the following errors; 0 means no integral action.
    pub ix33: f64,
    /// Ix34, integration mode: 1 integrates only while no move is commanded, 0 always.
    pub ix34: f64,
    /// Ix35, acceleration feedforward gain, on the commanded acceleration.
    pub ix35: f64,
    /// Ix63, integration limit: the bound on the integrator's contribution (DAC bits), at least 0.
    pub ix63: f64,
    /// Ix64, deadband gain factor: the extra gain inside the deadband is Ix64 / 16.
    pub ix64: f64,
    /// Ix65, deadband size (1/16 counts), at least 0.
    pub ix65: f64,
    /// Ix68, friction feedforward (DAC bits), added with the sign of the commanded velocity.
    pub ix68: f64,
    /// Ix69, output command limit (DAC bits), at least 0; the integrator stops while the output
    /// reaches it.
    pub ix69: f64,
    /// One encoder count (m): the PMAC's position unit.
    pub count_m: f64,
}

/// The PMAC servo's parameters: the manual's defaults (Ix30 = 2000, "very weak"; Ix33 = 0, no
/// integral action; Ix34 = 1; Ix69 = 20480 bits, 6.25 V), a 0.1 um encoder, no feedforward.
pub fn pmac_defaults() -> Params {
    let mut p = Params::from_numbers(&[
        ("ix08", 96.0),
        ("ix09", 96.0),
        ("ix30", 2000.0),
        ("ix31", 1280.0),
        ("ix32", 1280.0),
        ("ix33", 0.0),
        ("ix34", 1.0),
        ("ix35", 0.0),
        ("ix63", 20480.0),
        ("ix64", 0.0),
        ("ix65", 0.0),
        ("ix68", 0.0),
        ("ix69", 20480.0),
        ("count_m", 1e-7),
        ("segment_s", 0.05),
        ("delay_samples", 3.0),
        ("model_mass_error", 0.0),
        ("model_payload_error", 0.0),
    ]);
    p.0.insert("feedforward".into(), Param::Text("off".into()));
    p
}

impl PmacGains {
    /// The I-variables and `count_m` from the parameters of the same names. Refused: a missing or
    /// non-number one, a `count_m` that is not positive, an Ix34 other than 0 or 1, a negative
    /// Ix63, Ix65 or Ix69.
    pub fn from_params(p: &Params) -> Result<PmacGains, ParamError> {
        let g = PmacGains {
            ix08: p.number("ix08")?,
            ix09: p.number("ix09")?,
            ix30: p.number("ix30")?,
            ix31: p.number("ix31")?,
            ix32: p.number("ix32")?,
            ix33: p.number("ix33")?,
            ix34: p.number("ix34")?,
            ix35: p.number("ix35")?,
            ix63: p.number("ix63")?,
            ix64: p.number("ix64")?,
            ix65: p.number("ix65")?,
            ix68: p.number("ix68")?,
            ix69: p.number("ix69")?,
            count_m: p.number("count_m")?,
        };
        let wrong = |name: &str, expected: &'static str, v: f64| ParamError::WrongKind {
            name: name.into(),
            expected,
            found: v.to_string(),
        };
        // NaN is refused with the rest (every comparison with NaN is false).
        if g.count_m.is_nan() || g.count_m <= 0.0 {
            return Err(wrong("count_m", "a positive length in m", g.count_m));
        }
        if g.ix34 != 0.0 && g.ix34 != 1.0 {
            return Err(wrong("ix34", "0 or 1", g.ix34));
        }
        for (name, v) in [("ix63", g.ix63), ("ix65", g.ix65), ("ix69", g.ix69)] {
            if v.is_nan() || v < 0.0 {
                return Err(wrong(name, "zero or a positive number", v));
            }
        }
        Ok(g)
    }

    /// The servo's output for one motor (DAC bits, not yet limited or rounded) from the following
    /// error `fe`, commanded velocity `cv` and acceleration `ca`, actual velocity `av` (counts,
    /// per cycle) and the integrated error `ie`.
    pub fn output_bits(&self, fe: f64, cv: f64, ca: f64, av: f64, ie: f64) -> f64 {
        let band = self.ix65 / 16.0;
        let fe_eff = fe + fe.signum() * fe.abs().min(band) * self.ix64 / 16.0;
        let integral =
            (self.ix30 * self.ix08 * self.ix33 * ie / 2f64.powi(42)).clamp(-self.ix63, self.ix63);
        let friction = if cv > MOVING_COUNTS_PER_CYCLE {
            self.ix68
        } else if cv < -MOVING_COUNTS_PER_CYCLE {
            -self.ix68
        } else {
            0.0
        };
        self.ix30 / 2f64.powi(19)
            * (self.ix08 * (fe_eff + (self.ix32 * cv + self.ix35 * ca) / 128.0)
                - self.ix31 * self.ix09 * av / 128.0)
            + integral
            + friction
    }
}

/// The PMAC servo with its state: integrated errors, last counts, saturation.
pub struct Pmac {
    /// The I-variables and encoder count, read from the parameters when built.
    pub gains: PmacGains,
    integrated: Vector6<f64>,
    last_counts: Option<Vector6<f64>>,
    saturated: [bool; 6],
    feedforward: Option<ModelFeedforward>,
    /// One DAC bit as a force (N): `Actuation::dac_count_n`.
    count_n: f64,
}

impl Pmac {
    /// The servo with the I-variables of `params` along `plan` at servo period `dt_s` (s), its
    /// state zero. Parameter `feedforward` is `off`, or a [`FeedforwardMode`] (`paper`,
    /// `full_rate`) that adds the model's inverse dynamics with `segment_s`, `delay_samples` and
    /// the mass errors. Fails on a missing or invalid parameter.
    pub fn new(params: &Params, plan: &Plan, dt_s: f64) -> Result<Pmac, ControlError> {
        let param_error = |reason| ControlError::Param {
            controller: NAME.into(),
            reason,
        };
        let gains = PmacGains::from_params(params).map_err(param_error)?;
        let feedforward = match params.text("feedforward").map_err(param_error)? {
            "off" => None,
            mode => {
                let mode: FeedforwardMode = feedforward_mode(NAME, mode).map_err(|_| {
                    param_error(ParamError::WrongKind {
                        name: "feedforward".into(),
                        expected: "\"off\", \"paper\" or \"full_rate\"",
                        found: mode.into(),
                    })
                })?;
                Some(ModelFeedforward::new(NAME, mode, params, plan, dt_s)?)
            }
        };
        Ok(Pmac {
            gains,
            integrated: Vector6::zeros(),
            last_counts: None,
            saturated: [false; 6],
            feedforward,
            count_n: plan.platform.actuation().dac_count_n(),
        })
    }

    /// The servo's DAC output this cycle (integer bits, limited to +-Ix69), updating its state.
    pub fn dac_bits(&mut self, obs: &Observation) -> Vector6<f64> {
        let g = self.gains;
        let r = &obs.reference;
        let counts = obs.q_m / g.count_m;
        let last = self.last_counts.unwrap_or(counts);
        self.last_counts = Some(counts);
        let mut out = Vector6::zeros();
        for k in 0..6 {
            let fe = r.q_m[k] / g.count_m - counts[k];
            let cv = r.q_dot_m_per_s[k] * obs.dt_s / g.count_m;
            let ca = r.q_ddot_m_per_s2[k] * obs.dt_s * obs.dt_s / g.count_m;
            let av = counts[k] - last[k];
            let frozen = self.saturated[k] || (g.ix34 == 1.0 && cv.abs() > MOVING_COUNTS_PER_CYCLE);
            if !frozen {
                self.integrated[k] += fe;
            }
            let bits = g.output_bits(fe, cv, ca, av, self.integrated[k]);
            self.saturated[k] = bits.abs() >= g.ix69;
            out[k] = bits.clamp(-g.ix69, g.ix69).round();
        }
        out
    }
}

impl Controller for Pmac {
    fn name(&self) -> &str {
        NAME
    }

    fn step(&mut self, obs: &Observation) -> Result<Command, ControlError> {
        let feedback_n = self.dac_bits(obs) * self.count_n;
        let feedforward_n = match &mut self.feedforward {
            Some(ff) => ff.force(obs)?,
            None => Vector6::zeros(),
        };
        Ok(Command {
            feedback_n,
            feedforward_n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The servo equation by hand for given I-variables and inputs: FE = 12.5 counts, CV = 3
    /// counts/cycle, CA = 0.02, AV = 2.75, IE = 4000, Ix30 = 1650, Ix31 = 9000, Ix32 = 9500,
    /// Ix33 = 1e6, Ix35 = 500, Ix08 = Ix09 = 96, Ix68 = 100, no deadband.
    #[test]
    fn the_dac_output_is_the_manuals_servo_equation() {
        let mut p = pmac_defaults();
        for (k, v) in [
            ("ix30", 1650.0),
            ("ix31", 9000.0),
            ("ix32", 9500.0),
            ("ix33", 1e6),
            ("ix35", 500.0),
            ("ix68", 100.0),
        ] {
            p.0.insert(k.into(), Param::Number(v));
        }
        let g = PmacGains::from_params(&p).expect("gains");
        let hand = 1650.0 / 524288.0
            * (96.0 * (12.5 + (9500.0 * 3.0 + 500.0 * 0.02) / 128.0 + 1e6 * 4000.0 / 8388608.0)
                - 9000.0 * 96.0 * 2.75 / 128.0)
            + 100.0;
        let got = g.output_bits(12.5, 3.0, 0.02, 2.75, 4000.0);
        assert!((got - hand).abs() < 1e-9 * hand.abs(), "{got} vs {hand}");
        // The deadband: Ix64 = -16 gives no proportional action inside +-Ix65/16 counts, and
        // outside it the error minus the band.
        p.0.insert("ix64".into(), Param::Number(-16.0));
        p.0.insert("ix65".into(), Param::Number(80.0));
        p.0.insert("ix33".into(), Param::Number(0.0));
        let g = PmacGains::from_params(&p).expect("gains");
        assert_eq!(g.output_bits(4.0, 0.0, 0.0, 0.0, 0.0), 0.0);
        let outside = g.output_bits(9.0, 0.0, 0.0, 0.0, 0.0);
        assert!((outside - 1650.0 / 524288.0 * 96.0 * 4.0).abs() < 1e-12);
    }
}
