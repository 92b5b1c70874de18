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
use sim_control::{Backend, BackendError, BackendState, Command, Lifecycle, Plan};
use sim_model::Platform;
use sim_model::dynamics::inverse_dynamics;
use std::sync::Arc;
use std::time::Instant;

/// The limits the supervisor enforces. SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Soft stroke limits per slider (m), inside the mechanical stroke.
    pub stroke_m: [[f64; 2]; 6],
    /// Deceleration the drives can surely brake a slider with (m/s^2), for the stopping distance.
    pub braking_m_per_s2: f64,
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
                let [lo, hi] = p.joints[i].stroke_m;
                [lo + 5e-3, hi - 5e-3]
            }),
            braking_m_per_s2: 20.0,
            speed_m_per_s: p.limits.slider_speed_m_per_s * 1.2,
            force_n: p.actuation.force_limit_n(),
            following_error_m: 1e-3,
            model_deviation_n: 50.0,
            deadline_s: None,
            heartbeat_s: None,
            ramp_down_s: 0.02,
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
        slider: usize,
        stop_at_m: f64,
    },
    Speed {
        slider: usize,
        speed_m_per_s: f64,
    },
    Force {
        slider: usize,
        force_n: f64,
    },
    NonFinite {
        slider: usize,
    },
    FollowingError {
        slider: usize,
        error_m: f64,
    },
    ModelDeviation {
        slider: usize,
        deviation_n: f64,
    },
    Deadline {
        elapsed_s: f64,
    },
    /// The loop's readings came further apart than the heartbeat bound (wall clock).
    Heartbeat {
        gap_s: f64,
        limit_s: f64,
    },
    /// A reading after a write did not advance the back end's time: no fresh process data.
    Stale {
        time_s: f64,
        previous_s: f64,
    },
    /// The back end failed (a drive fault, lost process data, a plant failure).
    Backend {
        message: String,
    },
}

/// One trip: when, why, and what the ramp-down did.
#[derive(Clone, Debug, PartialEq)]
pub struct Trip {
    pub time_s: f64,
    pub reason: TripReason,
    /// The commands written during the ramp-down, with the time of each.
    pub ramp: Vec<(f64, Command)>,
}

/// A clock for the deadline; replaced by a fake in tests.
pub trait Clock: Send {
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

/// A [`Backend`] behind the safety checks.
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
    latched: bool,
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
            latched: false,
            trips: Vec::new(),
        }
    }

    pub fn with_clock(mut self, clock: Box<dyn Clock>) -> Self {
        self.clock = clock;
        self
    }

    pub fn inner(&mut self) -> &mut B {
        &mut self.inner
    }

    pub fn inner_ref(&self) -> &B {
        &self.inner
    }

    pub fn is_latched(&self) -> bool {
        self.latched
    }

    /// Clears a latched fault: the back end must be configured and activated again.
    pub fn reset(&mut self) {
        self.latched = false;
    }

    fn latched_error(&self) -> BackendError {
        let why = self.trips.last().map_or("?".to_string(), |t| {
            format!("{:?} at t = {:.4} s", t.reason, t.time_s)
        });
        BackendError::Failed {
            backend: self.name.clone(),
            message: format!("tripped ({why}); latched until reset"),
            time_s: self.last_state.map_or(0.0, |s| s.time_s),
        }
    }

    /// Ramps the last good command to zero, quick-stops and disables, latches.
    fn trip(&mut self, reason: TripReason) -> BackendError {
        let time_s = self.last_state.map_or(0.0, |s| s.time_s);
        let mut ramp = Vec::new();
        if self.inner.lifecycle() == Lifecycle::Active {
            let steps = (self.limits.ramp_down_s / self.inner.period_s())
                .ceil()
                .max(1.0) as usize;
            for k in 1..=steps {
                let scale = 1.0 - k as f64 / steps as f64;
                let cmd = Command {
                    feedback_n: self.last_good.feedback_n * scale,
                    feedforward_n: self.last_good.feedforward_n * scale,
                };
                let t = self.inner.read().map_or(time_s, |s| s.time_s);
                if self.inner.write(&cmd).is_err() {
                    break;
                }
                ramp.push((t, cmd));
            }
            let _ = self.inner.deactivate();
        }
        self.latched = true;
        self.trips.push(Trip {
            time_s,
            reason,
            ramp,
        });
        self.latched_error()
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
        self.inner.lifecycle()
    }

    fn configure(&mut self) -> Result<(), BackendError> {
        if self.latched {
            return Err(self.latched_error());
        }
        self.inner.configure()
    }

    fn activate(&mut self) -> Result<(), BackendError> {
        if self.latched {
            return Err(self.latched_error());
        }
        self.last_good = Command::default();
        // The heartbeat and freshness count from the first reading after activation.
        self.read_at_s = None;
        self.written = false;
        self.inner.activate()
    }

    fn deactivate(&mut self) -> Result<(), BackendError> {
        self.inner.deactivate()
    }

    fn read(&mut self) -> Result<BackendState, BackendError> {
        if self.latched {
            return Err(self.latched_error());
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
        if self.latched {
            return Err(self.latched_error());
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
