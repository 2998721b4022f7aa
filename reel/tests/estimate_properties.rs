//! Property tests: the filter stays finite and symmetric on any finite input, the dGPS gate never
//! panics and accounts for every message, the first-order hold is exact on lines.

use proptest::prelude::*;
use reel::estimate::{
    DgpsGate, FirstOrderHold, GateDecision, GateParams, KalmanSigmas, RelativeAltitudeFilter,
};

proptest! {
    #[test]
    fn filter_stays_finite_and_symmetric(
        steps in proptest::collection::vec(
            (proptest::option::of(-100.0f64..100.0), -50.0f64..50.0, -50.0f64..50.0),
            1..400,
        ),
        scale in proptest::collection::vec(1e-6f64..1e3, 8),
    ) {
        let sigmas = KalmanSigmas::from_array([
            scale[0], scale[1], scale[2], scale[3], scale[4], scale[5], scale[6], scale[7],
        ]);
        let mut f = RelativeAltitudeFilter::new(&sigmas, 0.01, 1.0).unwrap();
        for (dgps, a1, a2) in steps {
            let e = f.step(dgps, a1, a2);
            for v in [e.dz_m, e.dz_dot_mps, e.dz_ddot_mps2, e.mu1_mps2, e.mu2_mps2] {
                prop_assert!(v.is_finite());
            }
        }
        let p = f.covariance();
        for (i, row) in p.iter().enumerate() {
            prop_assert!(row[i] > 0.0);
            for (j, value) in row.iter().enumerate() {
                prop_assert_eq!(value.to_bits(), p[j][i].to_bits());
            }
        }
    }

    #[test]
    fn gate_accounts_for_every_message(
        messages in proptest::collection::vec(
            (-1.0f64..1e4, any::<u32>(), proptest::num::f64::ANY),
            0..300,
        ),
        tolerance in 0.0f64..1.0,
        jump in 0.0f64..5.0,
        reanchor in 0u32..10,
    ) {
        let mut g = DgpsGate::new(GateParams {
            time_tolerance_s: tolerance,
            max_jump_m: jump,
            reanchor_after: reanchor,
        });
        for (t, itow, dz) in &messages {
            let d = g.check(*t, *itow, *dz);
            prop_assert_eq!(g.last_decision(), Some(d));
            if !dz.is_finite() {
                prop_assert_eq!(d, GateDecision::Invalid);
            }
        }
        let c = g.counters();
        prop_assert_eq!(c.accepted + c.dropped(), messages.len() as u64);
    }

    #[test]
    fn first_order_hold_is_exact_on_a_line(
        slope in -3.0f64..3.0,
        offset in -10.0f64..10.0,
        times in proptest::collection::vec(0.01f64..1.0, 2..30),
        ahead in 0.0f64..1.0,
    ) {
        let mut h = FirstOrderHold::new();
        let mut t = 0.0;
        for dt in times {
            t += dt;
            h.update(t, offset + slope * t);
        }
        let want = offset + slope * (t + ahead);
        prop_assert!((h.estimate(t + ahead).unwrap() - want).abs() < 1e-9);
    }
}
