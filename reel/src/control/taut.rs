//! The taut baseline (sec. 3.1): a constant spool torque in the reel-in direction, so the reel pays
//! out when the tether tension's torque exceeds it and reels in otherwise.
//!
//! `τ = torque_nm` (≤ 0: reel in), with an optional line-speed limit `speed_limit_mps`: beyond it a
//! torque proportional to the excess opposes the motion,
//! `τ = torque_nm − sign(v) · speed_limit_gain_nm_per_mps · (|v| − limit)`, and the result is
//! clamped to `[−max_torque_nm, 0]` (the taut controller never drives the spool to pay out). A
//! non-finite spool speed disables the limit for that tick.

use serde::{Deserialize, Serialize};

use super::{ControlError, ControlInput, SpoolCommand, require_non_negative, require_positive};

/// Parameters of the taut baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TautParams {
    /// Spool torque (N·m), ≤ 0 (reel in). Default −2.6 N·m: a 26 N line pull on the 0.10 m
    /// drum, which with the hanging tether's weight (w·Δz ≈ 1.4 N on the default rig) gives the
    /// paper's taut mean tension at the UAV, 27.5 N (sec. 4.1.4); 17× the default reel's 0.15 N·m
    /// breakaway friction and 3× the ≈ 0.8 N·m below which the tether goes slack and snaps on
    /// the wave profiles (the sweep in docs/controller.md).
    pub torque_nm: f64,
    /// Optional line-speed limit (m/s). Default 1.0 (just under 100 rpm · 0.10 m = 1.05 m/s).
    pub speed_limit_mps: Option<f64>,
    /// Torque per m/s above the limit (N·m·s/m). Default 5.
    pub speed_limit_gain_nm_per_mps: f64,
    /// Largest reel-in torque magnitude (N·m). Default 5: leaves the speed limit 2.4 N·m over
    /// the default torque (half the default drive's 10 N·m: 10 A × 1 N·m/A at the spool).
    pub max_torque_nm: f64,
}

impl Default for TautParams {
    fn default() -> Self {
        TautParams {
            torque_nm: -2.6,
            speed_limit_mps: Some(1.0),
            speed_limit_gain_nm_per_mps: 5.0,
            max_torque_nm: 5.0,
        }
    }
}

impl TautParams {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), ControlError> {
        if !(self.torque_nm.is_finite() && self.torque_nm <= 0.0) {
            return Err(ControlError::invalid(
                "torque_nm",
                format!("{} must be finite and ≤ 0 (reel in)", self.torque_nm),
            ));
        }
        if let Some(l) = self.speed_limit_mps {
            require_positive("speed_limit_mps", l)?;
        }
        require_non_negative(
            "speed_limit_gain_nm_per_mps",
            self.speed_limit_gain_nm_per_mps,
        )?;
        require_positive("max_torque_nm", self.max_torque_nm)?;
        if -self.torque_nm > self.max_torque_nm {
            return Err(ControlError::invalid(
                "torque_nm",
                "magnitude exceeds max_torque_nm",
            ));
        }
        Ok(())
    }
}

/// The taut constant-torque controller.
#[derive(Debug, Clone)]
pub struct TautController {
    params: TautParams,
}

impl TautController {
    /// A controller; errors on invalid parameters.
    pub fn new(p: &TautParams) -> Result<Self, ControlError> {
        p.validate()?;
        Ok(TautController { params: *p })
    }

    /// The torque command for this tick.
    pub fn step(&mut self, input: &ControlInput) -> SpoolCommand {
        let p = &self.params;
        let v = input.spool_speed_mps;
        let mut torque = p.torque_nm;
        if let Some(limit) = p.speed_limit_mps
            && v.is_finite()
            && v.abs() > limit
        {
            torque -= v.signum() * p.speed_limit_gain_nm_per_mps * (v.abs() - limit);
        }
        SpoolCommand::Torque {
            newton_metres: torque.clamp(-p.max_torque_nm, 0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn torque(c: &mut TautController, v: f64) -> f64 {
        match c.step(&ControlInput {
            spool_speed_mps: v,
            ..ControlInput::default()
        }) {
            SpoolCommand::Torque { newton_metres } => newton_metres,
            other => panic!("{other:?}"),
        }
    }

    /// The mechanism's test parameters (not the calibrated defaults).
    fn params() -> TautParams {
        TautParams {
            torque_nm: -0.5,
            speed_limit_mps: Some(1.0),
            speed_limit_gain_nm_per_mps: 5.0,
            max_torque_nm: 3.0,
        }
    }

    #[test]
    fn the_default_torque_is_the_papers_taut_tension() {
        // 26 N at the 0.10 m drum + w·Δz ≈ 1.4 N of hanging tether ≈ the paper's 27.52 N.
        let d = TautParams::default();
        assert!((d.static_tension_n(0.10) - 26.0).abs() < 1e-12);
        assert!(d.validate().is_ok());
        // Room for the speed limit above the torque.
        assert!(d.max_torque_nm + d.torque_nm >= 2.0);
    }

    #[test]
    fn constant_torque_within_the_speed_limit() {
        let mut c = TautController::new(&params()).unwrap();
        for v in [-0.9, 0.0, 0.5, 1.0] {
            assert_eq!(torque(&mut c, v), -0.5);
        }
        assert_eq!(torque(&mut c, f64::NAN), -0.5);
        let mut c = TautController::new(&TautParams::default()).unwrap();
        assert_eq!(torque(&mut c, 0.3), -2.6);
    }

    #[test]
    fn speed_limit_opposes_the_motion() {
        let mut c = TautController::new(&params()).unwrap();
        // Paying out too fast: more reel-in torque.
        assert!((torque(&mut c, 1.2) - (-0.5 - 5.0 * 0.2)).abs() < 1e-12);
        // Reeling in too fast: less reel-in torque, never positive.
        assert!((torque(&mut c, -1.05) - (-0.25)).abs() < 1e-12);
        assert_eq!(torque(&mut c, -2.0), 0.0);
        assert_eq!(torque(&mut c, 10.0), -3.0);
    }

    #[test]
    fn rejects_pay_out_torque_and_bad_limits() {
        let bad = |p: TautParams| TautController::new(&p).is_err();
        let d = params();
        assert!(bad(TautParams {
            torque_nm: 0.1,
            ..d
        }));
        assert!(bad(TautParams {
            torque_nm: -4.0,
            ..d
        }));
        assert!(bad(TautParams {
            speed_limit_mps: Some(0.0),
            ..d
        }));
        assert!(bad(TautParams {
            max_torque_nm: f64::NAN,
            ..d
        }));
        assert!(!bad(TautParams {
            speed_limit_mps: None,
            ..d
        }));
    }
}
