//! The physical drive adapter and the safety supervisor.
//!
//! Owns the CiA 402 drive profile as pure logic ([`cia402`]), the per-mille and count scaling
//! ([`scaling`]), the cyclic process data and its transport interface ([`process`]), the adapter
//! that puts six drives behind the controller API's `Backend` ([`adapter`]), the supervisor that
//! wraps every back end ([`supervisor`]), and six emulated drives for tests without hardware
//! ([`emulated`]). It knows the controller API and the model; not rapier, rhai or the command line.
//! The EtherCAT transport (ethercrab) is its own crate, `sim-ethercat`, a [`ProcessImage`] for the rig.

pub mod adapter;
pub mod cia402;
pub mod cycle;
pub mod emulated;
pub mod process;
pub mod scaling;
pub mod supervisor;

pub use adapter::{AdapterConfig, DriveBackend};
pub use emulated::{EmulatedDrive, EmulatedPlant, EmulatedSegment, PlantError, plant_period};
pub use process::{ProcessImage, RxPdo, TransportError, TxPdo};
pub use scaling::Scaling;
pub use supervisor::{Clock, Limits, Supervisor, Trip, TripReason};
