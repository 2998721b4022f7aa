//! Unit scaling between SI values and drive units, per drive (config values, documented in
//! `docs/can.md`).
//!
//! * Position (0x6064, 0x607A): encoder counts. `counts_per_unit` is counts per radian of the
//!   spool shaft or counts per metre of slider travel.
//! * Velocity (0x606C, 0x60FF): drive velocity units. `velocity_units_per_unit_s` is drive units
//!   per rad/s (spool) or per m/s (slider). For the Class 5 SmartMotor in CANopen mode the unit is
//!   "counts per PID sample × 65536" at an 8 kHz PID rate, i.e. 65536 / 8000 per count/s.
//! * Torque and current (0x6071, 0x6077, 0x6078): per mille of the rated torque / current, so
//!   `rated_torque_nm` and `rated_current_a` convert them.

/// The scaling of one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveScaling {
    /// Encoder counts per radian (spool) or per metre (slider).
    pub counts_per_unit: f64,
    /// Drive velocity units per rad/s (spool) or per m/s (slider).
    pub velocity_units_per_unit_s: f64,
    /// Rated torque (N·m): 1000 per mille of 0x6071/0x6077.
    pub rated_torque_nm: f64,
    /// Rated current (A): 1000 per mille of 0x6078.
    pub rated_current_a: f64,
}

/// The SmartMotor SM23165MT encoder resolution: 8000 counts per revolution.
pub const SMARTMOTOR_COUNTS_PER_REV: f64 = 8000.0;
/// The SmartMotor Class 5 velocity unit per count/s: 65536 / 8000 (PID rate 8 kHz).
pub const SMARTMOTOR_VELOCITY_UNITS_PER_COUNT_S: f64 = 65536.0 / 8000.0;

impl DriveScaling {
    /// The SM23165MT spool defaults: 8000 counts/rev, Class 5 velocity units, a rated (continuous)
    /// torque of 1.27 N·m and current of 8.0 A (datasheet values; override in the devices file).
    pub fn smartmotor_spool() -> Self {
        let counts_per_rad = SMARTMOTOR_COUNTS_PER_REV / std::f64::consts::TAU;
        DriveScaling {
            counts_per_unit: counts_per_rad,
            velocity_units_per_unit_s: counts_per_rad * SMARTMOTOR_VELOCITY_UNITS_PER_COUNT_S,
            rated_torque_nm: 1.27,
            rated_current_a: 8.0,
        }
    }

    /// A slider drive with `counts_per_m` encoder counts per metre and velocity in counts/s.
    pub fn linear(counts_per_m: f64) -> Self {
        DriveScaling {
            counts_per_unit: counts_per_m,
            velocity_units_per_unit_s: counts_per_m,
            rated_torque_nm: 1.0,
            rated_current_a: 1.0,
        }
    }

    /// SI position → counts (rounded, saturated to i32).
    pub fn position_to_counts(&self, x: f64) -> i32 {
        saturate_i32(x * self.counts_per_unit)
    }
    /// Counts → SI position.
    pub fn counts_to_position(&self, counts: i32) -> f64 {
        f64::from(counts) / self.counts_per_unit
    }
    /// SI velocity → drive units (rounded, saturated).
    pub fn velocity_to_units(&self, v: f64) -> i32 {
        saturate_i32(v * self.velocity_units_per_unit_s)
    }
    /// Drive units → SI velocity.
    pub fn units_to_velocity(&self, u: i32) -> f64 {
        f64::from(u) / self.velocity_units_per_unit_s
    }
    /// Torque (N·m) → per mille of rated torque (rounded, saturated to i16).
    pub fn torque_to_per_mille(&self, t_nm: f64) -> i16 {
        let v = (t_nm / self.rated_torque_nm * 1000.0).round();
        if v.is_nan() {
            0
        } else {
            v.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
        }
    }
    /// Per mille of rated torque → N·m.
    pub fn per_mille_to_torque(&self, pm: i16) -> f64 {
        f64::from(pm) * self.rated_torque_nm / 1000.0
    }
    /// Per mille of rated current → A.
    pub fn per_mille_to_current(&self, pm: i16) -> f64 {
        f64::from(pm) * self.rated_current_a / 1000.0
    }
}

fn saturate_i32(v: f64) -> i32 {
    if v.is_nan() {
        0
    } else {
        v.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spool_scaling_round_trips() {
        let s = DriveScaling::smartmotor_spool();
        // One revolution per second = 8000 counts/s = 65536 velocity units.
        assert_eq!(s.velocity_to_units(std::f64::consts::TAU), 65536);
        assert_eq!(s.position_to_counts(std::f64::consts::TAU), 8000);
        assert!((s.units_to_velocity(65536) - std::f64::consts::TAU).abs() < 1e-12);
        assert_eq!(s.torque_to_per_mille(1.27), 1000);
        assert_eq!(s.torque_to_per_mille(1e9), i16::MAX);
        assert_eq!(s.torque_to_per_mille(f64::NAN), 0);
        assert_eq!(s.position_to_counts(f64::INFINITY), i32::MAX);
        assert!((s.per_mille_to_torque(500) - 0.635).abs() < 1e-12);
    }
}
