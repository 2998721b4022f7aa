//! The inextensible catenary: the paper's eq. 3, `√(L² − Δz²) = 2a·sinh(Δr / 2a)`, solved for
//! the catenary parameter `a = H / w` (m), and the end forces that follow from it (the elastic
//! solver's starting point for slack spans).

use super::TetherError;

/// `ln(sinh(y)/y)` for y > 0, accurate near 0 and without overflow for large y.
fn ln_sinh_over_y(y: f64) -> f64 {
    if y < 0.5 {
        let y2 = y * y;
        let series = y2 / 6.0
            * (1.0
                + y2 / 20.0
                    * (1.0
                        + y2 / 42.0 * (1.0 + y2 / 72.0 * (1.0 + y2 / 110.0 * (1.0 + y2 / 156.0)))));
        series.ln_1p()
    } else {
        y + (-(-2.0 * y).exp()).ln_1p() - std::f64::consts::LN_2 - y.ln()
    }
}

/// `d/dy ln(sinh(y)/y) = coth(y) − 1/y`, accurate near 0 (series below 0.05).
fn ln_sinh_over_y_slope(y: f64) -> f64 {
    if y < 0.05 {
        let y2 = y * y;
        y / 3.0 * (1.0 - y2 / 15.0 * (1.0 - 2.0 * y2 / 21.0 * (1.0 - y2 / 10.0)))
    } else {
        1.0 / y.tanh() - 1.0 / y
    }
}

/// The catenary parameter `a` (m) of an inextensible tether of length `length_m` between two
/// points `dr_m` apart horizontally and `dz_m` vertically (paper eq. 3).
///
/// Errors: non-finite input, `length_m ≤ 0`, `dr_m < 0`; `dr_m = 0` (eq. 3 is degenerate: the
/// limit is `a → 0`, a tether folded on itself); `length_m` not longer than the chord (no slack
/// catenary exists).
pub fn inextensible_parameter_m(dr_m: f64, dz_m: f64, length_m: f64) -> Result<f64, TetherError> {
    super::check_finite("dr_m", dr_m)?;
    super::check_finite("dz_m", dz_m)?;
    super::check_positive("length_m", length_m)?;
    if dr_m < 0.0 {
        return Err(TetherError::NegativeHorizontalDistance { dr_m });
    }
    if dr_m == 0.0 {
        return Err(TetherError::VerticalSpan);
    }
    let chord_m = dr_m.hypot(dz_m);
    if length_m <= chord_m {
        return Err(TetherError::TooShortForCatenary { length_m, chord_m });
    }
    let y = solve_half_angle(dr_m, dz_m, length_m, chord_m);
    Ok(dr_m / (2.0 * y))
}

/// Solves `sinh(y)/y = √(L² − Δz²)/Δr` for `y = Δr/2a` by Newton's method on the convex,
/// increasing `ln(sinh y / y) − ln k`, starting to the right of the root (monotone convergence).
fn solve_half_angle(dr_m: f64, dz_m: f64, length_m: f64, chord_m: f64) -> f64 {
    let span_m = (length_m - dz_m.abs()).sqrt() * (length_m + dz_m.abs()).sqrt();
    // k − 1 without cancellation: (√(L²−Δz²) − Δr)/Δr = (L−c)(L+c) / (Δr (√(L²−Δz²) + Δr)).
    let k_minus_1 = (length_m - chord_m) * (length_m + chord_m) / (dr_m * (span_m + dr_m));
    let ln_k = k_minus_1.ln_1p();
    // Two points right of the root: sinh(y)/y ≥ 1 + y²/6, and for k ≥ 3 (ln 4k > 2.5)
    // sinh(y)/y ≥ eʸ/4y ≥ k at y = ln 4k + 2·ln ln 4k.
    let mut y = (6.0 * k_minus_1).sqrt();
    if k_minus_1 >= 2.0 {
        let ln_4k = std::f64::consts::LN_2 * 2.0 + ln_k;
        y = y.min(ln_4k + 2.0 * ln_4k.ln());
    }
    for _ in 0..200 {
        let step = (ln_sinh_over_y(y) - ln_k) / ln_sinh_over_y_slope(y);
        let next = y - step;
        if next.is_nan() || next <= 0.0 {
            y *= 0.5;
            continue;
        }
        y = next;
        if step.abs() <= 1e-15 * y {
            break;
        }
    }
    y
}

/// End forces of the inextensible catenary `(H, V_top)` in N, the elastic solver's start.
pub(crate) fn slack_start(dr_m: f64, dz_m: f64, length_m: f64, w: f64) -> Option<(f64, f64)> {
    let a = inextensible_parameter_m(dr_m, dz_m, length_m).ok()?;
    let h = w * a;
    // sinh(x₂/a) − sinh(x₁/a) = L/a and cosh(x₂/a) − cosh(x₁/a) = Δz/a give tanh(m) = Δz/L with
    // m the mid-point argument and Δr/2a the half-width.
    let mid = (dz_m / length_m).atanh();
    let v_top = h * (mid + dr_m / (2.0 * a)).sinh();
    (h.is_finite() && v_top.is_finite() && h > 0.0).then_some((h, v_top))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parameter satisfies eq. 3 itself, from nearly taut to very slack.
    #[test]
    fn parameter_satisfies_equation_3() {
        for &(dr, dz, l) in &[
            (3.0, 4.0, 5.000001),
            (3.0, 4.0, 5.5),
            (3.0, 4.0, 20.0),
            (0.01, 40.0, 45.0),
            (40.0, -3.0, 41.0),
        ] {
            let a = inextensible_parameter_m(dr, dz, l).unwrap();
            let lhs = (l * l - dz * dz).sqrt();
            let rhs = 2.0 * a * (dr / (2.0 * a)).sinh();
            assert!(
                (lhs - rhs).abs() <= 1e-12 * lhs,
                "{dr} {dz} {l}: {lhs} vs {rhs}"
            );
        }
    }

    #[test]
    fn degenerate_and_infeasible_inputs_are_errors() {
        assert!(matches!(
            inextensible_parameter_m(3.0, 4.0, 5.0),
            Err(TetherError::TooShortForCatenary { .. })
        ));
        assert!(matches!(
            inextensible_parameter_m(0.0, 4.0, 5.0),
            Err(TetherError::VerticalSpan)
        ));
        assert!(inextensible_parameter_m(-1.0, 4.0, 5.0).is_err());
        assert!(inextensible_parameter_m(f64::NAN, 4.0, 5.0).is_err());
        assert!(inextensible_parameter_m(1.0, 4.0, 0.0).is_err());
    }

    /// The series and the closed form of ln(sinh y / y) and its slope meet at y = 0.5.
    #[test]
    fn series_meet_closed_forms() {
        let y: f64 = 0.4999;
        let closed = (y.sinh() / y).ln();
        assert!((ln_sinh_over_y(y) - closed).abs() < 1e-14);
        let y: f64 = 0.0499;
        let slope = 1.0 / y.tanh() - 1.0 / y;
        assert!((ln_sinh_over_y_slope(y) - slope).abs() < 1e-13);
    }
}
