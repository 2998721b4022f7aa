//! Object dictionary indices the master, the simulated drive and the `rig link can` commands use
//! (CiA 301 communication area, CiA 402 device profile), by name.

/// An object dictionary index.
pub type Index = u16;

/// 0x1000 device type (u32).
pub const DEVICE_TYPE: Index = 0x1000;
/// 0x1001 error register (u8).
pub const ERROR_REGISTER: Index = 0x1001;
/// 0x1008 manufacturer device name (visible string).
pub const DEVICE_NAME: Index = 0x1008;
/// 0x1009 manufacturer hardware version (visible string).
pub const HARDWARE_VERSION: Index = 0x1009;
/// 0x100A manufacturer software version (visible string).
pub const SOFTWARE_VERSION: Index = 0x100A;
/// 0x1017 producer heartbeat time (u16, ms).
pub const PRODUCER_HEARTBEAT_TIME: Index = 0x1017;
/// 0x1018 identity (record: sub 1 vendor id, 2 product code, 3 revision, 4 serial number; u32).
pub const IDENTITY: Index = 0x1018;
/// 0x1400 + n: RPDO n+1 communication parameters.
pub const RPDO_COMMUNICATION: Index = 0x1400;
/// 0x1600 + n: RPDO n+1 mapping.
pub const RPDO_MAPPING: Index = 0x1600;
/// 0x1800 + n: TPDO n+1 communication parameters.
pub const TPDO_COMMUNICATION: Index = 0x1800;
/// 0x1A00 + n: TPDO n+1 mapping.
pub const TPDO_MAPPING: Index = 0x1A00;

/// 0x603F error code (u16).
pub const ERROR_CODE: Index = 0x603F;
/// 0x6040 controlword (u16).
pub const CONTROLWORD: Index = 0x6040;
/// 0x6041 statusword (u16).
pub const STATUSWORD: Index = 0x6041;
/// 0x6060 modes of operation (i8).
pub const MODES_OF_OPERATION: Index = 0x6060;
/// 0x6061 modes of operation display (i8).
pub const MODES_OF_OPERATION_DISPLAY: Index = 0x6061;
/// 0x6064 position actual value (i32, counts).
pub const POSITION_ACTUAL: Index = 0x6064;
/// 0x606C velocity actual value (i32, velocity units).
pub const VELOCITY_ACTUAL: Index = 0x606C;
/// 0x6071 target torque (i16, per mille of rated torque).
pub const TARGET_TORQUE: Index = 0x6071;
/// 0x6077 torque actual value (i16, per mille of rated torque).
pub const TORQUE_ACTUAL: Index = 0x6077;
/// 0x6078 current actual value (i16, per mille of rated current).
pub const CURRENT_ACTUAL: Index = 0x6078;
/// 0x607A target position (i32, counts).
pub const TARGET_POSITION: Index = 0x607A;
/// 0x60FF target velocity (i32, velocity units).
pub const TARGET_VELOCITY: Index = 0x60FF;
/// 0x6502 supported drive modes (u32 bit set).
pub const SUPPORTED_DRIVE_MODES: Index = 0x6502;
