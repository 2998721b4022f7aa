//! Property tests of `reel::tether`: over random feasible spans (slack and stretched), the
//! solution's forces, integrated numerically along the tether (adaptive Simpson, independent of
//! the closed forms), reproduce the end point; force balance holds; outputs are finite and
//! continuous in the inputs; the warm start agrees with the cold one.

use proptest::prelude::*;
use reel::tether::{self, CatenarySolution, Span, TetherProperties};

/// Adaptive Simpson quadrature of `f` over [a, b] to absolute tolerance `tol`.
fn integrate(f: &dyn Fn(f64) -> [f64; 3], a: f64, b: f64, tol: f64) -> [f64; 3] {
    fn simpson(fa: [f64; 3], fm: [f64; 3], fb: [f64; 3], h: f64) -> [f64; 3] {
        [0, 1, 2].map(|i| h / 6.0 * (fa[i] + 4.0 * fm[i] + fb[i]))
    }
    #[allow(clippy::too_many_arguments)]
    fn recurse(
        f: &dyn Fn(f64) -> [f64; 3],
        a: f64,
        b: f64,
        fa: [f64; 3],
        fm: [f64; 3],
        fb: [f64; 3],
        whole: [f64; 3],
        tol: f64,
        depth: u32,
    ) -> [f64; 3] {
        let m = 0.5 * (a + b);
        let (lm, rm) = (f(0.5 * (a + m)), f(0.5 * (m + b)));
        let left = simpson(fa, lm, fm, m - a);
        let right = simpson(fm, rm, fb, b - m);
        let err = (0..3)
            .map(|i| (left[i] + right[i] - whole[i]).abs())
            .fold(0.0, f64::max);
        if depth == 0 || err <= 15.0 * tol {
            return [0, 1, 2].map(|i| left[i] + right[i] + (left[i] + right[i] - whole[i]) / 15.0);
        }
        let l = recurse(f, a, m, fa, lm, fm, left, tol / 2.0, depth - 1);
        let r = recurse(f, m, b, fm, rm, fb, right, tol / 2.0, depth - 1);
        [0, 1, 2].map(|i| l[i] + r[i])
    }
    let (fa, fm, fb) = (f(a), f(0.5 * (a + b)), f(b));
    recurse(f, a, b, fa, fm, fb, simpson(fa, fm, fb, b - a), tol, 40)
}

/// Integrates the tether's tangent (H, V(s))/T(s) times the stretch (1 + T/EA) over the
/// unstretched arc length: the end point (x, z) and the stretched length.
fn integrated_end(span: &Span, props: &TetherProperties, s: &CatenarySolution) -> [f64; 3] {
    let (h, va, w, ea) = (
        s.horizontal_tension_n,
        s.v_bottom_n,
        props.weight_n_per_m,
        props.ea_n,
    );
    let tangent = |arc: f64| {
        let v = va + w * arc;
        let t = h.hypot(v);
        let stretch = 1.0 + t / ea;
        [h / t * stretch, v / t * stretch, stretch]
    };
    let tol = 1e-12 * span.length_m;
    // Split at the lowest point (V = 0), where the tangent turns fastest.
    let fold = -va / w;
    if fold > 0.0 && fold < span.length_m {
        let a = integrate(&tangent, 0.0, fold, tol);
        let b = integrate(&tangent, fold, span.length_m, tol);
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    } else {
        integrate(&tangent, 0.0, span.length_m, tol)
    }
}

/// Random spans like the fixture's (Δz 1–60 m, Δr/Δz 0.05–1.6) with the tether between 0.97
/// and 2 times the chord (stretched when shorter), w 0.05–2 N/m, EA 1e3–1e9 N.
fn spans() -> impl Strategy<Value = (Span, TetherProperties)> {
    (
        1.0..60.0f64,
        0.05..1.6f64,
        0.97..2.0f64,
        0.05..2.0f64,
        3.0..9.0f64,
    )
        .prop_map(|(dz, ratio, slack, w, log_ea)| {
            let dr = ratio * dz;
            let span = Span {
                dr_m: dr,
                dz_m: dz,
                length_m: slack * dr.hypot(dz),
            };
            (
                span,
                TetherProperties {
                    weight_n_per_m: w,
                    ea_n: 10f64.powf(log_ea),
                },
            )
        })
}

fn outputs(s: &CatenarySolution) -> [f64; 8] {
    [
        s.horizontal_tension_n,
        s.v_top_n,
        s.v_bottom_n,
        s.tension_top_n,
        s.tension_bottom_n,
        s.arrival_angle_rad,
        s.departure_angle_rad,
        s.stretched_length_m,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn integrated_solution_reaches_the_uav((span, props) in spans()) {
        let s = tether::solve(&span, &props).unwrap();
        prop_assert!(outputs(&s).iter().all(|v| v.is_finite()), "{s:?}");
        prop_assert!(s.horizontal_tension_n > 0.0);
        let balance = s.v_top_n - s.v_bottom_n - props.weight_n_per_m * span.length_m;
        prop_assert!(balance.abs() <= 1e-12 * s.tension_top_n.max(1.0));
        let [x, z, stretched] = integrated_end(&span, &props, &s);
        let scale = span.length_m;
        prop_assert!((x - span.dr_m).abs() <= 1e-8 * scale, "x {x} vs {}", span.dr_m);
        prop_assert!((z - span.dz_m).abs() <= 1e-8 * scale, "z {z} vs {}", span.dz_m);
        prop_assert!((stretched - s.stretched_length_m).abs() <= 1e-8 * scale);
        let chord = span.dr_m.hypot(span.dz_m);
        prop_assert!(s.stretched_length_m >= chord * (1.0 - 1e-12));
    }

    /// A small change of any input changes the outputs about linearly (no jumps): the change for
    /// a step ε is half the change for 2ε, to within curvature and rounding.
    #[test]
    fn continuous_in_the_inputs((span, props) in spans(), which in 0usize..5) {
        let perturbed = |factor: f64| {
            let (mut sp, mut pr) = (span, props);
            let eps = 1e-7 * factor;
            match which {
                0 => sp.dr_m *= 1.0 + eps,
                1 => sp.dz_m *= 1.0 + eps,
                2 => sp.length_m *= 1.0 + eps,
                3 => pr.weight_n_per_m *= 1.0 + eps,
                _ => pr.ea_n *= 1.0 + eps,
            }
            outputs(&tether::solve(&sp, &pr).unwrap())
        };
        let (f0, f1, f2) = (perturbed(0.0), perturbed(1.0), perturbed(2.0));
        for i in 0..8 {
            let (d1, d2) = (f1[i] - f0[i], f2[i] - f0[i]);
            let floor = 1e-10 * f0[i].abs().max(f0[3].abs().max(1.0));
            prop_assert!((d1 - 0.5 * d2).abs() <= 0.05 * d2.abs() + floor,
                "output {i}: {} {} {}", f0[i], f1[i], f2[i]);
        }
    }

    #[test]
    fn warm_start_matches_cold_start((span, props) in spans(), nudge in -0.02..0.02f64) {
        let previous = Span { dz_m: span.dz_m * (1.0 + nudge), ..span };
        let guess = tether::solve(&previous, &props).unwrap();
        let cold = outputs(&tether::solve(&span, &props).unwrap());
        let warm = outputs(&tether::solve_near(&span, &props, &guess).unwrap());
        for i in 0..8 {
            prop_assert!((warm[i] - cold[i]).abs() <= 1e-9 * cold[i].abs().max(cold[3]));
        }
    }

    /// Any finite input gives a solution or a typed error, never a panic or a NaN; every valid
    /// input gives a solution (from very slack to very stretched, UAV above or below).
    #[test]
    fn any_finite_input_gives_finite_output_or_error(
        dr in -1.0..100.0f64, dz in -100.0..100.0f64, length in -1.0..1000.0f64,
        w in -0.1..3.0f64, log_ea in 0.0..10.0f64,
    ) {
        let span = Span { dr_m: dr, dz_m: dz, length_m: length };
        let props = TetherProperties { weight_n_per_m: w, ea_n: 10f64.powf(log_ea) };
        let valid = dr >= 0.0 && length > 0.0 && w > 0.0;
        match tether::solve(&span, &props) {
            Ok(s) => prop_assert!(outputs(&s).iter().all(|v| v.is_finite()), "{span:?} {props:?} {s:?}"),
            // For finite EA a solution always exists (the energy is convex and coercive).
            Err(e) => prop_assert!(!valid, "{span:?} {props:?}: {e}"),
        }
        if let Ok(a) = tether::inextensible_parameter_m(dr, dz, length) {
            prop_assert!(a.is_finite() && a > 0.0);
        }
    }
}
