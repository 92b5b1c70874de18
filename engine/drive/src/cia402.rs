//! The CiA 402 drive profile as pure logic: the statusword's drive states, the controlword commands
//! that walk a drive to "operation enabled" and back, the torque modes, and the objects used. No I/O:
//! a transport (EtherCAT PDOs, or the emulated drives) carries the words.

/// Object dictionary entries the adapter uses (index, sub-index 0).
pub mod object {
    /// Controlword: the commands of the state machine ([`super::controlword`]).
    pub const CONTROLWORD: u16 = 0x6040;
    /// Statusword: the drive state ([`super::DriveState::from_statusword`]).
    pub const STATUSWORD: u16 = 0x6041;
    /// Modes of operation: the mode the master asks for ([`super::TorqueMode::code`]).
    pub const MODES_OF_OPERATION: u16 = 0x6060;
    /// Modes of operation display: the mode the drive runs.
    pub const MODES_OF_OPERATION_DISPLAY: u16 = 0x6061;
    /// Position actual value (encoder counts).
    pub const POSITION_ACTUAL: u16 = 0x6064;
    /// Velocity actual value, in the drive's velocity unit ([`crate::Scaling::m_per_s_per_unit`]).
    pub const VELOCITY_ACTUAL: u16 = 0x606C;
    /// Target torque, per mille of the rated torque (here: of the rated current, linear motor).
    pub const TARGET_TORQUE: u16 = 0x6071;
    /// Motor rated current (mA).
    pub const MOTOR_RATED_CURRENT: u16 = 0x6075;
    /// Torque actual value, per mille of the rated torque (here: of the rated current).
    pub const TORQUE_ACTUAL: u16 = 0x6077;
    /// Torque offset: the feedforward, per mille, added to the target torque.
    pub const TORQUE_OFFSET: u16 = 0x60B2;
    /// Error code: the code of the drive's fault, which the adapter names with it.
    pub const ERROR_CODE: u16 = 0x603F;
    /// Supported drive modes: one bit per mode ([`super::TorqueMode::choose`]).
    pub const SUPPORTED_DRIVE_MODES: u16 = 0x6502;
    /// RxPDO and TxPDO assignment of the sync managers.
    pub const SM2_PDO_ASSIGN: u16 = 0x1C12;
    /// TxPDO assignment of sync manager 3 (the drive's inputs to the master).
    pub const SM3_PDO_ASSIGN: u16 = 0x1C13;
}

/// The drive states of the CiA 402 state machine, decoded from the statusword.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveState {
    /// "Not ready to switch on": the drive is initialising.
    NotReadyToSwitchOn,
    /// "Switch on disabled": the state after initialisation or a fault reset; no torque.
    SwitchOnDisabled,
    /// "Ready to switch on": after shutdown; no torque.
    ReadyToSwitchOn,
    /// "Switched on": the power stage ready; no torque.
    SwitchedOn,
    /// "Operation enabled": the drive follows its torque command.
    OperationEnabled,
    /// "Quick stop active": the drive is stopping by its quick-stop function.
    QuickStopActive,
    /// "Fault reaction active": a fault was detected and the drive is reacting to it.
    FaultReactionActive,
    /// "Fault": the drive stopped on a fault (its code in 0x603F) until a fault reset.
    Fault,
    /// A bit pattern the profile does not define.
    Unknown(u16),
}

impl DriveState {
    /// Decodes bits 0-3, 5 and 6 of the statusword (CiA 402 table 30).
    pub fn from_statusword(sw: u16) -> DriveState {
        match (sw & 0x004F, sw & 0x006F) {
            (0x0000, _) => DriveState::NotReadyToSwitchOn,
            (0x0040, _) => DriveState::SwitchOnDisabled,
            (_, 0x0021) => DriveState::ReadyToSwitchOn,
            (_, 0x0023) => DriveState::SwitchedOn,
            (_, 0x0027) => DriveState::OperationEnabled,
            (_, 0x0007) => DriveState::QuickStopActive,
            (0x000F, _) => DriveState::FaultReactionActive,
            (0x0008, _) => DriveState::Fault,
            _ => DriveState::Unknown(sw),
        }
    }

    /// The statusword bits of this state (bit 4 "voltage enabled" and bit 5 as the profile's table).
    pub fn statusword(self) -> u16 {
        match self {
            DriveState::NotReadyToSwitchOn => 0x0000,
            DriveState::SwitchOnDisabled => 0x0040,
            DriveState::ReadyToSwitchOn => 0x0021,
            DriveState::SwitchedOn => 0x0023,
            DriveState::OperationEnabled => 0x0027,
            DriveState::QuickStopActive => 0x0007,
            DriveState::FaultReactionActive => 0x000F,
            DriveState::Fault => 0x0008,
            DriveState::Unknown(sw) => sw,
        }
    }
}

/// Controlword commands (CiA 402 table 28). Fault reset acts on the rising edge of bit 7.
pub mod controlword {
    /// Disable voltage: to "switch on disabled", the power stage off.
    pub const DISABLE_VOLTAGE: u16 = 0x0000;
    /// Quick stop: from "operation enabled" to "quick stop active"; from the states before it, to
    /// "switch on disabled".
    pub const QUICK_STOP: u16 = 0x0002;
    /// Shutdown: to "ready to switch on".
    pub const SHUTDOWN: u16 = 0x0006;
    /// Switch on: from "ready to switch on" to "switched on".
    pub const SWITCH_ON: u16 = 0x0007;
    /// Enable operation: from "switched on" to "operation enabled", and kept there.
    pub const ENABLE_OPERATION: u16 = 0x000F;
    /// Fault reset (bit 7): from "fault" to "switch on disabled", on its rising edge.
    pub const FAULT_RESET: u16 = 0x0080;
}

/// Where the adapter wants a drive to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Goal {
    /// "Operation enabled", following the torque command.
    Enabled,
    /// Voltage off ("switch on disabled").
    Disabled,
    /// "Quick stop active" from "operation enabled"; voltage off from any other state.
    QuickStop,
}

/// The controlword that moves a drive in `state` one transition towards `goal`. A drive in fault
/// gets a fault reset only when `reset_fault` is set (the rising edge is the caller's: alternate
/// with 0 between attempts); otherwise it is left in fault.
pub fn next_controlword(state: DriveState, goal: Goal, reset_fault: bool) -> u16 {
    use controlword::*;
    match (goal, state) {
        (_, DriveState::Fault) if reset_fault => FAULT_RESET,
        (Goal::QuickStop, DriveState::OperationEnabled | DriveState::QuickStopActive) => QUICK_STOP,
        (Goal::Enabled, DriveState::SwitchOnDisabled | DriveState::NotReadyToSwitchOn) => SHUTDOWN,
        (Goal::Enabled, DriveState::ReadyToSwitchOn) => SWITCH_ON,
        (Goal::Enabled, DriveState::SwitchedOn | DriveState::OperationEnabled) => ENABLE_OPERATION,
        // In fault (without a reset), going to disabled, quick stop from any other state, out of
        // quick stop towards enabled, and any state the drive does not name: voltage off.
        (_, DriveState::Fault | DriveState::FaultReactionActive)
        | (Goal::Disabled | Goal::QuickStop, _)
        | (Goal::Enabled, DriveState::QuickStopActive | DriveState::Unknown(_)) => DISABLE_VOLTAGE,
    }
}

/// Modes of operation (0x6060) the adapter uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueMode {
    /// Cyclic synchronous torque: the target torque is taken every cycle (mode 10).
    CyclicSyncTorque,
    /// Profile torque (mode 4), for drives without CST.
    ProfileTorque,
}

impl TorqueMode {
    /// The mode's number in 0x6060 and 0x6061: 10 for cyclic synchronous torque, 4 for profile
    /// torque.
    pub fn code(self) -> i8 {
        match self {
            TorqueMode::CyclicSyncTorque => 10,
            TorqueMode::ProfileTorque => 4,
        }
    }

    /// CST if the drive reports it in 0x6502 (bit 9), else profile torque (bit 3; bit 2 is
    /// profile velocity, CiA 402 object 0x6502), else none.
    pub fn choose(supported_modes: u32) -> Option<TorqueMode> {
        if supported_modes & (1 << 9) != 0 {
            Some(TorqueMode::CyclicSyncTorque)
        } else if supported_modes & (1 << 3) != 0 {
            Some(TorqueMode::ProfileTorque)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_state_round_trips_and_other_bits_do_not_matter() {
        let states = [
            DriveState::NotReadyToSwitchOn,
            DriveState::SwitchOnDisabled,
            DriveState::ReadyToSwitchOn,
            DriveState::SwitchedOn,
            DriveState::OperationEnabled,
            DriveState::QuickStopActive,
            DriveState::FaultReactionActive,
            DriveState::Fault,
        ];
        for s in states {
            assert_eq!(DriveState::from_statusword(s.statusword()), s);
            // Bits 4 (voltage enabled), 7 (warning), 9 (remote), 10 (target reached) are not state.
            assert_eq!(
                DriveState::from_statusword(s.statusword() | 0x0690),
                s,
                "{s:?}"
            );
        }
        assert!(matches!(
            DriveState::from_statusword(0x0001),
            DriveState::Unknown(1)
        ));
    }

    #[test]
    fn modes_prefer_cyclic_synchronous_torque() {
        assert_eq!(
            TorqueMode::choose((1 << 9) | (1 << 3)),
            Some(TorqueMode::CyclicSyncTorque)
        );
        assert_eq!(TorqueMode::choose(1 << 3), Some(TorqueMode::ProfileTorque));
        // Bit 2 is profile velocity: no torque mode.
        assert_eq!(TorqueMode::choose(1 << 2), None);
        assert_eq!(TorqueMode::choose(1 << 8), None);
    }
}
