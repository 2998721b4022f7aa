//! The catenary between ticks: Newton steps from the previous sub-step's solution.
//!
//! The plant solves the tether with `reel::tether::solve_near` once per tick. Between ticks the
//! span moves by at most about a millimetre per sub-step, and Newton's method on MoorPy's elastic
//! catenary equations (the ones `reel::tether` solves; see its module docs) converges
//! quadratically from the previous solution: one step leaves an error of order 1e-6 N for a 1 mm
//! move, the second about 1e-12 N. The plant steps until a correction is below 1e-5 of the
//! tension (so what remains is of order 1e-10 of it); usually two steps, cheaper than a full
//! solve. If that takes more than five steps (near-straight taut spans can need five) it falls
//! back to the full solve. The tests check the result against `reel::tether::solve`.
//!
//! Unknowns: H (horizontal tension) and V_top (vertical tension at the UAV); V_bottom = V_top − w·L.

use reel::tether::{CatenarySolution, Span, TetherProperties};

/// Largest last correction, relative to the tension, that is accepted without a full solve:
/// Newton converges quadratically, so what remains after it is of order its square.
const CONVERGED_STEP: f64 = 1e-5;

/// Newton steps tried before falling back to the full solve.
const MAX_STEPS: usize = 5;

/// Newton steps from `previous` for `span` until a correction falls below 1e-5 of the tension;
/// `None` (use the full solve) if that takes more than [`MAX_STEPS`].
pub fn newton_step(
    span: &Span,
    props: &TetherProperties,
    previous: &CatenarySolution,
) -> Option<CatenarySolution> {
    let (mut h, mut v) = (previous.horizontal_tension_n, previous.v_top_n);
    for _ in 0..MAX_STEPS {
        let (h_new, v_new, correction) = step(span, props, h, v)?;
        (h, v) = (h_new, v_new);
        // Quadratic convergence: what remains is of order the square of this correction.
        if correction <= CONVERGED_STEP * (h * h + v * v).sqrt() {
            return Some(from_forces(span, props, h, v));
        }
    }
    None
}

/// One Newton step of (H, V_top): the new forces and the size of the correction.
fn step(span: &Span, props: &TetherProperties, h: f64, v_top: f64) -> Option<(f64, f64, f64)> {
    let (l, w, ea) = (span.length_m, props.weight_n_per_m, props.ea_n);
    if !(h > 0.0 && l > 0.0 && span.dr_m > 0.0 && h.is_finite() && v_top.is_finite()) {
        return None;
    }
    let v_bottom = v_top - w * l;
    let (a_top, a_bottom) = (v_top / h, v_bottom / h);
    let (s_top, s_bottom) = (
        (1.0 + a_top * a_top).sqrt(),
        (1.0 + a_bottom * a_bottom).sqrt(),
    );
    let asinh_difference = asinh(a_top, s_top) - asinh(a_bottom, s_bottom);
    let x = h / w * asinh_difference + h * l / ea;
    let z = h / w * (s_top - s_bottom) + (v_top + v_bottom) * l / (2.0 * ea);
    let cross = (1.0 / s_top - 1.0 / s_bottom) / w;
    let dx_dh = (asinh_difference - (a_top / s_top - a_bottom / s_bottom)) / w + l / ea;
    let dz_dv = (a_top / s_top - a_bottom / s_bottom) / w + l / ea;
    let (rx, rz) = (x - span.dr_m, z - span.dz_m);
    let det = dx_dh * dz_dv - cross * cross;
    if !(det.is_finite() && det != 0.0) {
        return None;
    }
    let dh = (rx * dz_dv - rz * cross) / det;
    let dv = (dx_dh * rz - cross * rx) / det;
    if !(h - dh > 0.0 && dv.is_finite()) {
        return None;
    }
    Some((h - dh, v_top - dv, (dh * dh + dv * dv).sqrt()))
}

/// asinh(a) given s = √(1 + a²), accurate for small |a| (std's asinh goes through the slow
/// `hypot`, which dominated the plant's profile).
fn asinh(a: f64, s: f64) -> f64 {
    let x = a.abs();
    (x + x * x / (1.0 + s)).ln_1p().copysign(a)
}

/// The full solution from the end forces (as `reel::tether` reports it).
fn from_forces(span: &Span, props: &TetherProperties, h: f64, v_top: f64) -> CatenarySolution {
    let w = props.weight_n_per_m;
    let v_bottom = v_top - w * span.length_m;
    // ∫T ds over the unstretched length = [v·T(v) + H²·asinh(v/H)] / (2w) between the ends.
    let tension_top_n = (h * h + v_top * v_top).sqrt();
    let tension_bottom_n = (h * h + v_bottom * v_bottom).sqrt();
    let primitive = |v: f64, t: f64| v * t + h * h * asinh(v / h, t / h);
    CatenarySolution {
        horizontal_tension_n: h,
        v_top_n: v_top,
        v_bottom_n: v_bottom,
        tension_top_n,
        tension_bottom_n,
        arrival_angle_rad: v_top.atan2(h),
        departure_angle_rad: v_bottom.atan2(h),
        stretched_length_m: span.length_m
            + (primitive(v_top, tension_top_n) - primitive(v_bottom, tension_bottom_n))
                / (2.0 * w * props.ea_n),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use reel::tether::solve;

    const PROPS: TetherProperties = TetherProperties {
        weight_n_per_m: 0.4,
        ea_n: 1e5,
    };

    /// Forces within `relative`·T_top, angles within `relative` rad, lengths within `relative` m.
    fn close(a: &CatenarySolution, b: &CatenarySolution, relative: f64) -> bool {
        let force = relative * b.tension_top_n;
        let forces = [
            (a.horizontal_tension_n, b.horizontal_tension_n),
            (a.v_top_n, b.v_top_n),
            (a.v_bottom_n, b.v_bottom_n),
            (a.tension_top_n, b.tension_top_n),
            (a.tension_bottom_n, b.tension_bottom_n),
        ];
        let others = [
            (a.arrival_angle_rad, b.arrival_angle_rad),
            (a.departure_angle_rad, b.departure_angle_rad),
            (a.stretched_length_m, b.stretched_length_m),
        ];
        forces.iter().all(|(x, y)| (x - y).abs() <= force)
            && others.iter().all(|(x, y)| (x - y).abs() <= relative)
    }

    #[test]
    fn a_step_from_the_exact_solution_stays_exact() {
        let span = Span {
            dr_m: 2.8,
            dz_m: 5.0,
            length_m: 5.9,
        };
        let exact = solve(&span, &PROPS).unwrap();
        let stepped = newton_step(&span, &PROPS, &exact).unwrap();
        assert!(close(&stepped, &exact, 1e-9), "{stepped:?} vs {exact:?}");
    }

    #[test]
    fn asinh_agrees_with_std() {
        for a in [0.0, 1e-12, -3e-5, 0.7, -2.5, 40.0, 1e6] {
            let s = (1.0f64 + a * a).sqrt();
            assert!(
                (asinh(a, s) - f64::asinh(a)).abs() <= 1e-15 * (1.0 + f64::asinh(a).abs()),
                "{a}"
            );
        }
    }

    #[test]
    fn the_rigs_spans_take_the_fast_path() {
        // Around the default site (Δz ≈ 5 m, Δr ≈ 2.3 m), slack and taut, 1 mm moves. (Within
        // 0.1 % of straight the tension is so sensitive that it may fall back to the full solve.)
        for slack in [0.01, 0.05, 0.2, -0.0005] {
            let span = Span {
                dr_m: 2.3,
                dz_m: 5.0,
                length_m: 2.3f64.hypot(5.0) * (1.0 + slack),
            };
            let before = solve(&span, &PROPS).unwrap();
            let moved = Span {
                dr_m: 2.3007,
                dz_m: 4.999,
                length_m: span.length_m + 0.001,
            };
            let stepped =
                newton_step(&moved, &PROPS, &before).unwrap_or_else(|| panic!("fast path {slack}"));
            assert!(
                close(&stepped, &solve(&moved, &PROPS).unwrap(), 1e-9),
                "{slack}"
            );
        }
    }

    proptest! {
        /// Slack to taut spans, moved by up to 1 mm each way and 1 mm of length (one 1 ms
        /// sub-step at the mechanism's and the spool's top speeds): when the step is trusted it
        /// agrees with the full solve to 1e-7 of the tension, 1e-7 rad and 1e-7 m (sensor noise
        /// is 1e-2 of the tension and 1e-2 rad; the plant solves exactly at every tick anyway).
        #[test]
        fn a_small_move_agrees_with_the_full_solve(
            dz in 2.0..8.0f64, ratio in 0.2..1.2f64, slack in -0.002..0.3f64,
            ddr in -0.001..0.001f64, ddz in -0.001..0.001f64, dl in -0.001..0.001f64,
        ) {
            let dr = ratio * dz;
            let span = Span { dr_m: dr, dz_m: dz, length_m: dr.hypot(dz) * (1.0 + slack) };
            let before = solve(&span, &PROPS).unwrap();
            let moved = Span { dr_m: dr + ddr, dz_m: dz + ddz, length_m: span.length_m + dl };
            let exact = solve(&moved, &PROPS).unwrap();
            let stepped = newton_step(&moved, &PROPS, &before);
            if let Some(stepped) = stepped {
                prop_assert!(close(&stepped, &exact, 1e-7), "{stepped:?} vs {exact:?}");
            }
        }
    }
}
