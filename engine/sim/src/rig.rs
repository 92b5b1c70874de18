//! The simulated rig: a plant with six servo drives and the calibration instruments around it, stepped
//! one servo period at a time. This is what a controller host drives: write six force commands, step,
//! read the encoders and instruments; the true state is there for metrics.
//!
//! The rig is the machine as built ([`MachineAsBuilt`]): its plant moves the drawing's platform with
//! the rig's deviations, its drives pass commands through each chain as built, and friction, cogging
//! and the cable chains act on the sliders. The ideal rig is the drawing itself.

use nalgebra::{Vector3, Vector6};
use sim_model::Platform;
use sim_model::kinematics::{forward_kinematics, inverse_kinematics, jacobian};
use std::sync::Arc;

use crate::as_built::{CommandChain, MachineAsBuilt, SliderLoad};
use crate::drive::{Drive, DriveConfig, DriveError, DriveOutput};
use crate::instruments::{
    Instruments, InstrumentsConfig, InstrumentsError, InstrumentsReading, PlatformKinematics,
};
use crate::plant::{Plant, PlantError, PlantKind, PlantState};
use crate::{PlantSettings, build_plant};

/// Everything that configures a simulated rig besides the platform itself.
#[derive(Clone, Debug)]
pub struct RigConfig {
    /// Which plant the rig runs (rapier by default).
    pub plant: PlantKind,
    /// Settings of both plants; the one `plant` picks sets the servo period.
    pub settings: PlantSettings,
    /// The six drives' nominal configuration; the machine as built gives each its own chain and, if
    /// it states one, its true force constant.
    pub drive: DriveConfig,
    /// Parameters of the encoders, the interferometer and the accelerometer.
    pub instruments: InstrumentsConfig,
    /// Where the instruments were read from: a path, or `assets/instruments.toml (built in)`.
    pub instruments_source: String,
    /// Seed of every noise source: the same seed gives the same run, bit for bit.
    pub seed: u64,
    /// The machine as built; the ideal one by default.
    pub machine: Arc<MachineAsBuilt>,
    /// Whether the interferometer and the accelerometer are simulated (true by default); without
    /// them they read NaN and a tracking run costs a fraction (the encoders are always there).
    pub calibration_instruments: bool,
}

impl RigConfig {
    /// The default rig for a platform: rapier plant at 0.4 ms, the platform's drives, the default
    /// instruments (`assets/instruments.toml` here, else the built-in copy:
    /// [`sim_model::files::local_copy`]), seed 0.
    pub fn default_for(p: &Platform) -> Result<RigConfig, RigError> {
        let (instruments, instruments_source) = InstrumentsConfig::shipped()?;
        Ok(RigConfig {
            plant: PlantKind::default(),
            settings: PlantSettings::default(),
            drive: DriveConfig::from_platform(p),
            instruments,
            instruments_source,
            seed: 0,
            machine: Arc::new(MachineAsBuilt::ideal()),
            calibration_instruments: true,
        })
    }

    /// The servo period (s): the step of the plant this rig runs.
    pub fn servo_period_s(&self) -> f64 {
        match self.plant {
            PlantKind::Rapier => self.settings.rapier.dt_s,
            PlantKind::Reduced => self.settings.reduced.dt_s,
        }
    }
}

/// Errors of the simulated rig.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum RigError {
    /// The plant could not be built or stepped.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A drive's configuration, true force constant or servo period cannot be used.
    #[error(transparent)]
    Drive(#[from] DriveError),
    /// The instruments' configuration or servo period, or a slider's encoder resolution as built,
    /// cannot be used.
    #[error(transparent)]
    Instruments(#[from] InstrumentsError),
    /// A force command given to [`Rig::write`] or [`Rig::write_command`] is NaN or infinite; the
    /// previous commands stay.
    #[error("force command on slider {slider} is not finite ({value}) at t = {time_s:.4} s")]
    NonFiniteCommand {
        /// The slider, numbered 1 to 6.
        slider: usize,
        /// The command found (N).
        value: f64,
        /// The time of the latest reading (s).
        time_s: f64,
    },
    /// The machine as built cannot be simulated: a slider's friction and cable drag make the
    /// servo-period step unstable.
    #[error("the rig {rig}: {problem}")]
    AsBuilt {
        /// Where the machine as built came from ([`MachineAsBuilt::source`]).
        rig: String,
        /// What is wrong.
        problem: String,
    },
    /// The machine as built cannot be simulated: its platform (the drawing with the machine's
    /// deviations) does not validate.
    #[error("the rig {rig}: {source}")]
    AsBuiltPlatform {
        /// Where the machine as built came from ([`MachineAsBuilt::source`]).
        rig: String,
        /// Why the platform as built is refused.
        #[source]
        source: sim_model::DescriptionError,
    },
    /// The machine as built cannot be simulated: it does not assemble at the start (the drawing's
    /// slider positions put its platform nowhere, or at a singular pose).
    #[error("the rig {rig}: the machine as built does not assemble at the start: {source}")]
    AsBuiltStart {
        /// Where the machine as built came from ([`MachineAsBuilt::source`]).
        rig: String,
        /// The kinematics' failure.
        #[source]
        source: sim_model::KinematicsError,
    },
}

/// What the rig's sensors and drives report after a step.
#[derive(Clone, Debug, PartialEq)]
pub struct RigReading {
    /// The plant's time at the end of the step (s); 0 before the first step.
    pub time_s: f64,
    /// The instruments' samples at the end of the step; the interferometer and the accelerometer
    /// read NaN after a step without calibration instruments.
    pub instruments: InstrumentsReading,
    /// Each drive's output over the step just taken (force, current, limits hit).
    pub drives: [DriveOutput; 6],
}

/// A plant, its six drives and its instruments.
pub struct Rig {
    plant: Box<dyn Plant>,
    drives: Vec<Drive>,
    /// Friction, cogging and cable chain of each slider.
    loads: Vec<SliderLoad>,
    /// Each chain's feedforward path.
    chains: [CommandChain; 6],
    instruments: Instruments,
    commands_n: Vector6<f64>,
    reading: RigReading,
    /// The platform's last poses (newest last), for the acceleration the instruments see.
    poses: std::collections::VecDeque<Vector6<f64>>,
    /// Whether the interferometer and the accelerometer are sampled.
    calibration_instruments: bool,
}

fn kinematics_of(state: &PlantState) -> PlatformKinematics {
    let v = |x: &Vector6<f64>, at: usize| Vector3::new(x[at], x[at + 1], x[at + 2]);
    PlatformKinematics {
        position_m: v(&state.pose, 0),
        rotation: state.rotation(),
        velocity_m_per_s: v(&state.twist, 0),
        angular_velocity_rad_s: v(&state.twist, 3),
        acceleration_m_per_s2: v(&state.accel, 0),
        angular_acceleration_rad_s2: v(&state.accel, 3),
    }
}

/// Poses kept for the instruments' acceleration estimate.
const POSE_HISTORY: usize = 6;

/// The platform's motion as the instruments see it at the end of a step.
///
/// The interferometer reads positions; the accelerometer must see the acceleration of the same
/// motion at the same instant. The plants' own accelerations do not quite do that: each force is
/// held for a servo period, and rapier's first-order integrator puts its positions half a substep
/// away from its velocities, so its acceleration (the mean over the step) lags the positions by
/// 0.3 ms, -1.9 mrad of phase at 1 Hz, twenty times the 0.01 % a calibration must resolve. So the
/// instruments get the acceleration of the pose trajectory itself at the sample instant: fourth-order
/// backward differences of the last six poses (second derivative (45 p0 - 154 p1 + 214 p2 - 156 p3 +
/// 61 p4 - 10 p5) / 12 dt^2, first derivative from the last five), mapped to [a; omega_dot] with the
/// Euler-rate matrices. The truncation is ~(2 pi f dt)^4: 3e-8 of the acceleration at 5 Hz, where a
/// second-order formula would be off by 1.4e-4. Differences are taken from the newest pose, so
/// rounding stays near 1e-16 m. Until six poses exist the plant's own acceleration is used.
fn sensed_kinematics(
    state: &PlantState,
    poses: &std::collections::VecDeque<Vector6<f64>>,
    dt_s: f64,
) -> PlatformKinematics {
    let mut k = kinematics_of(state);
    if poses.len() == POSE_HISTORY {
        let p0 = poses[POSE_HISTORY - 1];
        // d[j] = p_(n-j) - p_n: small numbers, so the weights do not amplify rounding.
        let d: Vec<Vector6<f64>> = (0..POSE_HISTORY)
            .map(|j| poses[POSE_HISTORY - 1 - j] - p0)
            .collect();
        let rate = (d[1] * -48.0 + d[2] * 36.0 - d[3] * 16.0 + d[4] * 3.0) / (12.0 * dt_s);
        let acc = (d[1] * -154.0 + d[2] * 214.0 - d[3] * 156.0 + d[4] * 61.0 - d[5] * 10.0)
            / (12.0 * dt_s * dt_s);
        let a = sim_model::kinematics::accel_from_pose_rates(&p0, &rate, &acc);
        k.acceleration_m_per_s2 = Vector3::new(a[0], a[1], a[2]);
        k.angular_acceleration_rad_s2 = Vector3::new(a[3], a[4], a[5]);
    }
    k
}

/// The state the machine as built starts in when the drawing's platform is at `pose` with `twist`:
/// the same slider positions and speeds (the servo holds its encoders), so the true platform sits
/// where those sliders put it.
fn as_built_start(
    drawing: &Platform,
    built: &Platform,
    pose: &Vector6<f64>,
    twist: &Vector6<f64>,
) -> Result<(Vector6<f64>, Vector6<f64>), sim_model::KinematicsError> {
    let cfg = inverse_kinematics(drawing, pose)?;
    let q_dot = jacobian(&cfg) * twist;
    let true_pose = forward_kinematics(built, &cfg.q_m(), pose)?;
    let true_cfg = inverse_kinematics(built, &true_pose)?;
    let true_twist =
        jacobian(&true_cfg)
            .lu()
            .solve(&q_dot)
            .ok_or(sim_model::KinematicsError::Singular {
                leg: 0,
                min_leg_rail_cos: 0.0,
            })?;
    Ok((true_pose, true_twist))
}

impl Rig {
    /// Builds the rig of `p` (the drawing) as `cfg.machine` built it, with the drawing's platform
    /// at `pose` moving with `twist`: the machine as built starts at the same slider positions.
    pub fn new(
        p: &Platform,
        cfg: &RigConfig,
        pose: &Vector6<f64>,
        twist: &Vector6<f64>,
    ) -> Result<Rig, RigError> {
        let m = &cfg.machine;
        let as_built = |problem: String| RigError::AsBuilt {
            rig: m.source.clone(),
            problem,
        };
        let built = m
            .true_platform(p)
            .map_err(|source| RigError::AsBuiltPlatform {
                rig: m.source.clone(),
                source,
            })?;
        let (pose, twist) = if m.deviations.is_none() {
            (*pose, *twist)
        } else {
            as_built_start(p, &built, pose, twist).map_err(|source| RigError::AsBuiltStart {
                rig: m.source.clone(),
                source,
            })?
        };
        let plant = build_plant(cfg.plant, &built, &cfg.settings, &pose, &twist)?;
        let dt = plant.dt_s();
        let mut drives = Vec::with_capacity(6);
        let mut loads = Vec::with_capacity(6);
        for (i, s) in m.sliders.iter().enumerate() {
            let kf = s
                .force_constant_n_per_a
                .unwrap_or(cfg.drive.force_constant_n_per_a);
            drives.push(Drive::as_built(cfg.drive.clone(), s.chain, kf, dt)?);
            let mass = built.joints()[i].slider_mass_kg;
            s.check_step(mass, dt).map_err(|problem| {
                as_built(format!(
                    "slider {}'s friction and cable drag: {problem}",
                    i + 1
                ))
            })?;
            loads.push(SliderLoad::new(s, p.home_q_m()[i]));
        }
        let mut instruments =
            Instruments::new(&cfg.instruments, dt, built.gravity_m_per_s2(), cfg.seed)?;
        for (i, s) in m.sliders.iter().enumerate() {
            if let Some(r) = s.chain.encoder_resolution_m {
                instruments.encoders.set_resolution(i, r)?;
            }
        }
        let state = plant.state();
        let first = instruments.sample(&state.q_m, &kinematics_of(&state));
        let idle = DriveOutput {
            force_n: 0.0,
            current_a: 0.0,
            command_current_a: 0.0,
            dac_saturated: false,
            limit: None,
        };
        Ok(Rig {
            plant,
            drives,
            loads,
            chains: std::array::from_fn(|i| m.sliders[i].chain),
            calibration_instruments: cfg.calibration_instruments,
            instruments,
            commands_n: Vector6::zeros(),
            poses: std::collections::VecDeque::from([state.pose]),
            reading: RigReading {
                time_s: 0.0,
                instruments: first,
                drives: [idle; 6],
            },
        })
    }

    /// The servo period (s).
    pub fn dt_s(&self) -> f64 {
        self.plant.dt_s()
    }

    /// The rig with every drive taking its command through `input`: [`crate::drive::CommandInput::Fieldbus`]
    /// behind EtherCAT drives.
    pub fn with_command_input(mut self, input: crate::drive::CommandInput) -> Rig {
        for d in &mut self.drives {
            d.set_command_input(input);
        }
        self
    }

    /// The force limit and step of the drive chain as the controller's nominal scaling sees it
    /// ([`DriveConfig::chain_limits`]), N.
    pub fn chain_limits(&self) -> (f64, f64) {
        self.drives[0].config().chain_limits()
    }

    /// Writes a controller's feedback and feedforward forces (N) for the next servo period: the
    /// feedforward goes through each chain's feedforward path as built, then both add up to the
    /// command of each drive. A non-finite command is refused and the previous commands stay.
    pub fn write_command(
        &mut self,
        feedback_n: &Vector6<f64>,
        feedforward_n: &Vector6<f64>,
    ) -> Result<(), RigError> {
        let total =
            Vector6::from_fn(|i, _| feedback_n[i] + self.chains[i].feedforward_n(feedforward_n[i]));
        self.write(&total)
    }

    /// Writes the six force commands (N) for the next servo period; a non-finite command is refused and
    /// the previous commands stay.
    pub fn write(&mut self, force_commands_n: &Vector6<f64>) -> Result<(), RigError> {
        if let Some(i) = force_commands_n.iter().position(|f| !f.is_finite()) {
            return Err(RigError::NonFiniteCommand {
                slider: i + 1,
                value: force_commands_n[i],
                time_s: self.reading.time_s,
            });
        }
        self.commands_n = *force_commands_n;
        Ok(())
    }

    /// Advances one servo period: drives turn commands into forces, the plant moves, the instruments
    /// sample the new state.
    pub fn step(&mut self) -> Result<&RigReading, RigError> {
        let before = self.plant.state();
        let dt = self.plant.dt_s();
        let mut forces = Vector6::zeros();
        let mut outputs = self.reading.drives;
        for (i, (drive, load)) in self.drives.iter_mut().zip(&mut self.loads).enumerate() {
            outputs[i] = drive.step(self.commands_n[i]);
            forces[i] = outputs[i].force_n;
            if !load.is_inert() {
                forces[i] += load.force_n(before.q_m[i], before.q_dot_m_per_s[i], dt);
            }
        }
        self.plant.set_forces(&forces)?;
        self.plant.step()?;
        let state = self.plant.state();
        let instruments = if self.calibration_instruments {
            if self.poses.len() == POSE_HISTORY {
                self.poses.pop_front();
            }
            self.poses.push_back(state.pose);
            let sensed = sensed_kinematics(&state, &self.poses, self.plant.dt_s());
            self.instruments.sample(&state.q_m, &sensed)
        } else {
            self.instruments.sample_encoders(&state.q_m)
        };
        self.reading = RigReading {
            time_s: state.time_s,
            instruments,
            drives: outputs,
        };
        Ok(&self.reading)
    }

    /// The latest reading.
    pub fn read(&self) -> &RigReading {
        &self.reading
    }

    /// The true state (for metrics; a controller must not use it).
    pub fn true_state(&self) -> PlantState {
        self.plant.state()
    }

    /// The plant the rig steps (for its kind, servo period and closure gap; a controller must not
    /// use it).
    pub fn plant(&self) -> &dyn Plant {
        self.plant.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The static forces commanded through the drives hold the platform at home; the instruments read
    /// the platform at rest (accelerometer z channel = 98 mV/(m/s^2) x 9.81 m/s^2).
    #[test]
    fn rig_holds_home_with_static_commands_and_reads_gravity() {
        let p = Platform::default_platform().expect("platform");
        let cfg = RigConfig::default_for(&p).expect("config");
        let mut rig = Rig::new(&p, &cfg, &p.home(), &Vector6::zeros()).expect("rig");
        let f = sim_model::dynamics::static_forces(&p, &p.home()).expect("statics");
        rig.write(&f).expect("finite");
        for _ in 0..10 {
            rig.step().expect("step");
        }
        let r = rig.read();
        // The drives start at zero current and deliver the command one period (0.4 ms) plus the current
        // loop's 0.11 ms later, so the platform first falls for ~0.5 ms: ~g * 0.5 ms * 4 ms = 20 um of
        // sag in 4 ms, not more than 50 um; and by then the full static force acts.
        let sag = (rig.true_state().q_m - p.home_q_m()).amax();
        assert!(sag > 1e-7 && sag < 50e-6, "sag {sag:e} m");
        for (d, f) in r.drives.iter().zip(f.iter()) {
            assert!(
                (d.force_n - f).abs() < 0.01,
                "drive force {} vs command {f}",
                d.force_n
            );
        }
        // The beam is vertical at the plate's centre: it sees the platform's fall (the plate does not
        // tilt at home by symmetry), to the interferometer's picometre noise.
        let fall = rig.true_state().pose.z - p.home().z;
        let seen = r.instruments.interferometer.displacement_m;
        assert!(
            fall < -1e-7 && (seen - fall).abs() < 1e-9,
            "interferometer {seen:e} m, true {fall:e} m"
        );
        // The accelerometer sees the start-up jolt too (the acceleration of the positions: a fall,
        // then the catch at 1-2 ms) and its 1 kHz filter rings for a few periods after it; 4 ms
        // later it reads the platform at rest.
        for _ in 0..10 {
            rig.step().expect("step");
        }
        let uz = rig.read().instruments.accelerometer.voltage_v.z;
        assert!((uz - 0.098 * 9.81).abs() < 2e-3, "z channel {uz} V");
        let bad = Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0);
        assert!(matches!(
            rig.write(&bad),
            Err(RigError::NonFiniteCommand { slider: 2, .. })
        ));
    }

    /// A machine whose platform as built does not validate is refused with the description's
    /// error kept whole as the source, in the same words as before.
    #[test]
    fn a_refused_platform_as_built_keeps_its_description_error_as_the_source() {
        use std::error::Error as _;
        let p = Platform::default_platform().expect("platform");
        let mut m = MachineAsBuilt::ideal();
        m.source = "short-leg rig".into();
        // A leg 0.3 m short cannot reach its rail at home.
        m.deviations.leg_length_m[3] = -0.3;
        let description = m.true_platform(&p).expect_err("does not assemble");
        let mut cfg = RigConfig::default_for(&p).expect("config");
        cfg.plant = PlantKind::Reduced;
        cfg.machine = Arc::new(m);
        let Err(e) = Rig::new(&p, &cfg, &p.home(), &Vector6::zeros()) else {
            panic!("the rig was built");
        };
        assert_eq!(
            e.to_string(),
            format!("the rig short-leg rig: {description}")
        );
        assert_eq!(
            e.source()
                .and_then(|s| s.downcast_ref::<sim_model::DescriptionError>()),
            Some(&description),
            "{e:?}"
        );
        // A machine that does not assemble at the start says so before the kinematics' words.
        let k = sim_model::KinematicsError::Singular {
            leg: 0,
            min_leg_rail_cos: 0.0,
        };
        let e = RigError::AsBuiltStart {
            rig: "r".into(),
            source: k.clone(),
        };
        assert_eq!(
            e.to_string(),
            format!("the rig r: the machine as built does not assemble at the start: {k}")
        );
        assert_eq!(
            e.source()
                .and_then(|s| s.downcast_ref::<sim_model::KinematicsError>()),
            Some(&k)
        );
    }
}
