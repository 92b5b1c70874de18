//! The cyclic process data of six CiA 402 drives in cyclic synchronous torque mode, and the
//! transport that exchanges it once per servo period (EtherCAT on a rig, the emulated segment in
//! tests). The PDO mapping the adapter expects, for SM2 (0x1C12, outputs) and SM3 (0x1C13, inputs):
//! RxPDO 0x1600 = 0x6040 controlword, 0x6060 mode, 0x6071 target torque, 0x60B2 torque offset;
//! TxPDO 0x1A00 = 0x6041 statusword, 0x6061 mode display, 0x6064 position, 0x606C velocity,
//! 0x6077 torque actual, 0x603F error code.

/// Outputs to one drive, one cycle.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RxPdo {
    /// 0x6040, the controlword ([`crate::cia402::controlword`]).
    pub controlword: u16,
    /// 0x6060, modes of operation ([`crate::cia402::TorqueMode::code`]; 0 before one is chosen).
    pub mode: i8,
    /// 0x6071, per mille of rated current: the feedback part of the command.
    pub target_torque_pm: i16,
    /// 0x60B2, per mille: the feedforward part.
    pub torque_offset_pm: i16,
}

/// Inputs from one drive, one cycle.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TxPdo {
    /// 0x6041, the statusword ([`crate::cia402::DriveState::from_statusword`]).
    pub statusword: u16,
    /// 0x6061, modes of operation display: the mode the drive runs.
    pub mode_display: i8,
    /// 0x6064, position actual value (encoder counts, [`crate::Scaling::m_per_count`]).
    pub position_counts: i32,
    /// 0x606C, velocity actual value in the drive's unit ([`crate::Scaling::m_per_s_per_unit`]).
    pub velocity_units: i32,
    /// 0x6077, torque actual value, per mille of rated current.
    pub torque_actual_pm: i16,
    /// 0x603F, the error code of the drive's fault (0 when none).
    pub error_code: u16,
}

/// A cyclic exchange that did not complete.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum TransportError {
    /// The frame did not come back (a working counter of 0).
    #[error("no process data for {missed} cycles (working counter 0)")]
    NoFrame {
        /// Cycles in a row without process data, this one included.
        missed: u32,
    },
    /// The frame came back, but not every drive read and wrote its part: the data are not fresh.
    #[error("no process data for {missed} cycles (working counter {found}, expected {expected})")]
    WorkingCounter {
        /// The working counter every drive reading and writing gives (3 per drive).
        expected: u16,
        /// The working counter that came back.
        found: u16,
        /// Cycles in a row without fresh process data, this one included.
        missed: u32,
    },
    /// The segment failed otherwise: shut down, a bus error, a drive out of OP, outputs or inputs
    /// that do not pack or decode.
    #[error("segment: {message}")]
    Segment {
        /// What failed, in words.
        message: String,
    },
    /// The plant behind emulated drives failed (its error is the source).
    #[error("segment: {0}")]
    Plant(#[source] crate::emulated::PlantError),
}

/// One exchange of outputs and inputs per servo period.
pub trait ProcessImage {
    /// Number of drives on the segment.
    fn slaves(&self) -> usize;
    /// Sends the outputs and returns the inputs of the same cycle; the period passes.
    fn exchange(&mut self, rx: &[RxPdo; 6]) -> Result<[TxPdo; 6], TransportError>;
    /// The inputs the last exchange brought back, without a cycle (at configuration): on an
    /// EtherCAT segment those of the bring-up's last frame. An error when they cannot be read (a
    /// segment that is not up, inputs that do not decode), never a default image.
    fn read_only(&mut self) -> Result<[TxPdo; 6], TransportError>;
    /// The drives' process-data watchdog in cycles: without process data for that long they fault
    /// and stop their output stage. `None` when it is off; the adapter refuses to configure then.
    fn watchdog_cycles(&self) -> Option<u32>;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulated::PlantError;
    use std::error::Error as _;

    /// The plant's error behind emulated drives is the transport error's source.
    #[test]
    fn a_plant_error_is_the_transport_errors_source() {
        let io = std::io::Error::other("the plant stopped");
        let plant = PlantError::new(io);
        let t = TransportError::Plant(plant.clone());
        assert_eq!(t.to_string(), "segment: the plant stopped");
        assert_eq!(
            t.source().and_then(|s| s.downcast_ref::<PlantError>()),
            Some(&plant)
        );
    }
}
