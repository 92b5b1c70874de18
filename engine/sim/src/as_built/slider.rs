//! What acts on one slider of the machine as built besides its motor's force: cogging, the cable
//! chain and friction; and how its drive chain passes the command.

use std::f64::consts::PI;

use super::friction::{Friction, FrictionState};

/// One harmonic of the cogging force: amplitude_n sin(2 pi order q / pitch + phase_rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Harmonic {
    /// Multiple of the fundamental, whose period is the magnet pole pitch (1, 2, ...).
    pub order: u32,
    /// Amplitude of this harmonic's force (N, along +e).
    pub amplitude_n: f64,
    /// Phase of this harmonic at q = 0, the rail origin (rad).
    pub phase_rad: f64,
}

/// The cogging (detent) force of an ironcore linear motor: periodic in the slider's position along
/// the magnet track with the pole pitch. Ironless motors have none.
#[derive(Clone, Debug, PartialEq)]
pub struct Cogging {
    /// Magnet pole pitch (m): the period of the fundamental.
    pub pitch_m: f64,
    /// The harmonics summed into the force; empty: no cogging (an ironless motor).
    pub harmonics: Vec<Harmonic>,
}

impl Cogging {
    /// No cogging: no harmonics (the pitch, 30 mm, is then unused).
    pub fn none() -> Cogging {
        Cogging {
            pitch_m: 0.03,
            harmonics: Vec::new(),
        }
    }

    /// The cogging force at slider position `q_m` (N, along +e).
    pub fn force_n(&self, q_m: f64) -> f64 {
        self.harmonics
            .iter()
            .map(|h| {
                h.amplitude_n
                    * (2.0 * PI * f64::from(h.order) * q_m / self.pitch_m + h.phase_rad).sin()
            })
            .sum()
    }
}

/// The cable chain dragged along by the slider: a force that depends on where the slider is (the
/// chain's weight and bending shift as it rolls over) and a drag against its motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cable {
    /// Force on the slider at the home position (N, along +e).
    pub force_n: f64,
    /// Change of that force per metre away from home (N/m); a positive value pulls the slider
    /// further out, as a chain whose hanging part grows.
    pub stiffness_n_per_m: f64,
    /// Drag against the motion (N): a Coulomb level, smoothed like the friction's.
    pub drag_n: f64,
}

impl Cable {
    /// No cable chain: no force, no stiffness, no drag.
    pub fn none() -> Cable {
        Cable {
            force_n: 0.0,
            stiffness_n_per_m: 0.0,
            drag_n: 0.0,
        }
    }
}

/// How one drive chain passes the controller's command to the motor, against the nominal chain
/// the controller assumes (force -> current -> DAC volts at the nominal scaling).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandChain {
    /// Scale of the analogue command as it reaches the current loop: the PMAC DAC's gain times the
    /// AKD analogue input's scale, against nominal (1 = as specified).
    pub gain: f64,
    /// Offset at the AKD's analogue input (V): the DAC's and the input's offsets together.
    pub offset_v: f64,
    /// Scale of the feedforward path alone (1 = as computed): the host's conversion of the model's
    /// force into the table the servo adds.
    pub feedforward_gain: f64,
    /// A constant on the feedforward path alone (N), present whenever the controller sends a
    /// feedforward: a bias of the host's feedforward table.
    pub feedforward_offset_n: f64,
    /// The slider's encoder resolution (m); None: the instruments'.
    pub encoder_resolution_m: Option<f64>,
}

impl CommandChain {
    /// The chain as specified: unit gains, no offsets, the instruments' encoder resolution.
    pub fn nominal() -> CommandChain {
        CommandChain {
            gain: 1.0,
            offset_v: 0.0,
            feedforward_gain: 1.0,
            feedforward_offset_n: 0.0,
            encoder_resolution_m: None,
        }
    }

    /// The feedforward as it arrives at the servo's output (N). Nothing is changed on a nominal
    /// path, so the ideal rig adds the controller's own numbers.
    pub fn feedforward_n(&self, feedforward_n: f64) -> f64 {
        if self.feedforward_gain == 1.0 && self.feedforward_offset_n == 0.0 {
            return feedforward_n;
        }
        if feedforward_n == 0.0 {
            // No feedforward sent: the table (and its bias) is not in use.
            return 0.0;
        }
        self.feedforward_gain * feedforward_n + self.feedforward_offset_n
    }
}

/// Everything of one slider as built.
#[derive(Clone, Debug, PartialEq)]
pub struct SliderAsBuilt {
    /// The motor's true force constant (N/A); None: the platform's.
    pub force_constant_n_per_a: Option<f64>,
    /// Friction of its bearings on the rail (`[sliders.friction]`).
    pub friction: Friction,
    /// Cogging of its motor (`[sliders.cogging]`).
    pub cogging: Cogging,
    /// Its cable chain (`[sliders.cable]`).
    pub cable: Cable,
    /// Its drive chain's command path and its encoder (`[chain]`).
    pub chain: CommandChain,
}

impl SliderAsBuilt {
    /// Checks that the explicit servo-period step of `dt_s` is stable on a slider of `mass_kg`
    /// with this friction and cable drag together (their slopes at rest add up).
    pub fn check_step(&self, mass_kg: f64, dt_s: f64) -> Result<(), super::friction::UnstableStep> {
        // The drag is smoothed as the friction's Stribeck curve is ([`SliderLoad::force_n`]), below
        // v_brk / 10, also when the bearing follows LuGre: its slope at rest is drag / (v_brk / 10).
        let drag_slope = self.cable.drag_n / (self.friction.breakaway_velocity_m_per_s / 10.0);
        self.friction.check_step_with(drag_slope, mass_kg, dt_s)
    }

    /// A slider exactly as drawn.
    pub fn ideal() -> SliderAsBuilt {
        SliderAsBuilt {
            force_constant_n_per_a: None,
            friction: Friction::none(),
            cogging: Cogging::none(),
            cable: Cable::none(),
            chain: CommandChain::nominal(),
        }
    }
}

/// The forces on one slider besides its motor's, with the friction's state, stepped once per period.
#[derive(Clone, Debug)]
pub struct SliderLoad {
    friction: FrictionState,
    friction_params: Friction,
    cogging: Cogging,
    cable: Cable,
    home_q_m: f64,
    /// Nothing acts: the force is exactly zero (the ideal rig stays bit for bit what it was).
    inert: bool,
}

impl SliderLoad {
    /// The loads of `slider` at rest; `home_q_m` (m) is the slider's home position, where the cable
    /// chain pulls with its `force_n`.
    pub fn new(slider: &SliderAsBuilt, home_q_m: f64) -> SliderLoad {
        let inert = slider.friction.is_none()
            && slider
                .cogging
                .harmonics
                .iter()
                .all(|h| h.amplitude_n == 0.0)
            && slider.cable == Cable::none();
        SliderLoad {
            friction: FrictionState::new(slider.friction),
            friction_params: slider.friction,
            cogging: slider.cogging.clone(),
            cable: slider.cable,
            home_q_m,
            inert,
        }
    }

    /// Whether nothing acts on the slider (its force is always exactly zero).
    pub fn is_inert(&self) -> bool {
        self.inert
    }

    /// Cogging, cable and friction on the slider over the next period (N, along +e), at the
    /// position and velocity the period starts with.
    pub fn force_n(&mut self, q_m: f64, v_m_per_s: f64, dt_s: f64) -> f64 {
        if self.inert {
            return 0.0;
        }
        let c = &self.cable;
        let drag = if c.drag_n > 0.0 {
            // The chain's drag: a Coulomb level smoothed as the slider's friction is (v_brk / 10).
            c.drag_n * (v_m_per_s / (self.friction_params.breakaway_velocity_m_per_s / 10.0)).tanh()
        } else {
            0.0
        };
        self.cogging.force_n(q_m) + c.force_n + c.stiffness_n_per_m * (q_m - self.home_q_m) - drag
            + self.friction.force_n(v_m_per_s, dt_s)
    }

    /// Back to rest: the friction's bristles undeflected (cogging and cable carry no state).
    pub fn reset(&mut self) {
        self.friction.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cogging is periodic in position with the pole pitch (the fundamental and its harmonics).
    #[test]
    fn cogging_repeats_every_pole_pitch() {
        let c = Cogging {
            pitch_m: 0.032,
            harmonics: vec![
                Harmonic {
                    order: 1,
                    amplitude_n: 0.8,
                    phase_rad: 0.3,
                },
                Harmonic {
                    order: 3,
                    amplitude_n: 0.2,
                    phase_rad: -1.0,
                },
            ],
        };
        for k in 0..50 {
            let q = -0.1 + k as f64 * 0.0047;
            assert!((c.force_n(q) - c.force_n(q + 0.032)).abs() < 1e-12);
        }
        assert!((c.force_n(0.0) - (0.8 * 0.3f64.sin() - 0.2 * 1.0f64.sin())).abs() < 1e-15);
    }

    #[test]
    fn an_ideal_slider_exerts_exactly_nothing_and_a_nominal_path_passes_the_command() {
        let mut load = SliderLoad::new(&SliderAsBuilt::ideal(), 0.1);
        assert_eq!(load.force_n(0.3, -0.2, 0.4e-3).to_bits(), 0f64.to_bits());
        let chain = CommandChain::nominal();
        assert_eq!(chain.feedforward_n(-3.25), -3.25);
        let biased = CommandChain {
            feedforward_gain: 0.8,
            feedforward_offset_n: -2.0,
            ..chain
        };
        assert_eq!(biased.feedforward_n(0.0), 0.0);
        assert!((biased.feedforward_n(10.0) - 6.0).abs() < 1e-12);
    }

    /// The cable chain pulls with its force at home plus its stiffness away from home.
    #[test]
    fn cable_force_follows_position() {
        let s = SliderAsBuilt {
            cable: Cable {
                force_n: 0.5,
                stiffness_n_per_m: 10.0,
                drag_n: 0.0,
            },
            ..SliderAsBuilt::ideal()
        };
        let mut load = SliderLoad::new(&s, 0.02);
        assert!((load.force_n(0.12, 0.0, 0.4e-3) - 1.5).abs() < 1e-12);
    }
}
