//! The catenary controller (sec. 2.2, Fig. 3), stepped at 50 Hz.
//!
//! Each tick k:
//!
//! 1. `L_ref,k = reference(Δr, Δz)` — the paper's reference length model (eqs. 4, 5, blend) from
//!    the estimated Δz and the latest Δr.
//! 2. α from the Schmitt-trigger scheduler on |Δż| ([`super::LowPassScheduler`]): α_low = 0.2
//!    while filtering, 1 otherwise.
//! 3. `L_LP,k = (1 − α) L_LP,k−1 + α L_ref,k` (eq. 1); on the first tick `L_LP = L_ref`.
//! 4. `e_k = L_LP,k − L_k` (L the measured length), `ė_k = (e_k − e_k−1)/dt` (0 on the first tick
//!    and on the first tick after a hold).
//! 5. Gains (Kp, Kd) from the stage of [`CatenaryParams::gains`] with the largest `min_speed_mps`
//!    ≤ |Δż| (piecewise constant, as a gain schedule with thresholds).
//! 6. `u = Kp e + Kd ė + K_ff v_ff`, saturated to ±`max_voltage_v`; positive pays out. The
//!    velocity feed-forward `v_ff` is the commanded length's rate: `∂L_ref/∂Δz · Δż` while the
//!    low-pass is off (analytic, so the 4 Hz steps of Δr do not spike it), `(L_LP,k − L_LP,k−1)/dt`
//!    while it is on. `feedforward_v_per_mps = 0` gives the paper's pure PD.
//!
//! If any input is not finite or the reference model is undefined (Δz ≤ 0), the controller holds:
//! 0 V, the flag [`CatenaryOutput::hold`] says why, its filter and derivative memories are kept
//! (the derivative restarts at 0 when inputs return). No output is ever NaN.

use serde::{Deserialize, Serialize};

use super::{
    ControlError, ControlInput, LowPassScheduler, SpoolCommand, require_non_negative,
    require_positive,
};

/// A reference length model: `(dr_m, dz_m) → L_ref (m)`, None outside its domain.
pub type ReferenceModel = fn(dr_m: f64, dz_m: f64) -> Option<f64>;

/// One stage of the gain schedule: used from `min_speed_mps` up to the next stage's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainStage {
    /// Lowest |Δż| (m/s) at which this stage applies; the first stage must start at 0.
    pub min_speed_mps: f64,
    /// Proportional gain (V per m of length error).
    pub kp_v_per_m: f64,
    /// Derivative gain (V per m/s of length-error rate).
    pub kd_v_s_per_m: f64,
}

/// The catenary controller's parameters. Every field has a default (see `docs/controller.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CatenaryParams {
    /// Controller rate (Hz). Default 50 (sec. 2.2).
    pub rate_hz: f64,
    /// α while the low-pass is active, in (0, 1]. Default 0.2 (sec. 2.2).
    pub alpha_low_pass: f64,
    /// Upper Schmitt threshold on |Δż| (m/s). Default 0.3.
    pub threshold_high_mps: f64,
    /// Lower Schmitt threshold on |Δż| (m/s). Default 0.1.
    pub threshold_low_mps: f64,
    /// Voltage saturation (V). Default 24.
    pub max_voltage_v: f64,
    /// Velocity feed-forward gain (V per m/s of commanded length rate). Default 22.9: the motor's
    /// no-load voltage per line speed, 24 V / (100 rpm · 2π · 0.10 m / 60 s) = 24 / 1.047.
    pub feedforward_v_per_mps: f64,
    /// The gain schedule, by increasing `min_speed_mps`, the first at 0.
    pub gains: Vec<GainStage>,
}

impl Default for CatenaryParams {
    fn default() -> Self {
        let stage = |min_speed_mps, kp_v_per_m, kd_v_s_per_m| GainStage {
            min_speed_mps,
            kp_v_per_m,
            kd_v_s_per_m,
        };
        CatenaryParams {
            rate_hz: 50.0,
            alpha_low_pass: 0.2,
            threshold_high_mps: 0.3,
            threshold_low_mps: 0.1,
            max_voltage_v: 24.0,
            feedforward_v_per_mps: 24.0 / (100.0 / 60.0 * std::f64::consts::TAU * 0.10),
            gains: vec![
                stage(0.0, 240.0, 2.0),
                stage(0.3, 400.0, 3.0),
                stage(0.6, 500.0, 4.0),
            ],
        }
    }
}

impl CatenaryParams {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), ControlError> {
        require_positive("rate_hz", self.rate_hz)?;
        let a = self.alpha_low_pass;
        if !(a > 0.0 && a <= 1.0) {
            return Err(ControlError::invalid(
                "alpha_low_pass",
                format!("{a} must be in (0, 1]"),
            ));
        }
        require_positive("threshold_low_mps", self.threshold_low_mps)?;
        require_positive("threshold_high_mps", self.threshold_high_mps)?;
        if self.threshold_low_mps >= self.threshold_high_mps {
            return Err(ControlError::invalid(
                "threshold_low_mps",
                "must be below threshold_high_mps",
            ));
        }
        require_positive("max_voltage_v", self.max_voltage_v)?;
        require_non_negative("feedforward_v_per_mps", self.feedforward_v_per_mps)?;
        self.validate_gains()
    }

    fn validate_gains(&self) -> Result<(), ControlError> {
        let Some(first) = self.gains.first() else {
            return Err(ControlError::invalid("gains", "needs at least one stage"));
        };
        if first.min_speed_mps != 0.0 {
            return Err(ControlError::invalid("gains[0].min_speed_mps", "must be 0"));
        }
        for (i, g) in self.gains.iter().enumerate() {
            require_non_negative(&format!("gains[{i}].min_speed_mps"), g.min_speed_mps)?;
            require_non_negative(&format!("gains[{i}].kp_v_per_m"), g.kp_v_per_m)?;
            require_non_negative(&format!("gains[{i}].kd_v_s_per_m"), g.kd_v_s_per_m)?;
            if i > 0 && g.min_speed_mps <= self.gains[i - 1].min_speed_mps {
                return Err(ControlError::invalid(
                    format!("gains[{i}].min_speed_mps"),
                    "must increase from stage to stage",
                ));
            }
        }
        Ok(())
    }
}

/// Why the controller held (0 V) at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HoldReason {
    /// An input was NaN or infinite.
    NonFiniteInput,
    /// The reference model is undefined there (Δz ≤ 0 or Δr < 0).
    ReferenceUndefined,
}

/// One tick's output, for the drive and the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CatenaryOutput {
    /// The motor command: always [`SpoolCommand::Voltage`].
    pub command: SpoolCommand,
    /// L_ref (m) (the last valid one while holding; 0 before any).
    pub reference_length_m: f64,
    /// L_LP (m), the commanded length.
    pub commanded_length_m: f64,
    /// e = L_LP − L (m); 0 while holding.
    pub length_error_m: f64,
    /// α used this tick.
    pub alpha: f64,
    /// True while the low-pass is active (α < 1 scheduled).
    pub low_pass_active: bool,
    /// The Schmitt threshold in force after this tick (m/s).
    pub low_pass_threshold_mps: f64,
    /// Kp used (V/m).
    pub kp: f64,
    /// Kd used (V·s/m).
    pub kd: f64,
    /// True when the voltage was clipped to ±max.
    pub saturated: bool,
    /// Some while holding.
    pub hold: Option<HoldReason>,
}

/// The catenary controller; see the module docs.
#[derive(Debug, Clone)]
pub struct CatenaryController {
    params: CatenaryParams,
    dt_s: f64,
    reference: ReferenceModel,
    scheduler: LowPassScheduler,
    low_passed_m: Option<f64>,
    last_reference_m: f64,
    previous_error_m: Option<f64>,
}

impl CatenaryController {
    /// A controller with the paper's reference model.
    pub fn new(p: &CatenaryParams) -> Result<Self, ControlError> {
        Self::with_reference_model(p, super::paper_reference_length_m)
    }

    /// A controller with another reference model (tests, other tether models).
    pub fn with_reference_model(
        p: &CatenaryParams,
        reference: ReferenceModel,
    ) -> Result<Self, ControlError> {
        p.validate()?;
        Ok(CatenaryController {
            params: p.clone(),
            dt_s: 1.0 / p.rate_hz,
            reference,
            scheduler: LowPassScheduler::new(p.threshold_low_mps, p.threshold_high_mps),
            low_passed_m: None,
            last_reference_m: 0.0,
            previous_error_m: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &CatenaryParams {
        &self.params
    }

    /// One controller tick.
    pub fn step(&mut self, input: &ControlInput) -> CatenaryOutput {
        let finite = [input.dz_m, input.dz_dot_mps, input.dr_m, input.length_m]
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            return self.hold(HoldReason::NonFiniteInput);
        }
        let Some(l_ref) = (self.reference)(input.dr_m, input.dz_m).filter(|l| l.is_finite()) else {
            return self.hold(HoldReason::ReferenceUndefined);
        };
        let speed = input.dz_dot_mps.abs();
        let mode = self.scheduler.update(speed);
        let alpha = if mode.is_filtering() {
            self.params.alpha_low_pass
        } else {
            1.0
        };
        let previous_lp = self.low_passed_m;
        let l_lp = previous_lp.map_or(l_ref, |prev| (1.0 - alpha) * prev + alpha * l_ref);
        let error = l_lp - input.length_m;
        let error_rate = self
            .previous_error_m
            .map_or(0.0, |prev| (error - prev) / self.dt_s);
        let v_ff = if mode.is_filtering() {
            previous_lp.map_or(0.0, |prev| (l_lp - prev) / self.dt_s)
        } else {
            self.reference_slope(input) * input.dz_dot_mps
        };
        let stage = self.stage(speed);
        let raw = stage.kp_v_per_m * error
            + stage.kd_v_s_per_m * error_rate
            + self.params.feedforward_v_per_mps * v_ff;
        let v_max = self.params.max_voltage_v;
        let volts = raw.clamp(-v_max, v_max);
        self.low_passed_m = Some(l_lp);
        self.last_reference_m = l_ref;
        self.previous_error_m = Some(error);
        CatenaryOutput {
            command: SpoolCommand::Voltage { volts },
            reference_length_m: l_ref,
            commanded_length_m: l_lp,
            length_error_m: error,
            alpha,
            low_pass_active: mode.is_filtering(),
            low_pass_threshold_mps: self.scheduler.threshold_mps(),
            kp: stage.kp_v_per_m,
            kd: stage.kd_v_s_per_m,
            saturated: raw.abs() > v_max,
            hold: None,
        }
    }

    /// ∂L_ref/∂Δz by a central difference (0 where the model is undefined nearby).
    fn reference_slope(&self, input: &ControlInput) -> f64 {
        let h = 1e-4 * input.dz_m.abs().max(1.0);
        match (
            (self.reference)(input.dr_m, input.dz_m + h),
            (self.reference)(input.dr_m, input.dz_m - h),
        ) {
            (Some(a), Some(b)) if (a - b).is_finite() => (a - b) / (2.0 * h),
            _ => 0.0,
        }
    }

    fn stage(&self, speed_mps: f64) -> GainStage {
        let gains = &self.params.gains;
        gains
            .iter()
            .rev()
            .find(|g| g.min_speed_mps <= speed_mps)
            .copied()
            .unwrap_or(gains[0])
    }

    fn hold(&mut self, reason: HoldReason) -> CatenaryOutput {
        self.previous_error_m = None;
        let mode = self.scheduler.mode();
        let stage = self.params.gains[0];
        CatenaryOutput {
            command: SpoolCommand::Voltage { volts: 0.0 },
            reference_length_m: self.last_reference_m,
            commanded_length_m: self.low_passed_m.unwrap_or(0.0),
            length_error_m: 0.0,
            alpha: if mode.is_filtering() {
                self.params.alpha_low_pass
            } else {
                1.0
            },
            low_pass_active: mode.is_filtering(),
            low_pass_threshold_mps: self.scheduler.threshold_mps(),
            kp: stage.kp_v_per_m,
            kd: stage.kd_v_s_per_m,
            saturated: false,
            hold: Some(reason),
        }
    }
}
