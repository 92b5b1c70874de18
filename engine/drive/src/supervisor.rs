//! The safety supervisor: wraps any [`Backend`] (the simulated one too, so tests exercise it) and
//! checks every reading and every command against the limits. A trip ramps the last good command to
//! zero, quick-stops and disables the drives, and latches a fault that only [`Supervisor::reset`]
//! clears. A command beyond a limit is never sent.
//!
//! What it guards: soft stroke limits with a braking margin (the slider must be able to stop inside
//! them at the braking deceleration), slider speed, command force, following error and deviation from
//! the model's force (both against the plan), a per-cycle deadline, and the back end's own failures
//! (a drive fault, lost process data). Two checks watch the loop itself: the back end's time must
//! advance between the reads around a write (process data that stop arriving, or come back stale,
//! trip it), and on a real-time back end the reads must follow each other within a heartbeat bound.
//! What it cannot guard: anything once the computer or the transport is dead; the drives' own
//! process-data watchdog, which the drive adapter requires at configure, stops the motors then. A
//! hardware e-stop chain to the drives' safe torque off is still required.

use nalgebra::Vector6;
use sim_control::run::{ramp_command, ramp_steps};
use sim_control::{Backend, BackendError, BackendState, Command, Lifecycle, Plan};
use sim_model::Platform;
use sim_model::dynamics::inverse_dynamics;
use std::sync::Arc;
use std::time::Instant;

/// The limits the supervisor enforces. SI units.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Limits {
    /// Soft stroke limits per slider (m), inside the mechanical stroke.
    pub stroke_m: [[f64; 2]; 6],
    /// Deceleration the drives can surely brake a slider with (m/s^2), for the stopping distance.
    pub braking_m_per_s2: f64,
    /// Largest slider speed |q_dot| a reading may show, on the servo's velocity estimates.
    pub speed_m_per_s: f64,
    /// Largest force a command may ask of a drive (N).
    pub force_n: f64,
    /// Largest following error |q_ref - q| (m).
    pub following_error_m: f64,
    /// Largest difference between the command and the model's force for the plan (N).
    pub model_deviation_n: f64,
    /// Longest time between a reading and the command that answers it (s), if enforced.
    pub deadline_s: Option<f64>,
    /// Longest wall-clock time between two readings while active (s), if enforced: the heartbeat
    /// of the loop, a stalled controller or a skipped cycle.
    pub heartbeat_s: Option<f64>,
    /// Time the forces are ramped to zero over after a trip (s).
    pub ramp_down_s: f64,
}

impl Limits {
    /// Limits for a platform: the stroke less 5 mm at each end, a braking deceleration of 20 m/s^2
    /// (two thirds of what the drives' full force gives the 3.6 kg effective slider mass), the
    /// platform's slider speed plus 20 %, the drive chain's force limit, 1 mm of following error,
    /// 50 N of model deviation, no deadline (a simulation is not real time), a 20 ms ramp.
    pub fn for_platform(p: &Platform) -> Limits {
        Limits {
            stroke_m: std::array::from_fn(|i| {
                let [lo, hi] = p.joints()[i].stroke_m;
                [lo + 5e-3, hi - 5e-3]
            }),
            braking_m_per_s2: 20.0,
            speed_m_per_s: p.limits().slider_speed_m_per_s * 1.2,
            force_n: p.actuation().force_limit_n(),
            following_error_m: 1e-3,
            model_deviation_n: 50.0,
            deadline_s: None,
            heartbeat_s: None,
            ramp_down_s: sim_control::run::DEFAULT_RAMP_DOWN_S,
        }
    }

    /// The same limits with the real-time checks a rig needs at `period_s`: the command within half
    /// a period of its reading, and readings no more than two periods apart (one skipped cycle).
    pub fn real_time(mut self, period_s: f64) -> Limits {
        self.deadline_s = Some(0.5 * period_s);
        self.heartbeat_s = Some(2.0 * period_s);
        self
    }
}

/// Why the supervisor tripped.
#[derive(Clone, Debug, PartialEq)]
pub enum TripReason {
    /// The slider could not stop inside its soft limit: predicted stop position (m).
    Stroke {
        /// The slider, 1 to 6.
        slider: usize,
        /// Where it would stop at the braking deceleration, q + v |v| / (2 a), along its rail.
        stop_at_m: f64,
    },
    /// A reading's velocity estimate was past the speed limit.
    Speed {
        /// The slider, 1 to 6.
        slider: usize,
        /// Its velocity estimate, signed.
        speed_m_per_s: f64,
    },
    /// A command's total force (feedback plus feedforward) was past the force limit; it was not
    /// sent.
    Force {
        /// The slider, 1 to 6.
        slider: usize,
        /// The total force asked, signed.
        force_n: f64,
    },
    /// A command's force was NaN or infinite; it was not sent.
    NonFinite {
        /// The slider of the first non-finite force, 1 to 6.
        slider: usize,
    },
    /// At a command, the last reading was further from the plan's slider position than the
    /// following-error limit (checked only with a plan).
    FollowingError {
        /// The slider, 1 to 6.
        slider: usize,
        /// The following error q_ref - q, signed.
        error_m: f64,
    },
    /// A command's total force differed from the inverse dynamics of the plan's reference by more
    /// than the limit (checked only with a plan); it was not sent.
    ModelDeviation {
        /// The slider, 1 to 6.
        slider: usize,
        /// The command's force less the model's, signed.
        deviation_n: f64,
    },
    /// A command came later after its reading than the deadline.
    Deadline {
        /// The time from the reading to the command, by the supervisor's [`Clock`].
        elapsed_s: f64,
    },
    /// The loop's readings came further apart than the heartbeat bound (wall clock).
    Heartbeat {
        /// The time between the two readings, by the supervisor's [`Clock`].
        gap_s: f64,
        /// The bound, [`Limits::heartbeat_s`].
        limit_s: f64,
    },
    /// A reading after a write did not advance the back end's time: no fresh process data.
    Stale {
        /// The back end's time of the reading after the write (s).
        time_s: f64,
        /// The back end's time of the reading before it (s).
        previous_s: f64,
    },
    /// The back end failed (a drive fault, lost process data, a plant failure).
    Backend {
        /// The back end's error, as its message.
        message: String,
    },
}

impl std::fmt::Display for TripReason {
    /// The reason as a message: the quantity, the slider, the value in the unit a user reads.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TripReason::Stroke { slider, stop_at_m } => write!(
                f,
                "slider {slider} could not stop inside its soft stroke limits (it would stop at {:.3} mm)",
                stop_at_m * 1e3
            ),
            TripReason::Speed {
                slider,
                speed_m_per_s,
            } => write!(
                f,
                "slider {slider} moved at {speed_m_per_s:.4} m/s, past the speed limit"
            ),
            TripReason::Force { slider, force_n } => write!(
                f,
                "the command asked slider {slider} for {force_n:.3} N, past the force limit"
            ),
            TripReason::NonFinite { slider } => {
                write!(f, "the command for slider {slider} is not a finite number")
            }
            TripReason::FollowingError { slider, error_m } => write!(
                f,
                "slider {slider}'s following error reached {:.1} um",
                error_m * 1e6
            ),
            TripReason::ModelDeviation {
                slider,
                deviation_n,
            } => write!(
                f,
                "the command for slider {slider} deviates {deviation_n:.3} N from the model's force for the plan"
            ),
            TripReason::Deadline { elapsed_s } => write!(
                f,
                "the command came {:.1} us after its reading, past the deadline",
                elapsed_s * 1e6
            ),
            TripReason::Heartbeat { gap_s, limit_s } => write!(
                f,
                "missed heartbeat: readings {:.1} us apart, against {:.1} us",
                gap_s * 1e6,
                limit_s * 1e6
            ),
            TripReason::Stale { time_s, previous_s } => write!(
                f,
                "stale process data: the reading after a write is at t = {time_s:.6} s, the one before at {previous_s:.6} s"
            ),
            TripReason::Backend { message } => write!(f, "{message}"),
        }
    }
}

/// One trip: when, why, and what the ramp-down did.
#[derive(Clone, Debug, PartialEq)]
pub struct Trip {
    /// The back end's time of the latest reading at the trip (s), the tripping one if a reading
    /// tripped; 0 before any reading.
    pub time_s: f64,
    /// Why it tripped.
    pub reason: TripReason,
    /// The commands written during the ramp-down, with the time of each.
    pub ramp: Vec<(f64, Command)>,
}

/// A clock for the deadline; replaced by a fake in tests.
pub trait Clock: Send {
    /// The time now (s), from the clock's own origin; only differences are used.
    fn now_s(&self) -> f64;
}

/// The monotonic wall clock.
pub struct WallClock(Instant);

impl Default for WallClock {
    fn default() -> Self {
        WallClock(Instant::now())
    }
}

impl Clock for WallClock {
    fn now_s(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}

/// Where the supervisor stands: watching, ramping down after a trip, or latched.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Safety {
    /// Every reading and command is checked.
    Watching,
    /// A trip: each write sends the next step of the ramp from `from` (whatever was asked), each
    /// read passes the back end's reading on unchecked; after the last step the drives are disabled.
    Ramping {
        from: Command,
        step: usize,
        steps: usize,
    },
    /// Disabled after a trip; only [`Supervisor::reset`] leaves it.
    Latched,
}

/// A [`Backend`] behind the safety checks.
///
/// A trip ramps the last good command to zero over [`Limits::ramp_down_s`] by
/// [`sim_control::run::ramp_command`], one step per servo tick: the loop that called keeps
/// ticking (`ClosedLoop::ramp_down`, so every ramp tick is in the run's record, with what the
/// plant did), and whatever it writes meanwhile is replaced by the ramp. If the caller stops
/// instead, [`Backend::deactivate`], [`Supervisor::reset`] and dropping the supervisor finish
/// the ramp first. Then the drives are disabled and the supervisor reports
/// [`Lifecycle::Error`] until reset.
pub struct Supervisor<B: Backend> {
    inner: B,
    limits: Limits,
    plan: Option<Arc<Plan>>,
    clock: Box<dyn Clock>,
    name: String,
    last_state: Option<BackendState>,
    last_good: Command,
    read_at_s: Option<f64>,
    /// A command went out since the last reading: the next reading must be newer.
    written: bool,
    safety: Safety,
    /// Every trip so far, oldest first.
    pub trips: Vec<Trip>,
}

impl<B: Backend> Supervisor<B> {
    /// Supervises `inner` with `limits`; with a plan, the following error and the model deviation
    /// are checked too.
    pub fn new(inner: B, limits: Limits, plan: Option<Arc<Plan>>) -> Self {
        let name = format!("{} (supervised)", inner.name());
        Supervisor {
            inner,
            limits,
            plan,
            clock: Box::new(WallClock::default()),
            name,
            last_state: None,
            last_good: Command::default(),
            read_at_s: None,
            written: false,
            safety: Safety::Watching,
            trips: Vec::new(),
        }
    }

    /// The same supervisor timing its deadline and heartbeat by `clock` (a fake in tests, the
    /// emulated ring's time in lockstep) instead of the wall clock.
    pub fn with_clock(mut self, clock: Box<dyn Clock>) -> Self {
        self.clock = clock;
        self
    }

    /// The supervised back end, to change (tests inject faults through it); what is done through
    /// it is not checked.
    pub fn inner(&mut self) -> &mut B {
        &mut self.inner
    }

    /// The supervised back end, to look at.
    pub fn inner_ref(&self) -> &B {
        &self.inner
    }

    /// Whether a trip has happened and not been reset (ramping down, or latched after it).
    pub fn is_latched(&self) -> bool {
        self.safety != Safety::Watching
    }

    /// Clears a latched fault, finishing a ramp still under way first: the back end must be
    /// activated again. The error is the ramp's or the disabling's, if either failed.
    pub fn reset(&mut self) -> Result<(), BackendError> {
        let finished = self.finish_ramp();
        self.safety = Safety::Watching;
        finished
    }

    fn latched_error(&self) -> BackendError {
        let why = self.trips.last().map_or("?".to_string(), |t| {
            format!("{} at t = {:.4} s", t.reason, t.time_s)
        });
        let after = match self.safety {
            Safety::Ramping { .. } => "ramping down, then latched until reset",
            _ => "latched until reset",
        };
        BackendError::Failed {
            backend: self.name.clone(),
            message: format!("tripped: {why}; {after}"),
            time_s: self.last_state.map_or(0.0, |s| s.time_s),
            source: None,
        }
    }

    /// Records the trip and starts the ramp from the last good command (or latches at once if the
    /// drives are not enabled). Nothing is written here: the ramp goes one step per write.
    fn trip(&mut self, reason: TripReason) -> BackendError {
        let time_s = self.last_state.map_or(0.0, |s| s.time_s);
        self.trips.push(Trip {
            time_s,
            reason,
            ramp: Vec::new(),
        });
        self.safety = if self.inner.lifecycle() == Lifecycle::Active {
            Safety::Ramping {
                from: self.last_good,
                step: 0,
                steps: ramp_steps(self.limits.ramp_down_s, self.inner.period_s()),
            }
        } else {
            Safety::Latched
        };
        self.latched_error()
    }

    /// One step of the ramp under way: writes it, and after the last disables the drives and
    /// latches. A failed write does not end the ramp (the frame may have reached the drives that
    /// are well): the step counts, and the failure is returned.
    fn ramp_step(&mut self) -> Result<(), BackendError> {
        let Safety::Ramping { from, step, steps } = self.safety else {
            return Ok(());
        };
        let cmd = ramp_command(&from, step + 1, steps);
        let t = self.last_state.map_or(0.0, |s| s.time_s);
        let written = self.inner.write(&cmd);
        if let Some(trip) = self.trips.last_mut() {
            trip.ramp.push((t, cmd));
        }
        let disabled = if step + 1 == steps {
            self.safety = Safety::Latched;
            self.disable()
        } else {
            self.safety = Safety::Ramping {
                from,
                step: step + 1,
                steps,
            };
            Ok(())
        };
        written.and(disabled)
    }

    /// Runs the rest of a ramp under way on its own (reading before each step, as a loop would;
    /// a failed reading or write does not stop it). The first failure is returned.
    fn finish_ramp(&mut self) -> Result<(), BackendError> {
        let mut failure = Ok(());
        while let Safety::Ramping { .. } = self.safety {
            if let Ok(s) = self.inner.read() {
                self.last_state = Some(s);
            }
            let step = self.ramp_step();
            if failure.is_ok() {
                failure = step;
            }
        }
        failure
    }

    /// Disables the drives if they are enabled.
    fn disable(&mut self) -> Result<(), BackendError> {
        if self.inner.lifecycle() == Lifecycle::Active {
            self.inner.deactivate()
        } else {
            Ok(())
        }
    }

    fn check_state(&self, s: &BackendState) -> Option<TripReason> {
        let l = &self.limits;
        for i in 0..6 {
            let (q, v) = (s.q_m[i], s.q_dot_m_per_s[i]);
            if v.abs() > l.speed_m_per_s {
                return Some(TripReason::Speed {
                    slider: i + 1,
                    speed_m_per_s: v,
                });
            }
            let stop_at_m = q + v * v.abs() / (2.0 * l.braking_m_per_s2);
            let [lo, hi] = l.stroke_m[i];
            if !(lo..=hi).contains(&stop_at_m) {
                return Some(TripReason::Stroke {
                    slider: i + 1,
                    stop_at_m,
                });
            }
        }
        None
    }

    /// The loop's own health at a reading: fresh data after a write (the back end's time advanced
    /// by at least half a period), and the heartbeat (wall clock since the previous reading).
    fn check_loop(&self, s: &BackendState, now_s: f64) -> Option<TripReason> {
        if let (true, Some(prev)) = (self.written, &self.last_state)
            && s.time_s < prev.time_s + 0.5 * self.inner.period_s()
        {
            return Some(TripReason::Stale {
                time_s: s.time_s,
                previous_s: prev.time_s,
            });
        }
        if let (Some(limit_s), Some(at)) = (self.limits.heartbeat_s, self.read_at_s)
            && now_s - at > limit_s
        {
            return Some(TripReason::Heartbeat {
                gap_s: now_s - at,
                limit_s,
            });
        }
        None
    }

    fn check_command(&self, cmd: &Command) -> Option<TripReason> {
        let l = &self.limits;
        if let Some((slider, _, _)) = cmd.first_non_finite() {
            return Some(TripReason::NonFinite { slider });
        }
        let total = cmd.total_n();
        if let Some(i) = total.iter().position(|f| f.abs() > l.force_n) {
            return Some(TripReason::Force {
                slider: i + 1,
                force_n: total[i],
            });
        }
        let (Some(plan), Some(s)) = (&self.plan, &self.last_state) else {
            return None;
        };
        let Ok(r) = plan.at(s.time_s) else {
            return None;
        };
        let e = r.q_m - s.q_m;
        if let Some(i) = e.iter().position(|x| x.abs() > l.following_error_m) {
            return Some(TripReason::FollowingError {
                slider: i + 1,
                error_m: e[i],
            });
        }
        if let Ok(model) = inverse_dynamics(&plan.platform, &r.pose, &r.twist, &r.accel) {
            let d: Vector6<f64> = total - model;
            if let Some(i) = d.iter().position(|x| x.abs() > l.model_deviation_n) {
                return Some(TripReason::ModelDeviation {
                    slider: i + 1,
                    deviation_n: d[i],
                });
            }
        }
        None
    }
}

impl<B: Backend> Backend for Supervisor<B> {
    fn name(&self) -> &str {
        &self.name
    }

    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    fn chain_limits(&self) -> sim_control::ChainLimits {
        self.inner.chain_limits()
    }

    fn lifecycle(&self) -> Lifecycle {
        match self.safety {
            Safety::Latched => Lifecycle::Error,
            _ => self.inner.lifecycle(),
        }
    }

    fn ramp_down_s(&self) -> f64 {
        self.limits.ramp_down_s
    }

    fn configure(&mut self) -> Result<(), BackendError> {
        if self.is_latched() {
            return Err(self.latched_error());
        }
        self.inner.configure()
    }

    fn activate(&mut self) -> Result<(), BackendError> {
        if self.is_latched() {
            return Err(self.latched_error());
        }
        self.last_good = Command::default();
        // The heartbeat and freshness count from the first reading after activation.
        self.read_at_s = None;
        self.written = false;
        self.inner.activate()
    }

    fn deactivate(&mut self) -> Result<(), BackendError> {
        match self.safety {
            Safety::Watching => self.inner.deactivate(),
            Safety::Ramping { .. } => self.finish_ramp(),
            Safety::Latched => self.disable(),
        }
    }

    fn read(&mut self) -> Result<BackendState, BackendError> {
        match self.safety {
            Safety::Watching => {}
            Safety::Ramping { .. } => {
                // Unchecked; a failed reading does not stop the ramp (the other drives still
                // need it): the next write sends the next step all the same.
                let s = self.inner.read()?;
                self.last_state = Some(s);
                return Ok(s);
            }
            Safety::Latched => return Err(self.latched_error()),
        }
        let s = match self.inner.read() {
            Ok(s) => s,
            Err(e) => {
                return Err(self.trip(TripReason::Backend {
                    message: e.to_string(),
                }));
            }
        };
        let now_s = self.clock.now_s();
        let active = self.inner.lifecycle() == Lifecycle::Active;
        let loop_fault = active.then(|| self.check_loop(&s, now_s)).flatten();
        self.last_state = Some(s);
        self.read_at_s = Some(now_s);
        self.written = false;
        if let Some(reason) = loop_fault.or_else(|| active.then(|| self.check_state(&s)).flatten())
        {
            return Err(self.trip(reason));
        }
        Ok(s)
    }

    fn write(&mut self, command: &Command) -> Result<(), BackendError> {
        match self.safety {
            Safety::Watching => {}
            Safety::Ramping { .. } => return self.ramp_step(),
            Safety::Latched => return Err(self.latched_error()),
        }
        if let (Some(deadline), Some(at)) = (self.limits.deadline_s, self.read_at_s) {
            let elapsed_s = self.clock.now_s() - at;
            if elapsed_s > deadline {
                return Err(self.trip(TripReason::Deadline { elapsed_s }));
            }
        }
        if let Some(reason) = self.check_command(command) {
            return Err(self.trip(reason));
        }
        if let Err(e) = self.inner.write(command) {
            return Err(self.trip(TripReason::Backend {
                message: e.to_string(),
            }));
        }
        self.last_good = *command;
        self.written = true;
        Ok(())
    }
}

impl<B: Backend> Drop for Supervisor<B> {
    /// A ramp still under way is finished before the drives are let go.
    fn drop(&mut self) {
        if let Err(e) = self.finish_ramp() {
            eprintln!("{}: the ramp-down after a trip failed: {e}", self.name);
        }
    }
}
