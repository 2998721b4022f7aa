//! The paper's reference tether length model (Talke et al. 2022, sec. 2.3, eqs. 4 and 5) and
//! the reference tether state that follows from the elastic catenary with that length.
//!
//! With the ratio ρ = Δr/Δz (Δ = UAV attachment − reel tether exit, Δz up and > 0, Δr ≥ 0):
//!
//! ```text
//! eq. 4 (ρ ≤ 1.1):  L₃ = Δz·(c₁ + c₂ρ + c₃ρ² + c₄ρ³)
//! eq. 5 (ρ ≥ 1.3):  L₂ = Δz·(d₁ + d₂ρ + d₃ρ²)
//! between:          L = (1 − t)·L₃ + t·L₂,   t = (ρ − 1.1)/(1.3 − 1.1)
//! ```
//!
//! Lengths in metres (unstretched tether out), angles in radians, tensions in newtons, signs as
//! in [`crate::tether`].

use crate::tether::{self, Span, TetherError, TetherProperties};

/// Eq. 4's coefficient c₁ (third-order model).
pub const C1: f64 = 0.9964;
/// Eq. 4's coefficient c₂.
pub const C2: f64 = 0.1514;
/// Eq. 4's coefficient c₃.
pub const C3: f64 = 0.4674;
/// Eq. 4's coefficient c₄.
pub const C4: f64 = -0.1280;
/// Eq. 5's coefficient d₁ (second-order model).
pub const D1: f64 = 0.9748;
/// Eq. 5's coefficient d₂.
pub const D2: f64 = 0.2615;
/// Eq. 5's coefficient d₃.
pub const D3: f64 = 0.2370;
/// Up to this Δr/Δz the third-order model (eq. 4) alone is used.
pub const THIRD_ORDER_MAX_RATIO: f64 = 1.1;
/// From this Δr/Δz on the second-order model (eq. 5) alone is used.
pub const SECOND_ORDER_MIN_RATIO: f64 = 1.3;

/// Why there is no reference.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// An input is NaN or infinite.
    #[error("{name} is not finite ({value})")]
    NonFinite {
        /// The input's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The UAV is not above the reel exit: the model is defined for Δz > 0 only.
    #[error("the reference model needs dz_m > 0 (UAV above the reel), got {dz_m}")]
    NotAbove {
        /// Δz, m.
        dz_m: f64,
    },
    /// The horizontal distance is negative.
    #[error("dr_m must be >= 0, got {dr_m}")]
    NegativeHorizontalDistance {
        /// Δr, m.
        dr_m: f64,
    },
    /// The catenary with the reference length could not be solved.
    #[error("catenary at the reference length: {0}")]
    Tether(#[from] TetherError),
}

/// The reference state: the length to hold and the tether it gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceState {
    /// Reference unstretched length, m.
    pub length_m: f64,
    /// Arrival angle β at the UAV above the horizontal, rad.
    pub arrival_angle_rad: f64,
    /// Departure angle γ at the reel exit above the horizontal, rad.
    pub departure_angle_rad: f64,
    /// Tension at the UAV, N.
    pub tension_top_n: f64,
    /// Tension at the reel exit, N.
    pub tension_bottom_n: f64,
}

/// Eq. 4: the third-order model's length, m.
pub fn third_order_length_m(dz_m: f64, ratio: f64) -> f64 {
    dz_m * (C1 + ratio * (C2 + ratio * (C3 + ratio * C4)))
}

/// Eq. 5: the second-order model's length, m.
pub fn second_order_length_m(dz_m: f64, ratio: f64) -> f64 {
    dz_m * (D1 + ratio * (D2 + ratio * D3))
}

/// The weight of eq. 5 in the blend: 0 up to ρ = 1.1, 1 from ρ = 1.3, linear in between.
pub fn second_order_weight(ratio: f64) -> f64 {
    let span = SECOND_ORDER_MIN_RATIO - THIRD_ORDER_MAX_RATIO;
    ((ratio - THIRD_ORDER_MAX_RATIO) / span).clamp(0.0, 1.0)
}

/// The reference unstretched tether length (m) for the UAV at `dr_m` horizontally and `dz_m`
/// above the reel exit.
pub fn reference_length_m(dr_m: f64, dz_m: f64) -> Result<f64, ReferenceError> {
    check_position(dr_m, dz_m)?;
    let ratio = dr_m / dz_m;
    let t = second_order_weight(ratio);
    let length_m = if t == 0.0 {
        third_order_length_m(dz_m, ratio)
    } else if t == 1.0 {
        second_order_length_m(dz_m, ratio)
    } else {
        (1.0 - t) * third_order_length_m(dz_m, ratio) + t * second_order_length_m(dz_m, ratio)
    };
    if length_m.is_finite() {
        Ok(length_m)
    } else {
        Err(ReferenceError::NonFinite {
            name: "reference length",
            value: length_m,
        })
    }
}

/// The reference length and the angles and tensions of the elastic catenary with that length.
pub fn reference_state(
    dr_m: f64,
    dz_m: f64,
    props: &TetherProperties,
) -> Result<ReferenceState, ReferenceError> {
    let length_m = reference_length_m(dr_m, dz_m)?;
    let span = Span {
        dr_m,
        dz_m,
        length_m,
    };
    let solution = tether::solve(&span, props)?;
    Ok(ReferenceState {
        length_m,
        arrival_angle_rad: solution.arrival_angle_rad,
        departure_angle_rad: solution.departure_angle_rad,
        tension_top_n: solution.tension_top_n,
        tension_bottom_n: solution.tension_bottom_n,
    })
}

fn check_position(dr_m: f64, dz_m: f64) -> Result<(), ReferenceError> {
    for (name, value) in [("dr_m", dr_m), ("dz_m", dz_m)] {
        if !value.is_finite() {
            return Err(ReferenceError::NonFinite { name, value });
        }
    }
    if dz_m <= 0.0 {
        return Err(ReferenceError::NotAbove { dz_m });
    }
    if dr_m < 0.0 {
        return Err(ReferenceError::NegativeHorizontalDistance { dr_m });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's own numbers: eq. 4 at ρ = 0 is c₁·Δz, and the blend's ends are the pure models.
    #[test]
    fn pure_models_outside_the_blend() {
        assert!((reference_length_m(0.0, 5.0).unwrap() - 5.0 * 0.9964).abs() < 1e-15);
        let rho: f64 = 0.46;
        let expected = 5.0 * (0.9964 + 0.1514 * rho + 0.4674 * rho * rho - 0.1280 * rho.powi(3));
        assert!((reference_length_m(rho * 5.0, 5.0).unwrap() - expected).abs() < 1e-12);
        let rho = 1.5;
        let expected = 5.0 * (0.9748 + 0.2615 * rho + 0.2370 * rho * rho);
        assert!((reference_length_m(rho * 5.0, 5.0).unwrap() - expected).abs() < 1e-12);
    }

    /// Continuous across 1.1 and 1.3: the jump over a step of 1e-9 in ρ is of the order of the
    /// slope times the step, and the blend's midpoint is the mean of the two models.
    #[test]
    fn continuous_across_the_blend_edges() {
        let dz = 5.0;
        for edge in [THIRD_ORDER_MAX_RATIO, SECOND_ORDER_MIN_RATIO] {
            let below = reference_length_m((edge - 1e-9) * dz, dz).unwrap();
            let at = reference_length_m(edge * dz, dz).unwrap();
            let above = reference_length_m((edge + 1e-9) * dz, dz).unwrap();
            assert!(
                (below - at).abs() < 1e-7 && (above - at).abs() < 1e-7,
                "{edge}"
            );
        }
        let mid = reference_length_m(1.2 * dz, dz).unwrap();
        let mean = 0.5 * (third_order_length_m(dz, 1.2) + second_order_length_m(dz, 1.2));
        assert!((mid - mean).abs() < 1e-12);
        // The paper fits eq. 5 to eq. 4, so the two models nearly agree across the blend.
        let gap = (third_order_length_m(dz, 1.1) - second_order_length_m(dz, 1.1)).abs();
        assert!(gap < 0.02 * dz, "models differ by {gap} m at 1.1");
    }

    #[test]
    fn bad_positions_are_errors_not_nan() {
        assert!(matches!(
            reference_length_m(1.0, 0.0),
            Err(ReferenceError::NotAbove { .. })
        ));
        assert!(matches!(
            reference_length_m(1.0, -2.0),
            Err(ReferenceError::NotAbove { .. })
        ));
        assert!(reference_length_m(-1.0, 2.0).is_err());
        assert!(reference_length_m(f64::NAN, 2.0).is_err());
        assert!(reference_length_m(1.0, f64::INFINITY).is_err());
        assert!(reference_length_m(f64::INFINITY, 2.0).is_err());
        let props = TetherProperties::new(0.4, 1e5).unwrap();
        assert!(reference_state(1.0, 0.0, &props).is_err());
    }

    /// DESIGN.md's check: w = 0.40 N/m, EA = 1e5 N, Δz = 5 m, Δr/Δz = 0.46 gives a UAV-end
    /// tension of about 2.4 N (the paper's measured mean is 2.38 N).
    #[test]
    fn design_check_tension_near_2_4_n() {
        let props = TetherProperties::new(0.40, 1e5).unwrap();
        let state = reference_state(0.46 * 5.0, 5.0, &props).unwrap();
        eprintln!("reference state at dz 5 m, dr/dz 0.46: {state:?}");
        assert!((state.tension_top_n - 2.4).abs() < 0.1, "{state:?}");
        assert!(state.departure_angle_rad < state.arrival_angle_rad);
    }
}
