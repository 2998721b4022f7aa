//! Tests of the mechanism against its own constraints, symmetry, the default workspace box, and
//! the IK ∘ FK round trip (property tests).

use std::path::Path;

use nalgebra::Vector3;
use proptest::prelude::*;

use super::*;
use crate::profile::{Profile, ProfileSample};

/// The paper's heave-pitch-roll box: heave ±1.1 m, pitch ±18.1°, roll ±21.8°.
pub(crate) const BOX_HEAVE_M: f64 = 1.1;
pub(crate) const BOX_PITCH_DEG: f64 = 18.1;
pub(crate) const BOX_ROLL_DEG: f64 = 21.8;

pub(crate) fn default_mechanism() -> Mechanism {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../profiles/rig.toml");
    let cfg = crate::rigfile::RigConfig::load(&path).unwrap();
    Mechanism::new(&cfg.mechanism).unwrap()
}

fn target(heave_m: f64, pitch_deg: f64, roll_deg: f64) -> PlatformTarget {
    PlatformTarget {
        heave_m,
        pitch_rad: pitch_deg.to_radians(),
        roll_rad: roll_deg.to_radians(),
    }
}

/// Both constraints of every leg, recomputed from the solution's pose alone.
fn max_constraint_residual(mech: &Mechanism, sol: &IkSolution) -> f64 {
    let rot = sol.pose.rotation();
    let cfg = mech.config();
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        let (ps, pc) = cfg.platform_joint_angle_deg[i].to_radians().sin_cos();
        let b = sol.pose.to_world(&Vector3::new(
            cfg.platform_radius_m * pc,
            cfg.platform_radius_m * ps,
            0.0,
        ));
        let u = rot * Vector3::new(-ps, pc, 0.0);
        let [rx, ry] = mech.rail_xy_m()[i];
        let s = Vector3::new(rx, ry, sol.sliders_m[i]);
        worst = worst.max(((s - b).norm() - mech.link_length_m()).abs());
        worst = worst.max((s - b).dot(&u).abs());
        worst = worst.max((b - sol.platform_joint_m[i]).norm());
        worst = worst.max((s - sol.slider_joint_m[i]).norm());
    }
    worst
}

fn grid(n: usize, half: f64) -> impl Iterator<Item = f64> + Clone {
    (0..n).map(move |k| -half + 2.0 * half * k as f64 / (n - 1) as f64)
}

/// Every pose of an n³ grid over the box scaled by `scale` is reachable.
fn box_reachable(
    mech: &Mechanism,
    heave_m: f64,
    pitch_deg: f64,
    roll_deg: f64,
    n: usize,
) -> Result<(), String> {
    for h in grid(n, heave_m) {
        for p in grid(n, pitch_deg) {
            for r in grid(n, roll_deg) {
                mech.inverse(&target(h, p, r))
                    .map_err(|e| format!("heave {h} pitch {p} roll {r}: {e}"))?;
            }
        }
    }
    Ok(())
}

#[test]
fn pure_heave_gives_equal_sliders_and_no_parasitic_motion() {
    let mech = default_mechanism();
    for heave in [-1.1, -0.5, 0.0, 0.3, 1.1] {
        let sol = mech.inverse(&target(heave, 0.0, 0.0)).unwrap();
        let h = sol.sliders_m;
        assert!(
            (h[0] - h[1]).abs() < 1e-12 && (h[0] - h[2]).abs() < 1e-12,
            "{h:?}"
        );
        assert!(
            sol.pose.x_m.abs() < 1e-12
                && sol.pose.y_m.abs() < 1e-12
                && sol.pose.yaw_rad.abs() < 1e-12
        );
        assert!((sol.pose.z_m - mech.neutral_height_m() - heave).abs() < 1e-12);
        // Sliders move one for one with the platform under pure heave.
        assert!((h[0] - mech.neutral_sliders_m()[0] - heave).abs() < 1e-12);
    }
}

#[test]
fn neutral_sliders_sit_mid_travel() {
    let mech = default_mechanism();
    let l = mech.limits();
    let mid = 0.5 * (l.travel_min_m + l.travel_max_m);
    for h in mech.neutral_sliders_m() {
        assert!((h - mid).abs() < 1e-12, "{h} vs {mid}");
    }
    // Below branch: sliders below the platform.
    assert!(mech.neutral_height_m() > mid);
}

#[test]
fn pitch_is_symmetric_between_rails_two_and_three() {
    // Pure pitch (about y) is symmetric under the mirror y → −y, which swaps rails 2 and 3.
    let mech = default_mechanism();
    let sol = mech.inverse(&target(0.2, 12.0, 0.0)).unwrap();
    assert!(
        (sol.sliders_m[1] - sol.sliders_m[2]).abs() < 1e-12,
        "{:?}",
        sol.sliders_m
    );
    assert!(sol.pose.y_m.abs() < 1e-12 && sol.pose.yaw_rad.abs() < 1e-12);
    // Positive pitch lowers the +x side: rail 1 slider goes down.
    assert!(sol.sliders_m[0] < sol.sliders_m[1]);
    // Mirror pose: roll r ↔ −r swaps rails 2 and 3 and flips y and yaw.
    let a = mech.inverse(&target(0.1, 5.0, 9.0)).unwrap();
    let b = mech.inverse(&target(0.1, 5.0, -9.0)).unwrap();
    assert!((a.sliders_m[0] - b.sliders_m[0]).abs() < 1e-12);
    assert!((a.sliders_m[1] - b.sliders_m[2]).abs() < 1e-12);
    assert!((a.pose.x_m - b.pose.x_m).abs() < 1e-12 && (a.pose.y_m + b.pose.y_m).abs() < 1e-12);
    assert!((a.pose.yaw_rad + b.pose.yaw_rad).abs() < 1e-12);
}

#[test]
fn ik_satisfies_every_constraint() {
    let mech = default_mechanism();
    for (h, p, r) in [
        (0.0, 0.0, 0.0),
        (1.1, 18.1, 21.8),
        (-1.1, -18.1, 21.8),
        (0.4, -10.0, -5.0),
    ] {
        let sol = mech.inverse(&target(h, p, r)).unwrap();
        let res = max_constraint_residual(&mech, &sol);
        assert!(res < 1e-12, "{h} {p} {r}: residual {res}");
        for i in 0..3 {
            assert!((sol.revolute_axis[i].norm() - 1.0).abs() < 1e-12);
        }
    }
}

#[test]
fn default_geometry_reaches_the_box_with_margin() {
    let mech = default_mechanism();
    // The paper's box itself, finely.
    box_reachable(&mech, BOX_HEAVE_M, BOX_PITCH_DEG, BOX_ROLL_DEG, 9).unwrap();
    // With margin: +0.1 m on heave, +10 % on the angles, together.
    box_reachable(
        &mech,
        BOX_HEAVE_M + 0.1,
        BOX_PITCH_DEG * 1.1,
        BOX_ROLL_DEG * 1.1,
        5,
    )
    .unwrap();
}

#[test]
fn a_slider_past_its_travel_is_reported_with_the_amount() {
    let mech = default_mechanism();
    let l = *mech.limits();
    let above = l.travel_max_m - mech.neutral_sliders_m()[0] + 0.05;
    match mech.inverse(&target(above, 0.0, 0.0)) {
        Err(PsrError::Limit(v)) => {
            assert_eq!(v.kind, LimitKind::TravelMax);
            assert_eq!(v.leg, 1);
            assert!((v.excess() - 0.05).abs() < 1e-9, "{v}");
            assert!(v.to_string().contains("0.0500 m"), "{v}");
        }
        other => panic!("expected a travel violation, got {other:?}"),
    }
    let below = l.travel_min_m - mech.neutral_sliders_m()[0] - 0.02;
    let err = mech.inverse(&target(below, 0.0, 0.0)).unwrap_err();
    assert!(
        matches!(
            err,
            PsrError::Limit(Violation {
                kind: LimitKind::TravelMin,
                ..
            })
        ),
        "{err}"
    );
    // All three sliders pass their travel together.
    let sol = mech
        .inverse_unchecked(&target(below, 0.0, 0.0), None)
        .unwrap();
    let v = mech.workspace_violations(&sol);
    assert_eq!(
        v.iter().filter(|v| v.kind == LimitKind::TravelMin).count(),
        3,
        "{v:?}"
    );
}

#[test]
fn joint_angle_limits_are_checked() {
    let mut cfg = default_mechanism().config().clone();
    cfg.limits.s_joint_max_deg = 10.0;
    let mech = Mechanism::new(&cfg).unwrap();
    let err = mech.inverse(&target(0.0, 0.0, 0.0)).unwrap_err();
    let PsrError::Limit(v) = err else {
        panic!("{err}")
    };
    assert_eq!(v.kind, LimitKind::SJointMax);
    let gap = cfg.rail_radius_m - cfg.platform_radius_m;
    let neutral_angle = (gap / cfg.link_length_m).asin();
    assert!(
        (v.value - neutral_angle).abs() < 1e-12
            && (v.excess() - (neutral_angle - 10f64.to_radians())).abs() < 1e-12
    );

    // At neutral the R angle equals the S angle (platform level).
    let mech = default_mechanism();
    let sol = mech
        .inverse_unchecked(&target(0.0, 0.0, 0.0), None)
        .unwrap();
    assert!((sol.r_joint_angle_rad[0] - neutral_angle).abs() < 1e-12);
    // Put the R limit 0.01 rad below the largest R angle of a tilted pose.
    let tilted = target(0.0, 15.0, 10.0);
    let sol = mech.inverse_unchecked(&tilted, None).unwrap();
    let largest = sol
        .r_joint_angle_rad
        .iter()
        .copied()
        .fold(f64::MIN, f64::max);
    let mut cfg = mech.config().clone();
    cfg.limits.r_joint_max_deg = (largest - 0.01).to_degrees();
    let err = Mechanism::new(&cfg).unwrap().inverse(&tilted).unwrap_err();
    let PsrError::Limit(v) = err else {
        panic!("{err}")
    };
    assert_eq!(v.kind, LimitKind::RJointMax);
    assert!((v.excess() - 0.01).abs() < 1e-9, "{v}");
    assert!(v.to_string().contains("0.5730°"), "{v}");
}

#[test]
fn unreachable_geometry_is_an_error_not_a_panic() {
    let mech = default_mechanism();
    let err = mech
        .inverse_unchecked(&target(0.0, 85.0, 0.0), None)
        .unwrap_err();
    assert!(
        matches!(
            err,
            PsrError::LinkCannotReach { .. } | PsrError::NoConvergence { .. }
        ),
        "{err}"
    );
    let err = mech.inverse(&target(f64::NAN, 0.0, 0.0)).unwrap_err();
    assert!(matches!(err, PsrError::NonFinite { .. }));
    assert!(mech.forward([f64::INFINITY, 1.0, 1.0], None).is_err());
}

#[test]
fn mast_and_reel_exit_follow_the_platform_and_slider_one() {
    let mech = default_mechanism();
    let cfg = mech.config();
    let mast = mech.mast_top_world_m(1.5);
    assert!((mast - Vector3::new(cfg.rail_radius_m, 0.0, 1.5 + cfg.mast_height_m)).norm() < 1e-12);
    let pose = mech.neutral_pose();
    let exit = mech.reel_exit_world_m(&pose);
    let [ex, ey, ez] = cfg.reel_exit_platform_m;
    assert!((exit - Vector3::new(ex, ey, mech.neutral_height_m() + ez)).norm() < 1e-12);
    // Pitching by +90° about y carries platform +z to world +x.
    let tilted = Pose {
        pitch_rad: std::f64::consts::FRAC_PI_2,
        ..pose
    };
    let exit = mech.reel_exit_world_m(&tilted);
    assert!(
        (exit - Vector3::new(ez, ey, mech.neutral_height_m() - ex)).norm() < 1e-12,
        "{exit}"
    );
}

fn profile_of(samples: &[(f64, f64, f64, f64)]) -> Profile {
    Profile {
        metadata: vec![],
        samples: samples
            .iter()
            .map(|&(t_s, heave_m, p, r)| ProfileSample {
                t_s,
                heave_m,
                pitch_rad: p.to_radians(),
                roll_rad: r.to_radians(),
            })
            .collect(),
    }
}

#[test]
fn a_slow_profile_inside_the_box_is_feasible() {
    let mech = default_mechanism();
    let samples: Vec<_> = (0..=600)
        .map(|k| {
            let t = k as f64 * 0.1;
            let w = 2.0 * std::f64::consts::PI / 20.0;
            (
                t,
                1.0 * (w * t).sin(),
                15.0 * (w * t).cos(),
                20.0 * (1.3 * w * t).sin(),
            )
        })
        .collect();
    let check = check_profile(&mech, &profile_of(&samples));
    assert!(check.is_feasible(), "{:?}", check.runs);
    assert_eq!(check.setpoints, 6001);
    assert!(check.extremes.speed_max_mps[0] > 0.1);
}

#[test]
fn a_profile_past_travel_and_too_fast_is_reported_in_runs() {
    let mech = default_mechanism();
    let top = mech.limits().travel_max_m - mech.neutral_sliders_m()[0];
    // Rest, a jump (speed, acceleration), a plateau 0.1 m past the top for 1 s, back down slowly.
    let samples = [
        (0.0, 0.0, 0.0, 0.0),
        (1.0, 0.0, 0.0, 0.0),
        (1.01, 0.3, 0.0, 0.0),
        (2.0, top + 0.1, 0.0, 0.0),
        (3.0, top + 0.1, 0.0, 0.0),
        (10.0, 0.0, 0.0, 0.0),
    ];
    let check = check_profile(&mech, &profile_of(&samples));
    assert!(!check.is_feasible());
    let first = &check.runs[0];
    assert!(
        (first.first_t_s - 1.01).abs() < 1e-9 || (first.first_t_s - 1.0).abs() < 1e-9,
        "{first:?}"
    );
    assert!(
        matches!(first.first.kind, LimitKind::SpeedMax | LimitKind::AccelMax),
        "{first:?}"
    );
    let travel: Vec<_> = check
        .runs
        .iter()
        .filter(|r| r.first.kind == LimitKind::TravelMax)
        .collect();
    assert_eq!(travel.len(), 3, "one run per slider: {travel:?}");
    for r in travel {
        assert!((r.worst.excess() - 0.1).abs() < 1e-9, "{r:?}");
        assert!(r.last_t_s >= 3.0 - 1e-9 && r.first_t_s < 2.0, "{r:?}");
        assert!(r.count > 100, "grouped, not one entry per setpoint: {r:?}");
    }
    // Runs are in order of their first time.
    assert!(
        check
            .runs
            .windows(2)
            .all(|w| w[0].first_t_s <= w[1].first_t_s)
    );
}

/// IK, then FK from the IK sliders (from `guess`, or FK's own guess), then IK again.
fn round_trip(mech: &Mechanism, t: &PlatformTarget, guess: Option<&Pose>) {
    let sol = mech.inverse(t).unwrap();
    assert!(max_constraint_residual(mech, &sol) < 1e-11);
    let pose = mech.forward(sol.sliders_m, guess).unwrap();
    let p = sol.pose;
    for (a, b, what) in [
        (pose.x_m, p.x_m, "x"),
        (pose.y_m, p.y_m, "y"),
        (pose.z_m, p.z_m, "z"),
        (pose.roll_rad, p.roll_rad, "roll"),
        (pose.pitch_rad, p.pitch_rad, "pitch"),
        (pose.yaw_rad, p.yaw_rad, "yaw"),
    ] {
        assert!((a - b).abs() < 1e-9, "{what}: FK {a} vs IK {b} for {t:?}");
    }
    let back = PlatformTarget {
        heave_m: pose.z_m - mech.neutral_height_m(),
        pitch_rad: pose.pitch_rad,
        roll_rad: pose.roll_rad,
    };
    let again = mech.inverse(&back).unwrap();
    for i in 0..3 {
        assert!((again.sliders_m[i] - sol.sliders_m[i]).abs() < 1e-9);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn ik_then_fk_round_trips(h in -BOX_HEAVE_M..BOX_HEAVE_M, p in -BOX_PITCH_DEG..BOX_PITCH_DEG, r in -BOX_ROLL_DEG..BOX_ROLL_DEG) {
        let mech = default_mechanism();
        round_trip(&mech, &target(h, p, r), None);
    }

    #[test]
    fn fk_from_the_previous_pose_round_trips(h in -BOX_HEAVE_M..BOX_HEAVE_M, p in -BOX_PITCH_DEG..BOX_PITCH_DEG, r in -BOX_ROLL_DEG..BOX_ROLL_DEG, dh in -0.05..0.05f64, da in -1.0..1.0f64) {
        // The previous setpoint of a 100 Hz stream is at most a few cm and about a degree away.
        let mech = default_mechanism();
        let previous = mech.inverse_unchecked(&target(h + dh, p + da, r - da), None).unwrap().pose;
        round_trip(&mech, &target(h, p, r), Some(&previous));
    }

    #[test]
    fn warm_and_cold_starts_agree(h in -1.0..1.0f64, p in -15.0..15.0f64, r in -20.0..20.0f64, dp in -1.0..1.0f64) {
        let mech = default_mechanism();
        let prev = mech.inverse(&target(h, p + dp, r - dp)).unwrap();
        let warm = mech.inverse_from(&target(h, p, r), &prev.pose).unwrap();
        let cold = mech.inverse(&target(h, p, r)).unwrap();
        for i in 0..3 {
            prop_assert!((warm.sliders_m[i] - cold.sliders_m[i]).abs() < 1e-11);
        }
    }
}

/// Prints the reachable limits and the parasitic motion over the box (run with --nocapture);
/// docs/mechanism.md quotes its output.
#[test]
fn workspace_report() {
    let mech = default_mechanism();
    let n = 11;
    let mut worst = [0.0f64; 3];
    let mut worst_at = [(0.0, 0.0, 0.0); 3];
    let (mut s_max, mut r_min, mut r_max, mut h_min, mut h_max) =
        (0.0f64, f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for h in grid(n, BOX_HEAVE_M) {
        for p in grid(n, BOX_PITCH_DEG) {
            for r in grid(n, BOX_ROLL_DEG) {
                let sol = mech.inverse(&target(h, p, r)).unwrap();
                let par = [
                    sol.pose.x_m.abs(),
                    sol.pose.y_m.abs(),
                    sol.pose.yaw_rad.abs(),
                ];
                for i in 0..3 {
                    if par[i] > worst[i] {
                        worst[i] = par[i];
                        worst_at[i] = (h, p, r);
                    }
                    s_max = s_max.max(sol.s_joint_angle_rad[i]);
                    r_min = r_min.min(sol.r_joint_angle_rad[i]);
                    r_max = r_max.max(sol.r_joint_angle_rad[i]);
                    h_min = h_min.min(sol.sliders_m[i]);
                    h_max = h_max.max(sol.sliders_m[i]);
                }
            }
        }
    }
    println!(
        "neutral height {:.4} m, neutral sliders {:.4} m",
        mech.neutral_height_m(),
        mech.neutral_sliders_m()[0]
    );
    println!(
        "over the box ({n}^3 grid): |x| ≤ {:.4} m at {:?}, |y| ≤ {:.4} m at {:?}, |yaw| ≤ {:.4}° at {:?}",
        worst[0],
        worst_at[0],
        worst[1],
        worst_at[1],
        worst[2].to_degrees(),
        worst_at[2]
    );
    println!(
        "sliders {h_min:.4} … {h_max:.4} m; S ≤ {:.2}°; R {:.2}° … {:.2}°",
        s_max.to_degrees(),
        r_min.to_degrees(),
        r_max.to_degrees()
    );
    // Largest uniform scale of the whole box, and each axis alone with the other two at the box's
    // extremes (all four corners of the other two).
    let scale = 2.0
        * bisect(|s| {
            box_reachable(
                &mech,
                BOX_HEAVE_M * 2.0 * s,
                BOX_PITCH_DEG * 2.0 * s,
                BOX_ROLL_DEG * 2.0 * s,
                7,
            )
            .is_ok()
        });
    println!("whole box scales by {scale:.3}");
    let heave =
        bisect(|s| box_reachable(&mech, s * 3.0, BOX_PITCH_DEG, BOX_ROLL_DEG, 3).is_ok()) * 3.0;
    let pitch =
        bisect(|s| box_reachable(&mech, BOX_HEAVE_M, s * 60.0, BOX_ROLL_DEG, 3).is_ok()) * 60.0;
    let roll =
        bisect(|s| box_reachable(&mech, BOX_HEAVE_M, BOX_PITCH_DEG, s * 60.0, 3).is_ok()) * 60.0;
    println!(
        "with the other two at the box corners: heave ±{heave:.3} m, pitch ±{pitch:.2}°, roll ±{roll:.2}°"
    );
    let heave0 = bisect(|s| box_reachable(&mech, s * 3.0, 0.0, 0.0, 3).is_ok()) * 3.0;
    let pitch0 = bisect(|s| {
        mech.inverse(&target(0.0, s * 60.0, 0.0)).is_ok()
            && mech.inverse(&target(0.0, -s * 60.0, 0.0)).is_ok()
    }) * 60.0;
    let roll0 = bisect(|s| {
        mech.inverse(&target(0.0, 0.0, s * 60.0)).is_ok()
            && mech.inverse(&target(0.0, 0.0, -s * 60.0)).is_ok()
    }) * 60.0;
    println!("each alone: heave ±{heave0:.3} m, pitch ±{pitch0:.2}°, roll ±{roll0:.2}°");
    assert!(scale > 1.0);
}

/// The largest s in [0, 1] for which `ok(s)` holds, assuming ok is monotone (NaN if not even 0).
fn bisect(ok: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    if ok(hi) {
        return hi;
    }
    if !ok(lo) {
        return f64::NAN;
    }
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) { lo = mid } else { hi = mid }
    }
    lo
}

#[test]
fn neutral_height_matches_the_hand_calculation() {
    // Symmetric geometry, level platform: each link spans the radial gap R_rail − r_p, so the
    // platform sits √(L² − gap²) above the sliders, which sit mid-travel.
    let mech = default_mechanism();
    let c = mech.config();
    let gap = c.rail_radius_m - c.platform_radius_m;
    let mid = 0.5 * (c.limits.travel_min_m + c.limits.travel_max_m);
    let expected = mid + (c.link_length_m.powi(2) - gap * gap).sqrt();
    assert!((mech.neutral_height_m() - expected).abs() < 1e-12);
}

/// A measured, slightly asymmetric geometry on the given branch.
fn asymmetric(branch: SliderBranch) -> Mechanism {
    let mut cfg = default_mechanism().config().clone();
    cfg.rail_angle_deg = [0.8, 121.5, 238.7];
    cfg.platform_joint_angle_deg = [-0.5, 120.4, 240.9];
    cfg.slider_branch = branch;
    Mechanism::new(&cfg).unwrap()
}

#[test]
fn above_branch_puts_sliders_above_the_platform() {
    let mech = asymmetric(SliderBranch::Above);
    let sol = mech.inverse(&target(0.3, 8.0, -12.0)).unwrap();
    for i in 0..3 {
        assert!(sol.slider_joint_m[i].z > sol.platform_joint_m[i].z);
    }
    assert!(max_constraint_residual(&mech, &sol) < 1e-11);
    let l = mech.limits();
    let mean = mech.neutral_sliders_m().iter().sum::<f64>() / 3.0;
    assert!((mean - 0.5 * (l.travel_min_m + l.travel_max_m)).abs() < 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn measured_asymmetric_geometry_round_trips_on_both_branches(h in -1.0..1.0f64, p in -16.0..16.0f64, r in -20.0..20.0f64, above in proptest::bool::ANY) {
        let mech = asymmetric(if above { SliderBranch::Above } else { SliderBranch::Below });
        round_trip(&mech, &target(h, p, r), None);
    }
}
