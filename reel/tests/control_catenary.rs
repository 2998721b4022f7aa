//! The catenary and taut controllers: signs, the low-pass, holds, configuration, and a closed loop
//! on a first-order spool model.

use proptest::prelude::*;
use reel::control::{
    CatenaryController, CatenaryParams, ControlInput, GainStage, HoldReason, SpoolCommand,
    TautParams, paper_reference_length_m,
};

fn volts(c: SpoolCommand) -> f64 {
    match c {
        SpoolCommand::Voltage { volts } => volts,
        other => panic!("{other:?}"),
    }
}

fn input(dz_m: f64, dz_dot_mps: f64, length_m: f64) -> ControlInput {
    ControlInput {
        dz_m,
        dz_dot_mps,
        dr_m: 2.3,
        length_m,
        spool_speed_mps: 0.0,
    }
}

#[test]
fn first_tick_is_proportional_and_pays_out_when_too_short() {
    // Explicit gains: this test pins the mechanism (stage selection, P on the error, sign), not
    // the tuned defaults, which docs/controller.md may change again.
    let stage = |min_speed_mps, kp_v_per_m, kd_v_s_per_m| GainStage {
        min_speed_mps,
        kp_v_per_m,
        kd_v_s_per_m,
    };
    let p = CatenaryParams {
        feedforward_v_per_mps: 0.0,
        gains: vec![
            stage(0.0, 120.0, 2.0),
            stage(0.3, 200.0, 3.0),
            stage(0.6, 250.0, 4.0),
        ],
        ..CatenaryParams::default()
    };
    let mut c = CatenaryController::new(&p).unwrap();
    let l_ref = paper_reference_length_m(2.3, 5.0).unwrap();
    let out = c.step(&input(5.0, 1.0, l_ref - 0.01));
    assert_eq!(out.reference_length_m, l_ref);
    assert_eq!(out.commanded_length_m, l_ref);
    assert!((out.length_error_m - 0.01).abs() < 1e-12);
    assert_eq!(out.alpha, 1.0);
    assert!(!out.low_pass_active);
    assert_eq!(out.kp, 250.0); // |Δż| = 1 m/s: the top stage
    assert!((volts(out.command) - 2.5).abs() < 1e-9);
    let out = c.step(&input(5.0, 1.0, l_ref + 0.01));
    assert!(volts(out.command) < 0.0, "too long: reel in");
    assert!((out.length_error_m + 0.01).abs() < 1e-12);
}

#[test]
fn low_pass_follows_eq_1_at_low_speed() {
    let mut c = CatenaryController::new(&CatenaryParams::default()).unwrap();
    let l0 = c.step(&input(5.0, 0.05, 5.5)).commanded_length_m;
    let l_ref = paper_reference_length_m(2.3, 6.0).unwrap();
    let out = c.step(&input(6.0, 0.05, 5.5));
    assert!(out.low_pass_active);
    assert_eq!(out.alpha, 0.2);
    assert_eq!(out.low_pass_threshold_mps, 0.1);
    assert!((out.commanded_length_m - (0.8 * l0 + 0.2 * l_ref)).abs() < 1e-12);
    // Speeding up past 0.1 m/s switches it off at once: the commanded length jumps to L_ref.
    let out = c.step(&input(6.0, 0.15, 5.5));
    assert!(!out.low_pass_active);
    assert_eq!(out.commanded_length_m, l_ref);
}

#[test]
fn saturates_at_max_voltage() {
    let mut c = CatenaryController::new(&CatenaryParams::default()).unwrap();
    let out = c.step(&input(5.0, 0.0, 1.0));
    assert_eq!(volts(out.command), 24.0);
    assert!(out.saturated);
}

#[test]
fn holds_on_bad_input() {
    let mut c = CatenaryController::new(&CatenaryParams::default()).unwrap();
    c.step(&input(5.0, 0.0, 5.5));
    let out = c.step(&input(f64::NAN, 0.0, 5.5));
    assert_eq!(out.hold, Some(HoldReason::NonFiniteInput));
    assert_eq!(volts(out.command), 0.0);
    assert!(out.reference_length_m.is_finite() && out.commanded_length_m.is_finite());
    let out = c.step(&input(-1.0, 0.0, 5.5));
    assert_eq!(out.hold, Some(HoldReason::ReferenceUndefined));
    assert_eq!(volts(out.command), 0.0);
    let out = c.step(&input(5.0, 0.0, 5.5));
    assert_eq!(out.hold, None);
}

#[test]
fn rejects_bad_parameters() {
    let d = CatenaryParams::default();
    let bad = |p: CatenaryParams| CatenaryController::new(&p).is_err();
    assert!(bad(CatenaryParams {
        rate_hz: 0.0,
        ..d.clone()
    }));
    assert!(bad(CatenaryParams {
        alpha_low_pass: 0.0,
        ..d.clone()
    }));
    assert!(bad(CatenaryParams {
        threshold_low_mps: 0.4,
        ..d.clone()
    }));
    assert!(bad(CatenaryParams {
        gains: vec![],
        ..d.clone()
    }));
    let mut g = d.gains.clone();
    g[0].min_speed_mps = 0.1;
    assert!(bad(CatenaryParams {
        gains: g,
        ..d.clone()
    }));
    let mut g = d.gains.clone();
    g[2].min_speed_mps = 0.2;
    assert!(bad(CatenaryParams {
        gains: g,
        ..d.clone()
    }));
    let mut g = d.gains.clone();
    g[1].kp_v_per_m = f64::NAN;
    assert!(bad(CatenaryParams { gains: g, ..d }));
}

#[test]
fn toml_configuration_with_defaults_and_unknown_keys_rejected() {
    let p: CatenaryParams = toml::from_str(
        "alpha_low_pass = 0.3\n[[gains]]\nmin_speed_mps = 0.0\nkp_v_per_m = 100.0\nkd_v_s_per_m = 1.0\n",
    )
    .unwrap();
    assert_eq!(p.alpha_low_pass, 0.3);
    assert_eq!(p.rate_hz, 50.0);
    assert_eq!(p.gains.len(), 1);
    assert!(toml::from_str::<CatenaryParams>("alpha = 0.3\n").is_err());
    let t: TautParams = toml::from_str("torque_nm = -1.0\n").unwrap();
    assert_eq!(t.torque_nm, -1.0);
    assert_eq!(t.speed_limit_mps, Some(1.0));
    assert!(toml::from_str::<TautParams>("torque = -1.0\n").is_err());
}

/// A first-order spool: line speed follows k_v·u with a 30 ms time constant, limited to ±1.047 m/s.
#[test]
fn closed_loop_tracks_a_heave_on_a_simple_spool() {
    let p = CatenaryParams::default();
    let mut c = CatenaryController::new(&p).unwrap();
    let dt = 1.0 / p.rate_hz;
    let k_v = 1.047 / 24.0;
    let tau = 0.03;
    let (mut length, mut speed) = (paper_reference_length_m(2.3, 5.0).unwrap(), 0.0);
    let w = std::f64::consts::TAU / 10.0;
    let (mut sum, mut n) = (0.0, 0);
    for k in 0..(60.0 / dt) as usize {
        let t = k as f64 * dt;
        let dz = 5.0 + 0.8 * (w * t).sin();
        let dz_dot = 0.8 * w * (w * t).cos();
        let out = c.step(&ControlInput {
            dz_m: dz,
            dz_dot_mps: dz_dot,
            dr_m: 2.3,
            length_m: length,
            spool_speed_mps: speed,
        });
        // Sub-step the motor at 1 ms.
        for _ in 0..20 {
            speed += (k_v * volts(out.command) - speed) * 0.001 / tau;
            speed = speed.clamp(-1.047, 1.047);
            length += speed * 0.001;
        }
        if t > 10.0 {
            let e = length - paper_reference_length_m(2.3, dz).unwrap();
            sum += e * e;
            n += 1;
        }
    }
    let rmse = (sum / n as f64).sqrt();
    eprintln!("closed-loop length RMSE against the model: {rmse:.4} m");
    assert!(rmse < 0.03, "RMSE {rmse}");
}

proptest! {
    #[test]
    fn output_is_always_finite_and_within_limits(
        steps in proptest::collection::vec(
            (-10.0f64..70.0, -5.0f64..5.0, -1.0f64..80.0, -5.0f64..120.0, any::<bool>()),
            1..60,
        )
    ) {
        let p = CatenaryParams::default();
        let mut c = CatenaryController::new(&p).unwrap();
        for (dz, dzdot, dr, len, poison) in steps {
            let dz = if poison { f64::NAN } else { dz };
            let out = c.step(&ControlInput { dz_m: dz, dz_dot_mps: dzdot, dr_m: dr, length_m: len, spool_speed_mps: 0.0 });
            let v = volts(out.command);
            prop_assert!(v.is_finite() && v.abs() <= p.max_voltage_v);
            prop_assert!(out.reference_length_m.is_finite());
            prop_assert!(out.commanded_length_m.is_finite());
            prop_assert!(out.length_error_m.is_finite());
            prop_assert!(out.alpha == 1.0 || out.alpha == p.alpha_low_pass);
        }
    }
}
