//! One motion under one controller on the simulated rig, start to finish.

use sim_control::Backend;
use sim_control::plan::Trajectory;
use sim_control::run::{Phase, RunError, run_closed_loop};
use sim_control::{ControlError, Param, Plan};
use sim_drive::{Limits, Supervisor};
use sim_model::motion::check_motion;
use sim_model::{Motion, MotionError, Platform};
use sim_plant::drive::CommandInput;
use sim_plant::{Rig, RigConfig, RigError};
use std::sync::Arc;

use crate::backend::SimBackend;
use crate::choice::ControllerChoice;
use crate::emulated::emulated_drives;
use crate::record::{
    BackendSummary, CurrentLimits, MotionSummary, RunRecord, RunStatus, SUMMARY_SCHEMA_VERSION,
    Sample, Seen, Summary, slider_figures,
};

/// Everything that defines one run.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The platform the run moves; shared with the plan and the controller's model.
    pub platform: Arc<Platform>,
    /// The motion to follow after the hold (base frame, SI).
    pub motion: Motion,
    /// How the motion is named in records, e.g. `z 10 mm 0.5 Hz`.
    pub motion_label: String,
    /// Duration of the motion after the hold (s).
    pub duration_s: f64,
    /// Time the start pose is held before the motion starts (s), for the servo to settle.
    pub hold_s: f64,
    /// Time at the start of the motion left out of the figures (s): whole cycles to discard.
    pub discard_s: f64,
    /// The control law: a Rhai script or a native twin, compiled once.
    pub controller: ControllerChoice,
    /// Parameter overrides, typed where they were given typed (an experiment's JSON, the viewer)
    /// and as written where they were written (`--set`).
    pub overrides: Vec<sim_control::Override>,
    /// How the servo's reference is made from the motion: exactly, or as a PMAC SPLINE1 move.
    pub trajectory: Trajectory,
    /// The simulated rig: the plant, the machine as built, its drives and instruments, the servo
    /// period and the seed of its noise.
    pub rig: RigConfig,
    /// What the controller drives: the simulated rig directly, or the drive adapter over six
    /// emulated CiA 402 drives moving the same rig (behind the safety supervisor).
    pub backend: BackendChoice,
    /// The most servo ticks (hold and motion) the run may take: [`MAX_TICKS`] unless raised.
    pub max_ticks: usize,
}

/// The most servo ticks a run takes unless its spec raises `max_ticks`: 2.5e6, 1,000 s at the
/// paper's 0.4 ms. Its record holds about 1.2 GB; a longer run is more likely a unit mistake
/// (`--hold 1e30s`, `--period 1e-9s`) than a wish, and is refused before anything runs.
pub const MAX_TICKS: usize = 2_500_000;

/// The shortest and the longest servo period a run takes (s): 10 us (100 kHz, beyond any servo
/// loop of this kind) to 10 ms (a servo slower than that is not what a plant step of this size
/// was made for).
pub const SERVO_PERIOD_RANGE_S: [f64; 2] = [1e-5, 1e-2];

impl RunSpec {
    /// The spec on the drive chain its back end has: the emulated EtherCAT drives take their
    /// command over the fieldbus (no DAC, no analogue full scale or offset), whatever the rig
    /// says of the paper's analogue chain; the simulated rig keeps the rig's chain.
    pub fn on_its_drive_chain(&self) -> std::borrow::Cow<'_, RunSpec> {
        match self.backend {
            BackendChoice::EmulatedDrives if self.rig.drive.input != CommandInput::Fieldbus => {
                std::borrow::Cow::Owned(self.with_command_input(CommandInput::Fieldbus))
            }
            _ => std::borrow::Cow::Borrowed(self),
        }
    }

    /// The spec with the rig's drives taking their command through `input`: `Fieldbus` for a
    /// run on EtherCAT drives, real or emulated at the frame level.
    pub fn with_command_input(&self, input: CommandInput) -> RunSpec {
        let mut spec = self.clone();
        spec.rig.drive.input = input;
        spec
    }

    /// The plan the controller follows: the motion after the hold, as the trajectory makes it.
    pub fn plan(&self) -> Plan {
        Plan::new(self.platform.clone(), self.motion.clone(), self.hold_s)
            .with_trajectory(self.trajectory)
    }

    /// The simulated rig at the start of `plan` as the controller's back end, the plant named:
    /// `--backend sim` and the viewer's run.
    pub fn sim_backend(&self, plan: &Plan) -> Result<SimBackend, RigError> {
        Ok(SimBackend::new(
            self.rig_at_start(plan)?,
            self.rig.plant.name(),
        ))
    }

    /// The simulated rig at the start of `plan`, at rest: what every simulated run (and the
    /// emulated segment) moves.
    pub fn rig_at_start(&self, plan: &Plan) -> Result<Rig, RigError> {
        Rig::new(
            &self.platform,
            &self.rig,
            &plan.start_pose(),
            &nalgebra::Vector6::zeros(),
        )
    }
}

/// Plant settings for a servo period (s), within [`SERVO_PERIOD_RANGE_S`].
pub fn servo_settings(period_s: f64) -> Result<sim_plant::PlantSettings, LabError> {
    let [lo, hi] = SERVO_PERIOD_RANGE_S;
    if (lo..=hi).contains(&period_s) {
        Ok(sim_plant::PlantSettings::with_dt(period_s))
    } else {
        Err(LabError::ServoPeriod {
            found_s: period_s,
            range_s: SERVO_PERIOD_RANGE_S,
        })
    }
}

/// The servo ticks of a run of `hold_s + duration_s` at `dt`, refused beyond `max_ticks` with
/// the numbers: the ticks, the memory the record would take, the limit and how to raise it.
pub fn checked_ticks(
    hold_s: f64,
    duration_s: f64,
    dt: f64,
    max_ticks: usize,
) -> Result<usize, LabError> {
    let ticks = ((hold_s + duration_s) / dt).round();
    if ticks.is_finite() && ticks <= max_ticks as f64 {
        return Ok(ticks as usize);
    }
    let gb = ticks * std::mem::size_of::<crate::record::Sample>() as f64 / 1e9;
    // Plain numbers where they are readable, powers of ten where they are not.
    let short = |x: f64| {
        if x.abs() >= 1e6 {
            format!("{x:.3e}")
        } else {
            format!("{}", (x * 1e6).round() / 1e6)
        }
    };
    Err(LabError::TooLong {
        message: format!(
            "{} s of hold and {} s of motion at a {} us servo period are {} ticks, whose record would take {} GB; the limit is {max_ticks} ticks ({} s at this period): shorten the run, or raise the limit (`--max-ticks`, or `max_ticks` in an experiment) if you mean it",
            short(hold_s),
            short(duration_s),
            short(dt * 1e6),
            short(ticks),
            short((gb * 100.0).round() / 100.0),
            short(max_ticks as f64 * dt)
        ),
    })
}

/// The back end of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum BackendChoice {
    /// The simulated rig directly.
    #[default]
    #[serde(rename = "sim")]
    Sim,
    /// The drive adapter over six emulated CiA 402 drives moving the rig, behind the supervisor.
    #[serde(rename = "emulated")]
    EmulatedDrives,
}

impl BackendChoice {
    /// `sim` or `emulated`, as a command line or an experiment names it; None for anything else.
    pub fn parse(s: &str) -> Option<BackendChoice> {
        match s {
            "sim" => Some(BackendChoice::Sim),
            "emulated" => Some(BackendChoice::EmulatedDrives),
            _ => None,
        }
    }
}

impl From<MotionError> for LabError {
    fn from(e: MotionError) -> Self {
        LabError::Motion(e)
    }
}

/// A run that could not start: its controller, its parameters, its motion or its rig is wrong.
/// (A failure while running is not an error: it is recorded in the run's summary.)
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// The controller does not compile or initialise, or a parameter is unknown or wrong.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The refusal is in the message, not a `source`: a report chain prints it once.
    #[error("the motion cannot run: {0}")]
    Motion(MotionError),
    /// The simulated rig cannot be built at the start pose.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// A rig file (the machine as built) does not read.
    #[error(transparent)]
    RigFile(#[from] sim_plant::as_built::RigFileError),
    /// The platform description does not read, or a transform of it (a payload) is refused.
    #[error(transparent)]
    Platform(#[from] sim_model::DescriptionError),
    /// A servo period outside [`SERVO_PERIOD_RANGE_S`].
    #[error(
        "expected a servo period from {} us to {} ms, found {found_s} s",
        .range_s[0] * 1e6,
        .range_s[1] * 1e3
    )]
    ServoPeriod {
        /// The period asked for (s).
        found_s: f64,
        /// The shortest and the longest period taken (s).
        range_s: [f64; 2],
    },
    /// A run that would take more ticks than its limit.
    #[error("the run is too long: {message}")]
    TooLong {
        /// The ticks, the record's memory, the limit and how to raise it.
        message: String,
    },
    /// A value of the run that is out of its range (a time, a segment, a drives' cycle).
    #[error("{what}: expected {expected}, found {found}")]
    Invalid {
        /// Which value, as a user names it.
        what: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What it is, with its unit.
        found: String,
    },
}

fn param_json(p: &Param) -> serde_json::Value {
    match p {
        Param::Number(x) => serde_json::json!(x),
        Param::Bool(b) => serde_json::json!(b),
        Param::Text(s) => serde_json::json!(s),
    }
}

/// Runs `spec`: checks the motion (reach, limits, forces) and the controller's parameters first,
/// then holds the start pose for `hold_s` and runs the motion for `duration_s`. A controller that
/// fails while running stops the run after a ramp-down; the record keeps every tick up to then and
/// the summary says what failed and when.
pub fn run_motion(spec: &RunSpec) -> Result<RunRecord, LabError> {
    let spec = &*spec.on_its_drive_chain();
    let dt = spec.rig.servo_period_s();
    let Prepared {
        params,
        plan,
        mut controller,
        steps,
        ..
    } = Prepared::new(spec, dt)?;
    let (samples, outcome, backend_name) = match spec.backend {
        BackendChoice::Sim => {
            let mut b = spec.sim_backend(&plan)?;
            let (s, o) = drive_loop(&mut b, controller.as_mut(), &plan, steps, |b| seen(b.rig()));
            (s, o, backend_summary("sim", &b))
        }
        BackendChoice::EmulatedDrives => {
            let drives = emulated_drives(
                spec.rig_at_start(&plan)?,
                &spec.platform,
                spec.rig.instruments.encoder.resolution_m,
            );
            let limits = Limits::for_platform(&spec.platform);
            let mut b = Supervisor::new(drives, limits, Some(plan.clone()));
            let (s, o) = drive_loop(&mut b, controller.as_mut(), &plan, steps, |b| {
                seen(&b.inner_ref().process_ref().plant.0)
            });
            (s, o, backend_summary("emulated", &b))
        }
    };
    Ok(record(spec, &params, dt, backend_name, samples, outcome))
}

/// Runs `spec`'s controller along its motion on a back end that is not the simulated rig (the
/// EtherCAT drives), configured and activated here: the same checks, plan, controller and closed
/// loop as [`run_motion`], and the same record. A rig has no instruments in the drives' data and no
/// true pose: those columns are NaN (the interferometer and accelerometer are read by the lab's own
/// acquisition).
pub fn run_on_backend<B: Backend>(spec: &RunSpec, backend: &mut B) -> Result<RunRecord, LabError> {
    let prepared = Prepared::new(spec, backend.period_s())?;
    prepared.run(spec, backend)
}

/// A run made ready for a back end: everything checked and the controller compiled, so that what
/// takes time is done before a segment is brought up (a drive's watchdog expects the first cyclic
/// frame within a few periods of bring-up, not after a script's compilation).
pub struct Prepared {
    params: sim_control::Params,
    plan: Arc<Plan>,
    controller: Box<dyn sim_control::Controller + Send>,
    dt: f64,
    /// The run's servo ticks, hold and motion.
    steps: usize,
}

impl Prepared {
    /// Checks `spec` at servo period `dt` and builds its controller: what every run does before
    /// it starts, and all an experiment's dry run does, which thus approves exactly what would
    /// start.
    pub fn new(spec: &RunSpec, dt: f64) -> Result<Prepared, LabError> {
        let (params, steps) = checked(spec, dt)?;
        let plan = Arc::new(spec.plan());
        let controller = spec.controller.build(&params, &plan, dt)?;
        Ok(Prepared {
            params,
            plan,
            controller,
            dt,
            steps,
        })
    }

    /// The plan the controller was built for.
    pub fn plan(&self) -> &Arc<Plan> {
        &self.plan
    }

    /// The parameters in force, the plan and the controller built: for a caller that drives the
    /// loop itself (the viewer's open-ended run).
    pub fn into_parts(
        self,
    ) -> (
        sim_control::Params,
        Arc<Plan>,
        Box<dyn sim_control::Controller + Send>,
    ) {
        (self.params, self.plan, self.controller)
    }

    /// Runs on `backend` (whose period must be the one prepared for) and records it.
    pub fn run<B: Backend>(
        mut self,
        spec: &RunSpec,
        backend: &mut B,
    ) -> Result<RunRecord, LabError> {
        let dt = self.dt;
        if (backend.period_s() - dt).abs() > 1e-12 {
            return Err(LabError::Invalid {
                what: "back end's servo period",
                expected: "the period the run was prepared for",
                found: format!("{} us against {} us", backend.period_s() * 1e6, dt * 1e6),
            });
        }
        let (samples, outcome) = drive_loop(
            backend,
            self.controller.as_mut(),
            &self.plan,
            self.steps,
            |_| Seen::unmeasured(),
        );
        let backend = backend_summary("rig", backend);
        Ok(record(spec, &self.params, dt, backend, samples, outcome))
    }
}

/// The back end's own conditions at servo period `dt` (s): the emulated drives run only at the
/// drives' cycles (`sim_drive::cycle`), so a run at any other stops at its first tick; it is
/// refused before it starts instead.
pub fn check_backend(spec: &RunSpec, dt: f64) -> Result<(), LabError> {
    if spec.backend == BackendChoice::EmulatedDrives {
        sim_drive::cycle::cycle_ns(dt).map_err(|e| LabError::Invalid {
            what: "servo period for the emulated drives",
            expected: "a multiple of 62.5 us of at least 250 us (e.g. 0.375 ms, 0.5 ms)",
            found: format!("{} us", e.period_us),
        })?;
    }
    Ok(())
}

/// The times, the run's length in ticks, the motion at servo period `dt` and the controller's
/// parameters (defaults with the overrides), checked before anything runs ([`Prepared::new`]);
/// the parameters and the ticks.
fn checked(spec: &RunSpec, dt: f64) -> Result<(sim_control::Params, usize), LabError> {
    check_backend(spec, dt)?;
    for (what, v) in [
        ("duration", spec.duration_s),
        ("hold", spec.hold_s),
        ("discard", spec.discard_s),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(LabError::Invalid {
                what,
                expected: "zero or a positive time in s",
                found: v.to_string(),
            });
        }
    }
    // The reference's segment time, wherever it was given (`--segment`, an experiment's
    // `segment_ms`): the one rule, here.
    if let Trajectory::Spline1 { segment_s } = spec.trajectory
        && !(segment_s.is_finite() && segment_s > 0.0)
    {
        return Err(LabError::Invalid {
            what: "the SPLINE1 segment time (--segment, or segment_ms in an experiment)",
            expected: "a positive time",
            found: format!("{segment_s} s"),
        });
    }
    let steps = checked_ticks(spec.hold_s, spec.duration_s, dt, spec.max_ticks)?;
    check_motion(&spec.platform, &spec.motion, spec.duration_s, 1.0 / dt)?;
    let mut params = spec.controller.defaults()?;
    params
        .apply_overrides(&spec.overrides)
        .map_err(|reason| ControlError::Param {
            controller: spec.controller.name(),
            reason,
        })?;
    Ok((params, steps))
}

/// What `backend` is, for the summary: `kind` and its own name.
fn backend_summary<B: Backend>(kind: &'static str, backend: &B) -> BackendSummary {
    BackendSummary {
        kind,
        name: backend.name().to_string(),
    }
}

/// The record of a run: its samples and their summary.
fn record(
    spec: &RunSpec,
    params: &sim_control::Params,
    dt: f64,
    backend: BackendSummary,
    samples: Vec<Sample>,
    outcome: Result<(), RunError>,
) -> RunRecord {
    let ticks = samples.iter().filter(|s| s.phase == Phase::Control).count();
    let summary = Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        controller: spec.controller.name(),
        plant: (backend.kind != "rig").then(|| spec.rig.plant.name()),
        backend,
        platform: spec.platform.source().to_string(),
        rig: spec.rig.machine.source.clone(),
        instruments: spec.rig.instruments_source.clone(),
        motion: MotionSummary::of(&spec.motion, &spec.motion_label),
        parameters: params
            .0
            .iter()
            .map(|(k, v)| (k.clone(), param_json(v)))
            .collect(),
        servo_period_s: dt,
        hold_s: spec.hold_s,
        duration_s: spec.duration_s,
        ticks,
        status: if outcome.is_ok() {
            RunStatus::Completed
        } else {
            RunStatus::Failed
        },
        error: outcome.err().map(|e| e.to_string()),
        window_s: [spec.hold_s + spec.discard_s, spec.hold_s + spec.duration_s],
        current_limits_a: CurrentLimits {
            command_input: spec.rig.drive.input,
            command_full_scale: spec.rig.drive.command_full_scale_a(),
            peak: spec.rig.drive.current_peak_a,
            continuous: spec.rig.drive.current_continuous_a,
        },
        sliders: slider_figures(&samples, spec.hold_s + spec.discard_s),
    };
    RunRecord { samples, summary }
}

/// The instruments' reading and the platform's true pose at the rig's present instant.
fn seen(rig: &Rig) -> Seen {
    let i = &rig.read().instruments;
    Seen {
        interferometer_m: i.interferometer.displacement_m,
        accelerometer_v: i.accelerometer.voltage_v.into(),
        pose: rig.true_state().pose,
    }
}

/// Runs `steps` ticks of `controller` on `backend`, recording each with the instruments seen at the
/// same instant as the encoders.
fn drive_loop<B: Backend>(
    backend: &mut B,
    controller: &mut dyn sim_control::Controller,
    plan: &Plan,
    steps: usize,
    instruments: impl Fn(&B) -> Seen,
) -> (Vec<Sample>, Result<(), RunError>) {
    let mut samples = Vec::with_capacity(steps + 64);
    let outcome = run_closed_loop(
        backend,
        controller,
        plan,
        steps,
        instruments,
        |tick, seen| samples.push(Sample::from_tick(tick, seen)),
    );
    (samples, outcome.map(|_| ()))
}
