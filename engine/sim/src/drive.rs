//! Servo drive of one slider in torque mode: the paper's Kollmorgen AKD with an analogue command.
//!
//! One [`Drive`] per slider, stepped once per servo period. The chain from the controller's force
//! command to the force on the slider (N, along the rail direction e_i, see NOTATION.md):
//!
//! 1. force command F -> current command I = F / Kf -> analogue voltage V = I / (A per V), at the
//!    nominal scaling the controller assumes;
//! 2. the controller's DAC: a signed `dac_bits` converter over +-`analog_full_scale_v`, one count is
//!    full_scale / 2^(bits-1) volts (16 bits, 10 V: 10 V / 32768 = 0.305 mV, i.e. 3.32 mN with the
//!    default 0.145 A/V and 75 N/A); the voltage is rounded to the nearest count and saturated at
//!    +-full scale. The paper says "32768/2 counts ~ 10 V" for the UMAC's differential output; it is
//!    read here as a signed 16-bit DAC over +-10 V; `dac_bits = 15` models the other reading
//!    (16384 counts per 10 V);
//! 3. the chain as built: the drive's analogue input scales the voltage by `gain` and adds its
//!    offset ([`crate::as_built::CommandChain`]; nominal on the ideal rig);
//! 4. `delay_periods` servo periods of computation and transport delay;
//! 5. the current limiter (peak, and the I^2 t fold-back to the continuous current), then the current
//!    loop as a first-order lag at `current_loop_bandwidth_hz`, discretised exactly;
//! 6. force = Kf I with the motor's true force constant. Friction, cogging and the cable chain act
//!    on the slider beside it ([`crate::as_built::SliderLoad`]).
//!
//! It knows nothing of the plant or the controller: it maps numbers to numbers.

use serde::{Deserialize, Serialize};
use sim_model::Platform;

use crate::as_built::CommandChain;
use std::collections::VecDeque;
use std::f64::consts::PI;

/// Errors of the drive model: a configuration or servo period that cannot be used.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DriveError {
    /// A field of the [`DriveConfig`], or the true force constant given to [`Drive::as_built`],
    /// cannot be used.
    #[error("drive configuration: field `{field}`: {problem}")]
    Invalid {
        /// The field's name in [`DriveConfig`] (`force_constant_n_per_a` also for the true force
        /// constant).
        field: String,
        /// What was expected and what was found.
        problem: String,
    },
    /// The servo period given to [`Drive::new`] or [`Drive::as_built`] is not positive and finite.
    #[error("drive: the servo period must be positive and finite, found {dt_s} s")]
    InvalidPeriod {
        /// The period given (s).
        dt_s: f64,
    },
}

/// Which limit bounded the current in one servo period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurrentLimit {
    /// The DAC saturated: the command exceeded the analogue full scale.
    Analog,
    /// The current command exceeded the peak current (lower of motor and drive peak ratings).
    Peak,
    /// The I^2 t model folded the current back to the continuous rating.
    Continuous,
}

/// How the controller's force command reaches a drive's current loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandInput {
    /// The paper's chain: the motion controller's DAC (`dac_bits` over +-`analog_full_scale_v`)
    /// into the drive's analogue input (`analog_a_per_v`), with the input's offset as built: on
    /// the default platform 16-bit steps of 3.3 mN up to +-108.75 N.
    #[default]
    Analogue,
    /// A fieldbus drive in cyclic synchronous torque (EtherCAT, CiA 402 object 0x6071): the
    /// command arrives as a number in per mille of the rated (continuous) current, so there is no
    /// DAC, no analogue full scale and no input offset; the drive's and motor's peak current
    /// limit it. The per-mille rounding is the adapter's (sim_drive's scaling).
    Fieldbus,
}

impl CommandInput {
    /// The chain's name as records print it.
    pub fn name(self) -> &'static str {
        match self {
            CommandInput::Analogue => "analogue (DAC, +-10 V)",
            CommandInput::Fieldbus => "fieldbus (per mille of rated current)",
        }
    }
}

/// Parameters of one servo drive and its motor; SI units, defaults are the default platform's.
///
/// Missing fields in TOML take the [`Default`] value. Prefer [`DriveConfig::from_platform`], which
/// takes the motor and drive figures from the platform description.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriveConfig {
    /// Resolution of the controller's signed DAC (bits). Default 16 (paper sec. 4).
    pub dac_bits: u32,
    /// The DAC spans +-this voltage (V). Default 10.
    pub analog_full_scale_v: f64,
    /// Current command per volt of the analogue input (A/V). Default 0.145 (paper).
    pub analog_a_per_v: f64,
    /// Motor force constant Kf (N/A). Default 75 (the default platform's motor).
    pub force_constant_n_per_a: f64,
    /// -3 dB bandwidth of the closed current loop (Hz). Default 1500, a typical AKD current-loop
    /// bandwidth for an ironcore linear motor (the AKD tunes it to 1.5-3 kHz).
    pub current_loop_bandwidth_hz: f64,
    /// Continuous current: the lower of the motor and drive ratings (A). Default 2 (motor).
    pub current_continuous_a: f64,
    /// Peak current: the lower of the motor and drive ratings (A). Default 6 (motor).
    pub current_peak_a: f64,
    /// Time constant of the I^2 t filter (s). Default 10: from cold, the peak current of the default
    /// motor (3x continuous) is then allowed for -10 ln(1 - 1/9) = 1.2 s, the order of the 1 s peak
    /// duration on ironcore linear-motor datasheets.
    pub thermal_time_constant_s: f64,
    /// Servo periods between the controller's command and the current loop's reference. Default 1
    /// (one period of computation delay).
    pub delay_periods: usize,
    /// How the command reaches the drive. Default `analogue`, the paper's chain; the emulated
    /// EtherCAT drives run `fieldbus`.
    pub input: CommandInput,
}

impl Default for DriveConfig {
    /// The default platform's drive chain (assets/platform.toml); a test checks the two agree.
    fn default() -> Self {
        Self {
            dac_bits: 16,
            analog_full_scale_v: 10.0,
            analog_a_per_v: 0.145,
            force_constant_n_per_a: 75.0,
            current_loop_bandwidth_hz: 1500.0,
            current_continuous_a: 2.0,
            current_peak_a: 6.0,
            thermal_time_constant_s: 10.0,
            delay_periods: 1,
            input: CommandInput::Analogue,
        }
    }
}

impl DriveConfig {
    /// The drive of `platform`: its force constant, analogue scaling, and the lower of the motor and
    /// drive current ratings; everything else at its default.
    pub fn from_platform(platform: &Platform) -> Self {
        let a = &platform.actuation();
        Self {
            analog_full_scale_v: a.analog_full_scale_v,
            analog_a_per_v: a.analog_a_per_v,
            force_constant_n_per_a: a.force_constant_n_per_a,
            current_continuous_a: a
                .motor_current_continuous_a
                .min(a.drive_current_continuous_a),
            current_peak_a: a.motor_current_peak_a.min(a.drive_current_peak_a),
            ..Self::default()
        }
    }

    /// Size of one DAC count (V): full scale / 2^(bits - 1).
    pub fn dac_step_v(&self) -> f64 {
        self.analog_full_scale_v / dac_full_counts(self.dac_bits)
    }

    /// Size of one DAC count expressed as force (N): one count x A/V x Kf.
    pub fn dac_step_n(&self) -> f64 {
        self.dac_step_v() * self.analog_a_per_v * self.force_constant_n_per_a
    }

    /// The largest force a command can ask for and one step of it (N), as the controller sees
    /// the chain: analogue, the DAC's full scale or the peak current, whichever is lower, in DAC
    /// counts; fieldbus, the peak current in steps of one per mille of the rated current.
    pub fn chain_limits(&self) -> (f64, f64) {
        let kf = self.force_constant_n_per_a;
        let peak_n = self.current_peak_a * kf;
        match self.input {
            CommandInput::Analogue => {
                let dac_n = self.analog_full_scale_v * self.analog_a_per_v * kf;
                (dac_n.min(peak_n), self.dac_step_n())
            }
            CommandInput::Fieldbus => (peak_n, self.current_continuous_a / 1000.0 * kf),
        }
    }

    /// The largest current a command can ask for (A) before the peak limit: the DAC's full scale
    /// on the analogue chain; none on a fieldbus, whose number range is far wider.
    pub fn command_full_scale_a(&self) -> Option<f64> {
        match self.input {
            CommandInput::Analogue => Some(self.analog_full_scale_v * self.analog_a_per_v),
            CommandInput::Fieldbus => None,
        }
    }

    /// Checks every field once; the error names the field and what is wrong.
    pub fn validate(&self) -> Result<(), DriveError> {
        if !(2..=32).contains(&self.dac_bits) {
            return Err(invalid(
                "dac_bits",
                format!("expected 2 to 32 bits, found {}", self.dac_bits),
            ));
        }
        for (field, v) in [
            ("analog_full_scale_v", self.analog_full_scale_v),
            ("analog_a_per_v", self.analog_a_per_v),
            ("force_constant_n_per_a", self.force_constant_n_per_a),
            ("current_loop_bandwidth_hz", self.current_loop_bandwidth_hz),
            ("current_continuous_a", self.current_continuous_a),
            ("current_peak_a", self.current_peak_a),
            ("thermal_time_constant_s", self.thermal_time_constant_s),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid(
                    field,
                    format!("expected a positive number, found {v}"),
                ));
            }
        }
        if self.current_peak_a < self.current_continuous_a {
            return Err(invalid(
                "current_peak_a",
                format!(
                    "expected at least the continuous current {} A, found {} A",
                    self.current_continuous_a, self.current_peak_a
                ),
            ));
        }
        Ok(())
    }
}

fn invalid(field: &str, problem: String) -> DriveError {
    DriveError::Invalid {
        field: field.to_string(),
        problem,
    }
}

/// Counts at full scale of a signed `bits`-bit converter: 2^(bits-1).
fn dac_full_counts(bits: u32) -> f64 {
    2f64.powi(bits as i32 - 1)
}

/// The voltage the DAC puts out for `volts` (V), and whether it saturated.
///
/// Rounds to the nearest count and clamps at +-2^(bits-1) counts, i.e. at exactly +-full scale (a
/// two's-complement DAC tops out one count lower at the positive end; the model keeps it symmetric).
/// A NaN command gives 0 V, what a float-to-integer conversion in a DAC driver yields, and is
/// reported as saturated so that it is not silent.
fn quantise_volts(volts: f64, cfg: &DriveConfig) -> (f64, bool) {
    if volts.is_nan() {
        return (0.0, true);
    }
    let step_v = cfg.dac_step_v();
    let full = dac_full_counts(cfg.dac_bits);
    let counts = (volts / step_v).round();
    let saturated = counts.abs() > full;
    (counts.clamp(-full, full) * step_v, saturated)
}

/// The force actually commanded for `force_n` (N) after the DAC, and whether the DAC saturated.
///
/// Pure: F -> I = F / Kf -> V = I / (A per V) -> nearest DAC count, clamped at +-full scale -> back to
/// N. With the default platform the full scale is 10 V x 0.145 A/V x 75 N/A = 108.75 N.
pub fn quantise_command(force_n: f64, cfg: &DriveConfig) -> (f64, bool) {
    let n_per_v = cfg.analog_a_per_v * cfg.force_constant_n_per_a;
    let (volts, saturated) = quantise_volts(force_n / n_per_v, cfg);
    (volts * n_per_v, saturated)
}

/// What one servo period of the drive produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveOutput {
    /// Force of the motor on the slider along +e_i (N).
    pub force_n: f64,
    /// Motor current at the end of the period (A).
    pub current_a: f64,
    /// This period's current command after the DAC, before the delay (A).
    pub command_current_a: f64,
    /// Whether this period's command saturated the DAC.
    pub dac_saturated: bool,
    /// The limit that bounded the current this period: the fold-back or the peak limit if either
    /// clamped the reference entering the current loop, otherwise `Analog` if this period's command
    /// saturated the DAC; `None` when nothing limited.
    pub limit: Option<CurrentLimit>,
}

/// One servo drive's state: delay line, current-loop state and I^2 t filter.
#[derive(Clone, Debug)]
pub struct Drive {
    cfg: DriveConfig,
    /// How this drive's chain differs from nominal: input scale and offset, feedforward path.
    chain: CommandChain,
    /// The motor's true force constant (N/A); the nominal one converts the command.
    force_constant_n_per_a: f64,
    /// Current-loop update factor per period, 1 - exp(-2 pi f dt).
    loop_alpha: f64,
    /// I^2 t filter update factor per period, 1 - exp(-dt / tau).
    thermal_beta: f64,
    /// Quantised current commands waiting out the delay (A), oldest first.
    delay_line: VecDeque<f64>,
    current_a: f64,
    /// Low-pass filtered I^2 (A^2).
    filtered_i2_a2: f64,
}

impl Drive {
    /// A drive at rest (zero current, cold motor) stepped every `dt_s` seconds, its chain nominal.
    pub fn new(cfg: DriveConfig, dt_s: f64) -> Result<Drive, DriveError> {
        let kf = cfg.force_constant_n_per_a;
        Drive::as_built(cfg, CommandChain::nominal(), kf, dt_s)
    }

    /// A drive whose chain is `chain` and whose motor has the true force constant
    /// `force_constant_n_per_a` (N/A), at rest, stepped every `dt_s` seconds.
    pub fn as_built(
        cfg: DriveConfig,
        chain: CommandChain,
        force_constant_n_per_a: f64,
        dt_s: f64,
    ) -> Result<Drive, DriveError> {
        cfg.validate()?;
        if !(force_constant_n_per_a > 0.0 && force_constant_n_per_a.is_finite()) {
            return Err(invalid(
                "force_constant_n_per_a",
                format!("expected a positive force constant, found {force_constant_n_per_a}"),
            ));
        }
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return Err(DriveError::InvalidPeriod { dt_s });
        }
        // Exact discretisation of di/dt = 2 pi f (i_ref - i) with i_ref held over the period.
        let loop_alpha = 1.0 - (-2.0 * PI * cfg.current_loop_bandwidth_hz * dt_s).exp();
        let thermal_beta = 1.0 - (-dt_s / cfg.thermal_time_constant_s).exp();
        let delay_line = VecDeque::from(vec![0.0; cfg.delay_periods]);
        Ok(Drive {
            cfg,
            chain,
            force_constant_n_per_a,
            loop_alpha,
            thermal_beta,
            delay_line,
            current_a: 0.0,
            filtered_i2_a2: 0.0,
        })
    }

    /// The configuration the drive was built with.
    pub fn config(&self) -> &DriveConfig {
        &self.cfg
    }

    /// The drive taking its command through `input` from now on (the rest of its state kept).
    pub fn set_command_input(&mut self, input: CommandInput) {
        self.cfg.input = input;
    }

    /// Motor current at the end of the last period (A).
    pub fn current_a(&self) -> f64 {
        self.current_a
    }

    /// Thermal load: the filtered I^2 over the continuous current squared (fold-back above 1).
    pub fn thermal_load(&self) -> f64 {
        self.filtered_i2_a2 / self.cfg.current_continuous_a.powi(2)
    }

    /// Back to rest: zero current, empty delay line, cold motor.
    pub fn reset(&mut self) {
        self.delay_line.iter_mut().for_each(|c| *c = 0.0);
        self.current_a = 0.0;
        self.filtered_i2_a2 = 0.0;
    }

    /// One servo period: the force command (N) in, the motor's force on the slider out.
    pub fn step(&mut self, force_command_n: f64) -> DriveOutput {
        let cfg = &self.cfg;
        let (commanded_n, dac_saturated, offset_a) = match cfg.input {
            CommandInput::Analogue => {
                let (f, saturated) = quantise_command(force_command_n, cfg);
                (f, saturated, self.chain.offset_v * cfg.analog_a_per_v)
            }
            // A number over the fieldbus: no converter, no analogue offset. NaN gives no current
            // and is flagged, as on the DAC, so that it is not silent.
            CommandInput::Fieldbus if force_command_n.is_nan() => (0.0, true, 0.0),
            CommandInput::Fieldbus => (force_command_n, false, 0.0),
        };
        // The drive's input as built: scaled and offset (x 1 + 0 on a nominal chain).
        let command_current_a =
            commanded_n / cfg.force_constant_n_per_a * self.chain.gain + offset_a;

        // Computation delay: the loop sees the command of `delay_periods` periods ago.
        self.delay_line.push_back(command_current_a);
        let reference_a = self.delay_line.pop_front().unwrap_or(command_current_a);

        // I^2 t fold-back: once the filtered I^2 exceeds continuous^2 the limiter drops to the
        // continuous current, and lets go when the filtered I^2 has cooled below it again.
        let folded_back = self.filtered_i2_a2 > cfg.current_continuous_a.powi(2);
        let (bound_a, bound_kind) = if folded_back {
            (cfg.current_continuous_a, CurrentLimit::Continuous)
        } else {
            (cfg.current_peak_a, CurrentLimit::Peak)
        };
        let limited_a = reference_a.clamp(-bound_a, bound_a);
        let limit = if limited_a != reference_a {
            Some(bound_kind)
        } else if dac_saturated {
            Some(CurrentLimit::Analog)
        } else {
            None
        };

        // Current loop: first-order lag towards the limited reference. From inside the bound it
        // stays inside, so the limit holds for the actual current too.
        self.current_a += self.loop_alpha * (limited_a - self.current_a);
        self.filtered_i2_a2 += self.thermal_beta * (self.current_a.powi(2) - self.filtered_i2_a2);

        DriveOutput {
            force_n: self.force_constant_n_per_a * self.current_a,
            current_a: self.current_a,
            command_current_a,
            dac_saturated,
            limit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Default servo period (s): 2500 Hz.
    const DT_S: f64 = 0.4e-3;
    /// Floating-point agreement of a few operations on numbers of order 1-100 (f64 epsilon is 2.2e-16).
    const ROUNDING: f64 = 1e-12;

    fn default_drive(cfg: DriveConfig, dt_s: f64) -> Drive {
        Drive::new(cfg, dt_s).expect("valid drive")
    }

    /// A drive whose DAC and limits never bind below 8 A (for loop and limit tests).
    fn wide_analog() -> DriveConfig {
        DriveConfig {
            analog_a_per_v: 0.8,
            ..DriveConfig::default()
        }
    }

    #[test]
    fn default_matches_default_platform() {
        let p = Platform::default_platform().expect("default platform");
        assert_eq!(DriveConfig::from_platform(&p), DriveConfig::default());
    }

    #[test]
    fn quantisation_step_is_one_dac_count() {
        let cfg = DriveConfig::default();
        let step_n = 10.0 / 32768.0 * 0.145 * 75.0;
        assert!((cfg.dac_step_n() - step_n).abs() < ROUNDING * step_n);
        for k in [-1000.0, -3.0, 0.0, 1.0, 12345.0] {
            let (below, _) = quantise_command((k + 0.4) * step_n, &cfg);
            let (above, _) = quantise_command((k + 0.6) * step_n, &cfg);
            assert!((below - k * step_n).abs() < ROUNDING, "k = {k}: {below}");
            assert!((above - below - step_n).abs() < ROUNDING, "k = {k}");
        }
    }

    /// The fieldbus chain has no DAC: 200 N (past the analogue full scale) arrives as 200 N,
    /// unrounded, and only the peak current (6 A x 75 N/A = 450 N) limits; its limits for the
    /// controller are the peak and one per mille of the rated 2 A (0.15 N). An input offset of
    /// the chain as built is an analogue one and does not act.
    #[test]
    fn a_fieldbus_drive_takes_the_command_without_a_dac() {
        let analogue = DriveConfig::default();
        let fieldbus = DriveConfig {
            input: CommandInput::Fieldbus,
            ..DriveConfig::default()
        };
        assert!((analogue.chain_limits().0 - 108.75).abs() < ROUNDING);
        let (limit, step) = fieldbus.chain_limits();
        assert!((limit - 450.0).abs() < ROUNDING && (step - 0.15).abs() < ROUNDING);
        assert!((analogue.command_full_scale_a().expect("a DAC") - 1.45).abs() < ROUNDING);
        assert_eq!(fieldbus.command_full_scale_a(), None);
        let chain = CommandChain {
            offset_v: 0.1,
            ..CommandChain::nominal()
        };
        let mut drive = Drive::as_built(fieldbus.clone(), chain, 75.0, DT_S).expect("drive");
        let mut out = drive.step(200.0 + 1e-4);
        assert_eq!((out.limit, out.dac_saturated), (None, false));
        assert!((out.command_current_a - (200.0 + 1e-4) / 75.0).abs() < ROUNDING);
        for _ in 0..100 {
            out = drive.step(200.0);
        }
        assert!((out.force_n - 200.0).abs() < 1e-9, "{}", out.force_n);
        for _ in 0..100 {
            out = drive.step(1000.0);
        }
        assert_eq!(out.limit, Some(CurrentLimit::Peak));
        assert!((out.force_n - 450.0).abs() < 1e-6, "{}", out.force_n);
        // NaN gives no current and is flagged, as on the DAC.
        let mut drive = default_drive(fieldbus, DT_S);
        let out = drive.step(f64::NAN);
        assert!(out.dac_saturated && out.command_current_a == 0.0);
    }

    #[test]
    fn saturates_at_analog_full_scale() {
        let cfg = DriveConfig::default();
        let (f, sat) = quantise_command(108.75, &cfg);
        assert!(!sat && (f - 108.75).abs() < ROUNDING, "{f}");
        let (f, sat) = quantise_command(200.0, &cfg);
        assert!(sat && (f - 108.75).abs() < ROUNDING, "{f}");
        let (f, sat) = quantise_command(-1e6, &cfg);
        assert!(sat && (f + 108.75).abs() < ROUNDING, "{f}");
        let (f, sat) = quantise_command(f64::NAN, &cfg);
        assert!(sat && f == 0.0);
        let mut drive = default_drive(cfg, DT_S);
        let mut out = drive.step(200.0);
        assert_eq!(out.limit, Some(CurrentLimit::Analog));
        for _ in 0..100 {
            out = drive.step(200.0);
        }
        assert!((out.force_n - 108.75).abs() < 1e-9, "{}", out.force_n);
    }

    #[test]
    fn current_loop_step_reaches_63_percent_after_one_time_constant() {
        let cfg = DriveConfig {
            delay_periods: 0,
            ..wide_analog()
        };
        let dt_s = 1e-6;
        let tau_s = 1.0 / (2.0 * PI * cfg.current_loop_bandwidth_hz);
        let mut drive = default_drive(cfg, dt_s);
        let mut crossed_at = None;
        for n in 1..=1000 {
            let out = drive.step(75.0);
            let target = out.command_current_a;
            let exact = target * (1.0 - (-(n as f64) * dt_s / tau_s).exp());
            assert!((out.current_a - exact).abs() < ROUNDING, "n = {n}");
            if crossed_at.is_none() && out.current_a >= (1.0 - (-1.0f64).exp()) * target {
                crossed_at = Some(n);
            }
        }
        let n = crossed_at.expect("reaches 63.2 %") as f64;
        assert!(
            (n - tau_s / dt_s).abs() <= 1.0,
            "crossed at {n}, tau/dt = {}",
            tau_s / dt_s
        );
    }

    #[test]
    fn delay_is_exactly_delay_periods() {
        for delay in [0usize, 1, 3] {
            let cfg = DriveConfig {
                delay_periods: delay,
                ..DriveConfig::default()
            };
            let mut drive = default_drive(cfg, DT_S);
            for k in 0..6 {
                let out = drive.step(50.0);
                assert_eq!(out.current_a != 0.0, k >= delay, "delay {delay}, step {k}");
            }
            drive.reset();
            assert_eq!(drive.current_a(), 0.0);
            assert_eq!(drive.step(50.0).current_a != 0.0, delay == 0);
        }
    }

    #[test]
    fn peak_limit_clamps_current() {
        let mut drive = default_drive(wide_analog(), DT_S);
        let mut out = drive.step(7.0 * 75.0);
        for _ in 0..50 {
            out = drive.step(7.0 * 75.0);
        }
        assert_eq!(out.limit, Some(CurrentLimit::Peak));
        assert!((out.current_a - 6.0).abs() < 1e-9, "{}", out.current_a);
    }

    #[test]
    fn continuous_limit_folds_back_after_sustained_overcurrent() {
        let cfg = DriveConfig {
            thermal_time_constant_s: 1.0,
            ..wide_analog()
        };
        let dt_s = 1e-3;
        let mut drive = default_drive(cfg, dt_s);
        // 5 A against a 2 A rating: filtered I^2 = 25 (1 - exp(-t / tau)) passes 4 at
        // t = -tau ln(1 - 4/25).
        let expect_s = -(1.0 - 4.0 / 25.0f64).ln();
        let mut folded_at_s = None;
        for k in 1..=2000 {
            let out = drive.step(5.0 * 75.0);
            if out.limit == Some(CurrentLimit::Continuous) && folded_at_s.is_none() {
                folded_at_s = Some(k as f64 * dt_s);
            }
        }
        let t_s = folded_at_s.expect("folds back");
        // Delay (1 period), loop lag (0.1 ms) and the sample of detection: within 3 periods.
        assert!((t_s - expect_s).abs() < 3.0 * dt_s, "{t_s} vs {expect_s}");
        assert!((drive.current_a() - 2.0).abs() < 1e-9);
        assert!(drive.thermal_load() > 1.0);
        // Below the rating it cools and lets go.
        let mut out = drive.step(1.0 * 75.0);
        for _ in 0..3000 {
            out = drive.step(1.0 * 75.0);
        }
        assert_eq!(out.limit, None);
        assert!((out.current_a - 1.0).abs() < 1e-3, "{}", out.current_a);
    }

    #[test]
    fn the_motor_force_is_its_force_constant_times_the_current() {
        let mut drive = default_drive(DriveConfig::default(), DT_S);
        for k in 0..200 {
            let t = k as f64 * DT_S;
            let out = drive.step(80.0 * (40.0 * t).sin());
            assert_eq!(out.force_n, 75.0 * out.current_a, "step {k}");
        }
    }

    /// The chain as built: its gain scales the current reaching the loop, its input offset adds
    /// offset x A/V of current, and the true force constant turns it into force; a nominal chain
    /// passes the command untouched.
    #[test]
    fn a_chain_as_built_scales_and_offsets_the_command() {
        let chain = CommandChain {
            gain: 0.9,
            offset_v: 0.02,
            ..CommandChain::nominal()
        };
        let cfg = DriveConfig {
            delay_periods: 0,
            ..DriveConfig::default()
        };
        let mut drive = Drive::as_built(cfg.clone(), chain, 80.0, DT_S).expect("drive");
        let mut nominal = Drive::new(cfg, DT_S).expect("drive");
        let (mut out, mut reference) = (drive.step(30.0), nominal.step(30.0));
        for _ in 0..200 {
            out = drive.step(30.0);
            reference = nominal.step(30.0);
        }
        let commanded_a = reference.current_a;
        let expect_a = commanded_a * 0.9 + 0.02 * 0.145;
        assert!(
            (out.current_a - expect_a).abs() < 1e-12,
            "{}",
            out.current_a
        );
        assert!((out.force_n - 80.0 * expect_a).abs() < 1e-10);
        assert!(
            (reference.force_n - 30.0).abs() < 3.4e-3,
            "one DAC count: {}",
            reference.force_n
        );
    }

    #[test]
    fn invalid_configuration_names_the_field() {
        let bad = DriveConfig {
            current_peak_a: 1.0,
            ..DriveConfig::default()
        };
        let m = Drive::new(bad, DT_S)
            .expect_err("peak below continuous")
            .to_string();
        assert!(
            m.contains("current_peak_a") && m.contains("continuous"),
            "{m}"
        );
        let bad = DriveConfig {
            thermal_time_constant_s: -1.0,
            ..DriveConfig::default()
        };
        let m = bad.validate().expect_err("negative time").to_string();
        assert!(
            m.contains("thermal_time_constant_s") && m.contains("-1"),
            "{m}"
        );
        assert!(Drive::new(DriveConfig::default(), 0.0).is_err());
        let parsed: DriveConfig = toml::from_str("dac_bits = 12").expect("partial table");
        assert_eq!(parsed.dac_bits, 12);
        assert!(toml::from_str::<DriveConfig>("dac_bit = 12").is_err());
    }
}
