//! Relative-altitude estimation: the paper's 5-state Kalman filter (sec. 2.4, eqs. 6–9), the dGPS
//! message gate (sec. 4.4), the first-order-hold baseline (Table 2) and the Twiddle tuner
//! (sec. 3.2, Algorithm 1).
//!
//! ## Units, frames and signs
//!
//! SI units. `dz_m` is Δz = UAV attachment − reel tether exit, world z up (positive when the UAV is
//! above the reel). The state is `[Δz (m), Δż (m/s), Δz̈ (m/s²), μ1 (m/s²), μ2 (m/s²)]`, μ1 and μ2
//! the biases of the two accelerometers. Each accelerometer input (`acc1_mps2`, `acc2_mps2`) is that
//! IMU's measurement of the *relative* vertical acceleration Δz̈ plus its bias; the caller converts
//! a sensor's specific force (for an IMU on the reel platform, `acc = −(f_z − g)`).
//! Time is passed in as values (`dt_s`, `t_s`, `local_time_s`): nothing here reads a clock.
//!
//! | item | what |
//! |---|---|
//! | [`RelativeAltitudeFilter`] | the Kalman filter; [`KalmanSigmas`] its standard deviations (paper values by default) |
//! | [`DgpsGate`] | drops duplicate, stale and jumping dGPS messages and counts why |
//! | [`FirstOrderHold`] | the baseline estimate from the (de-rated) position samples alone |
//! | [`twiddle`] | Algorithm 1 over a [`TwiddleTrace`] with ground truth |

mod foh;
mod gate;
mod kalman;
mod twiddle;

pub use foh::FirstOrderHold;
pub use gate::{DgpsGate, GateCounters, GateDecision, GateParams};
pub use kalman::{AltitudeEstimate, KalmanSigmas, RelativeAltitudeFilter};
pub use twiddle::{
    TUNED_SIGMAS, TwiddleParams, TwiddleResult, TwiddleTrace, rmse_against_truth, run_filter,
    run_first_order_hold, run_rmse, twiddle,
};

/// Why an estimator could not be built or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimateError {
    /// A parameter is out of its allowed range.
    #[error("parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name (e.g. `sigma_acc1`, `dt_s`).
        name: &'static str,
        /// Its value.
        value: f64,
        /// Why it is not allowed.
        reason: &'static str,
    },
    /// A trace's channels do not have the same length, or the trace is empty.
    #[error("trace: {0}")]
    InvalidTrace(String),
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<(), EstimateError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(EstimateError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}
