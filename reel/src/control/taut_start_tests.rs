use super::*;
use proptest::prelude::*;

/// The default rig's span at neutral (rig.toml: attachment 6.8 m, Δr/Δz = 0.46 at the bottom).
const NEUTRAL_DR_M: f64 = 2.173_685_532_148_918;
const NEUTRAL_DZ_M: f64 = 3.625_403_330_758_517;

fn tether() -> TetherProperties {
    TetherProperties::new(0.40, 1.0e5).unwrap()
}

fn start(dr_m: f64, dz_m: f64) -> TautStart {
    TautStart {
        dr_m,
        dz_m,
        drum_radius_m: 0.10,
        tether: tether(),
    }
}

fn params(torque_nm: f64) -> TautParams {
    TautParams {
        torque_nm,
        ..TautParams::default()
    }
}

/// The reel-exit tension of the span at `length_m`, from a fresh cold solve.
fn bottom_tension_n(s: &TautStart, length_m: f64) -> f64 {
    let span = Span {
        dr_m: s.dr_m,
        dz_m: s.dz_m,
        length_m,
    };
    tether::solve(&span, &s.tether).unwrap().tension_bottom_n
}

#[test]
fn static_tension_is_the_torque_over_the_drum_radius() {
    assert_eq!(params(-2.5).static_tension_n(0.10), 25.0);
    assert_eq!(params(-0.5).static_tension_n(0.25), 2.0);
}

#[test]
fn the_default_span_starts_at_the_static_tension_just_short_of_the_chord() {
    let s = start(NEUTRAL_DR_M, NEUTRAL_DZ_M);
    let p = params(-2.5);
    let e = taut_equilibrium(&s, &p).unwrap();
    // Pinned: the start tension is the torque's static tension (25 N) within 1e-8 N.
    assert!((e.solution.tension_bottom_n - 25.0).abs() < 1e-8, "{e:?}");
    assert!((bottom_tension_n(&s, e.length_m) - 25.0).abs() < 1e-8);
    assert_eq!(e.static_tension_n, 25.0);
    assert!((e.chord_m - NEUTRAL_DR_M.hypot(NEUTRAL_DZ_M)).abs() < 1e-15);
    // Independent check, the taut-string approximation: the stretched length is the chord plus
    // the sag's extra arc length (w⊥² c³ / 24 T², w⊥ the weight's component across the chord),
    // and the unstretched length that over (1 + T/EA) at the mean tension.
    let c = e.chord_m;
    let w = s.tether.weight_n_per_m;
    let mean_tension_n = 25.0 + 0.5 * w * NEUTRAL_DZ_M;
    let w_across = w * NEUTRAL_DR_M / c;
    let sag_arc_m = w_across.powi(2) * c.powi(3) / (24.0 * mean_tension_n.powi(2));
    let approx_m = (c + sag_arc_m) / (1.0 + mean_tension_n / s.tether.ea_n);
    assert!(
        (e.length_m - approx_m).abs() < 1e-6,
        "{} vs taut-string {approx_m}",
        e.length_m
    );
    assert!(e.length_m < c && c - e.length_m < 2e-3);
    // The tether leaves the reel upward, under the chord by the sag's end slope w⊥·c / 2T.
    let chord_angle_rad = NEUTRAL_DZ_M.atan2(NEUTRAL_DR_M);
    let sag_slope_rad = w_across * c / (2.0 * mean_tension_n);
    let below_rad = chord_angle_rad - e.solution.departure_angle_rad;
    assert!(
        (below_rad - sag_slope_rad).abs() < 1e-3,
        "{below_rad} vs {sag_slope_rad}"
    );
}

#[test]
fn a_weak_torque_starts_longer_than_the_chord() {
    let s = start(NEUTRAL_DR_M, NEUTRAL_DZ_M);
    let e = taut_equilibrium(&s, &params(-0.5)).unwrap();
    assert!((e.solution.tension_bottom_n - 5.0).abs() < 1e-8, "{e:?}");
    assert!(e.length_m > e.chord_m);
}

#[test]
fn a_stronger_torque_starts_shorter() {
    let s = start(NEUTRAL_DR_M, NEUTRAL_DZ_M);
    let lengths: Vec<f64> = [-0.5, -1.0, -2.0, -3.0]
        .iter()
        .map(|&t| taut_equilibrium(&s, &params(t)).unwrap().length_m)
        .collect();
    assert!(lengths.windows(2).all(|w| w[1] < w[0]), "{lengths:?}");
}

#[test]
fn a_vertical_span_is_the_straight_stretched_tether() {
    // Closed form: T_bottom = EA(Δz − L)/L − wL/2 for a straight vertical tether.
    let s = start(0.0, 4.0);
    let e = taut_equilibrium(&s, &params(-2.0)).unwrap();
    let l = e.length_m;
    let closed_form_n = 1.0e5 * (4.0 - l) / l - 0.5 * 0.40 * l;
    assert!((closed_form_n - 20.0).abs() < 1e-8, "{closed_form_n}");
}

#[test]
fn no_torque_or_bad_input_is_an_error() {
    let s = start(NEUTRAL_DR_M, NEUTRAL_DZ_M);
    match taut_equilibrium(&s, &params(0.0)) {
        Err(TautStartError::TooWeak {
            static_tension_n,
            least_tension_n,
        }) => assert!(static_tension_n == 0.0 && least_tension_n > 0.0),
        other => panic!("{other:?}"),
    }
    let bad_drum = TautStart {
        drum_radius_m: 0.0,
        ..s
    };
    assert!(matches!(
        taut_equilibrium(&bad_drum, &params(-1.0)),
        Err(TautStartError::Parameter(_))
    ));
    assert!(matches!(
        taut_equilibrium(&start(f64::NAN, 3.0), &params(-1.0)),
        Err(TautStartError::Tether(_))
    ));
    assert!(matches!(
        taut_equilibrium(&start(-1.0, 3.0), &params(-1.0)),
        Err(TautStartError::Tether(_))
    ));
    assert!(taut_equilibrium(&start(0.0, 0.0), &params(-1.0)).is_err());
    assert!(matches!(
        taut_equilibrium(&s, &params(0.5)),
        Err(TautStartError::Parameter(_))
    ));
}

#[test]
fn a_heavy_tether_on_a_long_span_can_be_too_heavy_for_a_weak_torque() {
    // 2 N/m over a 20 m span: hanging needs several N at the reel; 0.1 N·m holds 1 N.
    let s = TautStart {
        tether: TetherProperties::new(2.0, 1.0e5).unwrap(),
        ..start(15.0, 13.0)
    };
    match taut_equilibrium(&s, &params(-0.1)) {
        Err(TautStartError::TooWeak {
            static_tension_n,
            least_tension_n,
        }) => assert!(least_tension_n > static_tension_n, "{least_tension_n}"),
        other => panic!("{other:?}"),
    }
}

proptest! {
    #[test]
    fn the_start_tension_is_the_static_tension_or_none_exists(
        dr_m in 0.0..6.0f64,
        dz_m in -2.0..6.0f64,
        torque_nm in -3.0..-0.05f64,
        weight_n_per_m in 0.05..1.5f64,
        ea_n in 1.0e3..1.0e6f64,
    ) {
        prop_assume!(dr_m.hypot(dz_m) > 0.3);
        let s = TautStart {
            dr_m,
            dz_m,
            drum_radius_m: 0.10,
            tether: TetherProperties::new(weight_n_per_m, ea_n).unwrap(),
        };
        let p = params(torque_nm);
        let target_n = p.static_tension_n(0.10);
        match taut_equilibrium(&s, &p) {
            Ok(e) => {
                let t = bottom_tension_n(&s, e.length_m);
                prop_assert!((t - target_n).abs() <= 1e-8 * target_n.max(1.0), "{t} vs {target_n}");
                prop_assert!(e.length_m.is_finite() && e.length_m > 0.0);
                // On the taut branch: a little shorter is tighter.
                prop_assert!(bottom_tension_n(&s, e.length_m * (1.0 - 1e-4)) > t);
            }
            Err(TautStartError::TooWeak { static_tension_n, least_tension_n }) => {
                prop_assert!(least_tension_n > static_tension_n);
                prop_assert!(bottom_tension_n(&s, s.dr_m.hypot(s.dz_m)) > static_tension_n);
            }
            Err(other) => prop_assert!(false, "{other}"),
        }
    }
}
