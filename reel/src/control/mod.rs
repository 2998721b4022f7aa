//! Reel controllers: the paper's catenary controller (sec. 2.2, Fig. 3) and the taut
//! constant-torque baseline (sec. 3.1).
//!
//! ## Units and signs
//!
//! SI units. Tether length grows when the reel pays out; a positive spool voltage or torque pays
//! out, a negative one reels in. [`ControlInput`] carries Δz (UAV attachment − reel exit, z up),
//! its rate, the horizontal distance Δr ≥ 0, the measured tether length (spool encoder) and the
//! spool's line speed (positive paying out). Both controllers are plain state machines: the
//! caller steps them at their rate (50 Hz for the catenary controller) and passes time in as the
//! configured period; nothing here reads a clock.
//!
//! | item | what |
//! |---|---|
//! | [`CatenaryController`] | reference length → Schmitt-scheduled low-pass → gain-scheduled PD → voltage |
//! | [`LowPassScheduler`] | the Schmitt-trigger state machine that sets α (documented there) |
//! | [`TautController`] | constant reel-in torque with an optional speed limit |
//! | [`taut_equilibrium`] | a taut run's start length: the span's elastic catenary at the torque's static tension |

mod catenary;
mod paper_model;
mod schedule;
mod taut;
mod taut_start;

pub use catenary::{
    CatenaryController, CatenaryOutput, CatenaryParams, GainStage, HoldReason, ReferenceModel,
};
pub use paper_model::paper_reference_length_m;
pub use schedule::{LowPassMode, LowPassScheduler};
pub use taut::{TautController, TautParams};
pub use taut_start::{TautEquilibrium, TautStart, TautStartError, taut_equilibrium};

/// A command for the spool motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpoolCommand {
    /// Motor voltage (V); positive pays out.
    Voltage {
        /// Volts, positive pays out.
        volts: f64,
    },
    /// Spool torque (N·m); positive pays out, negative reels in.
    Torque {
        /// Newton metres, positive pays out.
        newton_metres: f64,
    },
}

/// What a controller sees at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlInput {
    /// Estimated (or measured) Δz (m), UAV above the reel positive.
    pub dz_m: f64,
    /// Estimated Δż (m/s).
    pub dz_dot_mps: f64,
    /// Latest horizontal distance Δr (m, ≥ 0; 4 Hz in the paper).
    pub dr_m: f64,
    /// Measured tether length (m), from the spool encoder.
    pub length_m: f64,
    /// Spool line speed (m/s), positive paying out.
    pub spool_speed_mps: f64,
}

/// Why a controller could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A parameter is out of its allowed range.
    #[error("parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The parameter's name as in the configuration file (e.g. `gains[1].kp_v_per_m`).
        name: String,
        /// Why it is not allowed.
        reason: String,
    },
}

impl ControlError {
    pub(crate) fn invalid(name: impl Into<String>, reason: impl Into<String>) -> Self {
        ControlError::InvalidParameter {
            name: name.into(),
            reason: reason.into(),
        }
    }
}

/// `value` must be finite and > 0.
pub(crate) fn require_positive(name: &str, value: f64) -> Result<(), ControlError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ControlError::invalid(
            name,
            format!("{value} must be finite and > 0"),
        ))
    }
}

/// `value` must be finite and ≥ 0.
pub(crate) fn require_non_negative(name: &str, value: f64) -> Result<(), ControlError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ControlError::invalid(
            name,
            format!("{value} must be finite and ≥ 0"),
        ))
    }
}
