//! Identification from time series: regressor least squares over the base parameters.
//!
//! A record (slider encoder positions and measured motor currents, any trajectory) gives at each
//! instant the six motor forces tau = K_f I and, through forward kinematics and the filtered rates,
//! the regressor Y of the model's virtual-work inverse dynamics plus the sliders' loads, so that
//! tau = Y theta ([`params`] lists theta, [`regressor`] builds Y). The route:
//! 1. reads and checks the record ([`TimeSeries`]: columns by name, numbers, even interval; then the
//!    units against the machine: positions within the rails' stroke, currents within the drive's);
//! 2. aligns the forces, held over each servo period, with the kinematic estimates and filters
//!    ([`pipeline`]);
//! 3. chooses the identifiable base parameters and solves by weighted least squares with
//!    uncertainties corrected for correlated residuals ([`solve`]);
//! 4. reports ([`TimeSeriesFit::report_markdown`]) and writes a rig file with the identified values
//!    ([`TimeSeriesFit::rig_toml`]).
//!
//! What it cannot see: the motor force constants K_f are taken from the known rig (a mass and a
//! force constant trade off: scaling every parameter and every K_f alike leaves the fit unchanged);
//! the command chain's gain and offset (the route reads the measured current, downstream of them; a
//! current-measurement offset would look like the cable force f0); the cable drag apart from the
//! bearing's Coulomb level (the same smoothed sign); the Stribeck hump (taken from the known rig).

pub mod error;
pub mod filter;
mod fit;
pub mod params;
pub mod pipeline;
mod record;
pub mod regressor;
mod report;
mod rig_file;
pub mod solve;

pub use error::{IdentifyError, KnownRigError};
pub use fit::{BaseCombination, Estimate, ExcitationReport, Status, TimeSeriesFit};
pub use params::{Kind, Parameter, parameter_list, parameter_values};
pub use pipeline::Samples;
pub use record::TimeSeries;

use sim_model::{Motion, Platform};
use sim_plant::MachineAsBuilt;

use pipeline::{problem, samples_of_record, signals};
use regressor::Regressor;

/// When a slider's load (friction, cable, cogging) acts: continuously, as on the real rig, or
/// evaluated at the start of each servo period and held over it, as the simulator does
/// (sim_plant::Rig::step). Held, the mean of the two periods beside a sample sees the loads at the
/// sample before and at it, half a period earlier than continuous: a viscous force seen half a
/// period late is -b dt / 2 of apparent mass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LoadTiming {
    /// The loads act continuously, as on the real rig (the default).
    #[default]
    Continuous,
    /// The loads are evaluated at the start of each servo period and held over it, as the
    /// simulator does.
    HeldOverPeriod,
}

/// How the route filters, chooses and solves.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Cutoff of the zero-phase Butterworth the positions pass before they are differentiated (Hz).
    pub derivative_cutoff_hz: f64,
    /// Cutoff of the zero-phase Butterworth applied alike to every regressor column and to the
    /// forces before decimation (Hz).
    pub cutoff_hz: f64,
    /// A parameter whose force, outside the span of the ones before it, is below this fraction of
    /// the largest parameter's force is not identifiable (see `solve`).
    pub rank_tolerance: f64,
    /// How a record's forces see the sliders' loads; exact samples ([`identify_samples`]) see
    /// them at their instants.
    pub load_timing: LoadTiming,
    /// A slider slower than this (m/s) for `rest_duration_s` is at rest: its rows are left out (its
    /// friction at rest is not a function of its velocity).
    pub rest_speed_m_per_s: f64,
    /// How long a slider must stay below `rest_speed_m_per_s` to count as at rest (s).
    pub rest_duration_s: f64,
    /// Passes of weighted least squares after the ordinary one.
    pub reweightings: usize,
    /// Refuse a record that cannot identify every parameter (but the three structural ones); false
    /// holds those at their known values and reports them.
    pub require_all: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            derivative_cutoff_hz: 250.0,
            cutoff_hz: 20.0,
            rank_tolerance: 1e-4,
            load_timing: LoadTiming::Continuous,
            rest_speed_m_per_s: 1e-3,
            rest_duration_s: 0.05,
            reweightings: 2,
            require_all: true,
        }
    }
}

/// Decimated rows needed per parameter: ten times as many equations as unknowns, twice over for
/// the six sliders' correlated rows.
pub const ROWS_PER_PARAMETER: usize = 20;

impl Options {
    fn check(&self) -> Result<(), IdentifyError> {
        let bad = |option: &str, problem: String| IdentifyError::Options {
            option: option.into(),
            problem,
        };
        for (name, v) in [
            ("derivative_cutoff_hz", self.derivative_cutoff_hz),
            ("cutoff_hz", self.cutoff_hz),
            ("rest_speed_m_per_s", self.rest_speed_m_per_s),
            ("rest_duration_s", self.rest_duration_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, format!("expected a positive number, found {v}")));
            }
        }
        if !(self.rank_tolerance > 0.0 && self.rank_tolerance < 1.0) {
            return Err(bad(
                "rank_tolerance",
                format!(
                    "expected a fraction between 0 and 1, found {}",
                    self.rank_tolerance
                ),
            ));
        }
        if self.cutoff_hz >= self.derivative_cutoff_hz {
            return Err(bad(
                "cutoff_hz",
                format!(
                    "expected below the derivative filter's {} Hz, found {}",
                    self.derivative_cutoff_hz, self.cutoff_hz
                ),
            ));
        }
        Ok(())
    }
}

fn rig_error(known: &MachineAsBuilt, e: impl Into<KnownRigError>) -> IdentifyError {
    IdentifyError::Rig {
        rig: known.source.clone(),
        source: e.into(),
    }
}

/// The force constant of each motor (N/A): the known rig's, else the drawing's.
pub fn force_constants(drawing: &Platform, known: &MachineAsBuilt) -> [f64; 6] {
    std::array::from_fn(|i| {
        known.sliders[i]
            .force_constant_n_per_a
            .unwrap_or(drawing.actuation().force_constant_n_per_a)
    })
}

/// Identifies the machine as built from a record: `drawing` is the platform it was built to,
/// `known` what is known of it (its geometry, force constants, friction smoothing, cogging pitch
/// and harmonics; its other values are the starting point the result is compared with and the
/// values held for what the record cannot identify).
pub fn identify(
    record: &TimeSeries,
    drawing: &Platform,
    known: &MachineAsBuilt,
    opts: &Options,
) -> Result<TimeSeriesFit, IdentifyError> {
    opts.check()?;
    let reg = Regressor::new(drawing, known).map_err(|e| rig_error(known, e))?;
    fit::check_units(record, &reg.platform, drawing)?;
    let params = parameter_list(known);
    fit::check_length(record, params.len(), opts)?;
    let samples = samples_of_record(record, &force_constants(drawing, known), opts);
    fit_samples(&samples, drawing, known, &reg, &params, opts, true)
}

/// Identifies from samples whose rates and accelerations are known exactly (a model's own
/// motion): no filter, no trimming. The route's core, for checks and for designing motions.
pub fn identify_samples(
    samples: &Samples,
    drawing: &Platform,
    known: &MachineAsBuilt,
    opts: &Options,
) -> Result<TimeSeriesFit, IdentifyError> {
    opts.check()?;
    let reg = Regressor::new(drawing, known).map_err(|e| rig_error(known, e))?;
    let params = parameter_list(known);
    fit_samples(samples, drawing, known, &reg, &params, opts, false)
}

fn fit_samples(
    samples: &Samples,
    drawing: &Platform,
    known: &MachineAsBuilt,
    reg: &Regressor,
    params: &[Parameter],
    opts: &Options,
    filter: bool,
) -> Result<TimeSeriesFit, IdentifyError> {
    let excess = params::stribeck_excess(known);
    let timing = filter.then_some(opts.load_timing);
    let sig = signals(reg, params, samples, timing, &excess).map_err(|(k, e)| {
        IdentifyError::Kinematics {
            file: samples.source.clone(),
            line: samples.line.get(k).copied().unwrap_or(0),
            source: e,
        }
    })?;
    let pb = problem(params, samples, &sig, opts, filter);
    let needed = ROWS_PER_PARAMETER * params.len();
    if pb.y.len() < needed {
        let per_instant = 6.0;
        return Err(IdentifyError::TooShort {
            file: samples.source.clone(),
            usable: pb.y.len(),
            usable_s: pb.y.len() as f64 / per_instant / pb.rate_hz,
            parameters: params.len(),
            needed,
            needed_s: needed as f64 / per_instant / pb.rate_hz,
            rate_hz: pb.rate_hz,
            cutoff_hz: opts.cutoff_hz,
        });
    }
    let known_values = parameter_values(params, drawing, known).map_err(|e| rig_error(known, e))?;
    let sol = solve::solve(
        &pb,
        params,
        &known_values,
        opts.rank_tolerance,
        opts.reweightings,
    );
    let fit = TimeSeriesFit::new(
        samples,
        &pb,
        params,
        &known_values,
        sol,
        drawing,
        known,
        opts,
    );
    if opts.require_all {
        fit.check_identifiable()?;
    }
    Ok(fit)
}

/// How well a planned motion would identify the machine: its regressor along the motion, sampled
/// exactly at `rate_hz` over `duration_s`, with the known machine's own forces.
pub fn analyse_motion(
    motion: &Motion,
    duration_s: f64,
    rate_hz: f64,
    drawing: &Platform,
    known: &MachineAsBuilt,
    opts: &Options,
) -> Result<ExcitationReport, IdentifyError> {
    let reg = Regressor::new(drawing, known).map_err(|e| rig_error(known, e))?;
    let params = parameter_list(known);
    let samples = Samples::along(motion, duration_s, rate_hz, &reg.platform)
        .map_err(|e| rig_error(known, e))?;
    // The forces are left at zero: only the regressor is judged, with every slider weighted alike.
    let opts = Options {
        require_all: false,
        reweightings: 0,
        ..opts.clone()
    };
    let fit = fit_samples(&samples, drawing, known, &reg, &params, &opts, false)?;
    Ok(fit.excitation_report())
}
