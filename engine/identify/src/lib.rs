//! Identification of the machine as built: its parameters from what was measured on it.
//!
//! Two routes, both ending in a rig file with the identified values and their standard uncertainties:
//! - from time series (`timeseries`): slider positions and motor currents along any trajectory. The
//!   virtual-work inverse dynamics is linear in the bodies' standard parameters, and so are friction,
//!   cable forces and cogging: tau = Y(q, q_dot, q_ddot) theta, reduced to its identifiable base
//!   parameters and solved by weighted least squares;
//! - from summary tables (`tables`): peak and RMS following errors per slider and amplitude, as the
//!   paper publishes them, fitted through simulation of the rig on the reduced plant.
//!
//! It knows the model, the plant and the lab's runs; it knows nothing of the command line.

pub mod lm;
pub mod tables;
pub mod timeseries;
