//! The CiA 402 drive profile: statusword (0x6041) decoding into the power state machine, the
//! controlword (0x6040) commands that move it, the modes of operation (0x6060/0x6061) and the
//! supported-drive-modes bit field (0x6502).
//!
//! States and transitions follow CiA 402-2 §7.3 (figure "state machine"): Not ready to switch on →
//! Switch on disabled →(shutdown)→ Ready to switch on →(switch on)→ Switched on →(enable
//! operation)→ Operation enabled; any state → Fault reaction active → Fault →(fault reset, a rising
//! edge of controlword bit 7)→ Switch on disabled.

/// The CiA 402 power states decoded from the statusword.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cia402State {
    /// Not ready to switch on (xxxx xxxx x0xx 0000).
    NotReadyToSwitchOn,
    /// Switch on disabled (x1xx 0000).
    SwitchOnDisabled,
    /// Ready to switch on (x01x 0001).
    ReadyToSwitchOn,
    /// Switched on (x01x 0011).
    SwitchedOn,
    /// Operation enabled (x01x 0111).
    OperationEnabled,
    /// Quick stop active (x00x 0111).
    QuickStopActive,
    /// Fault reaction active (x0xx 1111).
    FaultReactionActive,
    /// Fault (x0xx 1000).
    Fault,
    /// A bit pattern CiA 402 does not define.
    Unknown,
}

impl Cia402State {
    /// Decodes a statusword.
    pub fn from_statusword(sw: u16) -> Self {
        match (sw & 0x4F, sw & 0x6F) {
            (0x00, _) => Cia402State::NotReadyToSwitchOn,
            (0x40, _) => Cia402State::SwitchOnDisabled,
            (0x0F, _) => Cia402State::FaultReactionActive,
            (0x08, _) => Cia402State::Fault,
            (_, 0x21) => Cia402State::ReadyToSwitchOn,
            (_, 0x23) => Cia402State::SwitchedOn,
            (_, 0x27) => Cia402State::OperationEnabled,
            (_, 0x07) => Cia402State::QuickStopActive,
            _ => Cia402State::Unknown,
        }
    }

    /// The snake_case name used in logs and by the interop peer.
    pub fn name(self) -> &'static str {
        match self {
            Cia402State::NotReadyToSwitchOn => "not_ready_to_switch_on",
            Cia402State::SwitchOnDisabled => "switch_on_disabled",
            Cia402State::ReadyToSwitchOn => "ready_to_switch_on",
            Cia402State::SwitchedOn => "switched_on",
            Cia402State::OperationEnabled => "operation_enabled",
            Cia402State::QuickStopActive => "quick_stop_active",
            Cia402State::FaultReactionActive => "fault_reaction_active",
            Cia402State::Fault => "fault",
            Cia402State::Unknown => "unknown",
        }
    }
}

/// Statusword bits beyond the state (CiA 402 §7.3.3).
pub mod statusword {
    /// Bit 4: voltage enabled.
    pub const VOLTAGE_ENABLED: u16 = 1 << 4;
    /// Bit 7: warning.
    pub const WARNING: u16 = 1 << 7;
    /// Bit 9: remote (the drive accepts the controlword).
    pub const REMOTE: u16 = 1 << 9;
    /// Bit 10: target reached.
    pub const TARGET_REACHED: u16 = 1 << 10;
    /// Bit 11: internal limit active.
    pub const INTERNAL_LIMIT: u16 = 1 << 11;
}

/// Controlword commands (CiA 402 §7.3.2, table "device control commands").
pub mod controlword {
    /// Shutdown: → Ready to switch on (0x0006).
    pub const SHUTDOWN: u16 = 0x0006;
    /// Switch on: → Switched on (0x0007).
    pub const SWITCH_ON: u16 = 0x0007;
    /// Disable voltage: → Switch on disabled (0x0000).
    pub const DISABLE_VOLTAGE: u16 = 0x0000;
    /// Quick stop: → Quick stop active (0x0002).
    pub const QUICK_STOP: u16 = 0x0002;
    /// Disable operation: Operation enabled → Switched on (0x0007).
    pub const DISABLE_OPERATION: u16 = 0x0007;
    /// Enable operation: → Operation enabled (0x000F).
    pub const ENABLE_OPERATION: u16 = 0x000F;
    /// Fault reset: Fault → Switch on disabled on the rising edge of bit 7 (0x0080).
    pub const FAULT_RESET: u16 = 0x0080;
}

/// Where the caller wants a drive's power state to go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PowerTarget {
    /// Operation enabled (resetting a fault on the way).
    Enabled,
    /// Switch on disabled (no torque). A drive in Fault stays there: only `Enabled` resets faults.
    Disabled,
}

/// The controlword that moves a drive from `state` one step towards `target`. `previous` is the
/// controlword sent last: a fault reset needs a rising edge of bit 7, so from Fault the answer
/// alternates 0x0080 and 0x0000.
pub fn next_controlword(state: Cia402State, target: PowerTarget, previous: u16) -> u16 {
    use Cia402State as S;
    use controlword as cw;
    match (target, state) {
        (_, S::Fault) => {
            if target == PowerTarget::Enabled && previous & cw::FAULT_RESET == 0 {
                cw::FAULT_RESET
            } else {
                cw::DISABLE_VOLTAGE
            }
        }
        (_, S::FaultReactionActive | S::NotReadyToSwitchOn | S::Unknown) => cw::DISABLE_VOLTAGE,
        (PowerTarget::Disabled, _) => cw::DISABLE_VOLTAGE,
        (PowerTarget::Enabled, S::SwitchOnDisabled) => cw::SHUTDOWN,
        (PowerTarget::Enabled, S::ReadyToSwitchOn) => cw::SWITCH_ON,
        (PowerTarget::Enabled, S::SwitchedOn | S::OperationEnabled) => cw::ENABLE_OPERATION,
        (PowerTarget::Enabled, S::QuickStopActive) => cw::DISABLE_VOLTAGE,
    }
}

/// Modes of operation (0x6060 / 0x6061) used here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OperationMode {
    /// Profile position (1).
    ProfilePosition,
    /// Profile velocity (3).
    ProfileVelocity,
    /// Profile torque (4).
    ProfileTorque,
    /// Cyclic synchronous position (8).
    CyclicSyncPosition,
}

impl OperationMode {
    /// The 0x6060 value.
    pub fn code(self) -> i8 {
        match self {
            OperationMode::ProfilePosition => 1,
            OperationMode::ProfileVelocity => 3,
            OperationMode::ProfileTorque => 4,
            OperationMode::CyclicSyncPosition => 8,
        }
    }

    /// The 0x6502 bit that says the drive supports this mode (pp 0, pv 2, tq 3, csp 7).
    pub fn supported_bit(self) -> u32 {
        match self {
            OperationMode::ProfilePosition => 1 << 0,
            OperationMode::ProfileVelocity => 1 << 2,
            OperationMode::ProfileTorque => 1 << 3,
            OperationMode::CyclicSyncPosition => 1 << 7,
        }
    }

    /// True when the 0x6502 value `supported` includes this mode.
    pub fn is_supported_by(self, supported: u32) -> bool {
        supported & self.supported_bit() != 0
    }
}

/// A human name of a 0x6061 mode display value.
pub fn mode_name(code: i8) -> &'static str {
    match code {
        0 => "no mode",
        1 => "profile position",
        2 => "velocity",
        3 => "profile velocity",
        4 => "profile torque",
        6 => "homing",
        7 => "interpolated position",
        8 => "cyclic synchronous position",
        9 => "cyclic synchronous velocity",
        10 => "cyclic synchronous torque",
        c if c < 0 => "manufacturer-specific",
        _ => "reserved",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Cia402State as S;

    #[test]
    fn statusword_decoding_table() {
        assert_eq!(S::from_statusword(0x0000), S::NotReadyToSwitchOn);
        assert_eq!(S::from_statusword(0x0250), S::SwitchOnDisabled);
        assert_eq!(S::from_statusword(0x0231), S::ReadyToSwitchOn);
        assert_eq!(S::from_statusword(0x0233), S::SwitchedOn);
        assert_eq!(S::from_statusword(0x0237), S::OperationEnabled);
        assert_eq!(S::from_statusword(0x0637), S::OperationEnabled);
        assert_eq!(S::from_statusword(0x0217), S::QuickStopActive);
        assert_eq!(S::from_statusword(0x021F), S::FaultReactionActive);
        assert_eq!(S::from_statusword(0x0218), S::Fault);
        assert_eq!(S::from_statusword(0x0001), S::Unknown);
    }

    /// A model drive following the CiA 402 transition table, to check that `next_controlword`
    /// reaches Operation enabled from every state and Switch on disabled when asked.
    fn drive_step(state: S, cw: u16, prev_cw: u16) -> S {
        let fault_reset = cw & 0x80 != 0 && prev_cw & 0x80 == 0;
        match state {
            S::Fault if fault_reset => S::SwitchOnDisabled,
            S::Fault | S::FaultReactionActive => S::Fault,
            _ if cw & 0x02 == 0 => S::SwitchOnDisabled,
            _ if cw & 0x04 == 0 => match state {
                S::OperationEnabled => S::QuickStopActive,
                S::QuickStopActive => S::QuickStopActive,
                _ => S::SwitchOnDisabled,
            },
            S::SwitchOnDisabled if cw & 0x8F == 0x06 => S::ReadyToSwitchOn,
            S::ReadyToSwitchOn if cw & 0x8F == 0x07 => S::SwitchedOn,
            S::SwitchedOn if cw & 0x8F == 0x0F => S::OperationEnabled,
            S::OperationEnabled if cw & 0x8F == 0x07 => S::SwitchedOn,
            S::SwitchedOn | S::OperationEnabled if cw & 0x8F == 0x06 => S::ReadyToSwitchOn,
            s => s,
        }
    }

    #[test]
    fn controlword_policy_reaches_targets() {
        let all = [
            S::SwitchOnDisabled,
            S::ReadyToSwitchOn,
            S::SwitchedOn,
            S::OperationEnabled,
            S::QuickStopActive,
            S::Fault,
        ];
        for start in all {
            for (target, goal) in [
                (PowerTarget::Enabled, S::OperationEnabled),
                (PowerTarget::Disabled, S::SwitchOnDisabled),
            ] {
                let (mut s, mut prev) = (start, 0u16);
                for _ in 0..8 {
                    let cw = next_controlword(s, target, prev);
                    s = drive_step(s, cw, prev);
                    prev = cw;
                }
                // Disabling never clears a fault: only the Enabled target resets one.
                let goal = if start == S::Fault && target == PowerTarget::Disabled {
                    S::Fault
                } else {
                    goal
                };
                assert_eq!(s, goal, "from {start:?} to {target:?}");
            }
        }
    }

    #[test]
    fn modes_and_supported_bits() {
        assert_eq!(OperationMode::ProfileVelocity.code(), 3);
        assert!(OperationMode::ProfileVelocity.is_supported_by(0b0000_0101));
        assert!(!OperationMode::ProfileTorque.is_supported_by(0b0000_0101));
        assert!(OperationMode::CyclicSyncPosition.is_supported_by(0x80));
        assert_eq!(mode_name(8), "cyclic synchronous position");
        assert_eq!(mode_name(-3), "manufacturer-specific");
    }
}
