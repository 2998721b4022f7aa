//! Benchmarks of the 3-PSR kinematics: IK per pose (cold and warm start), FK (cold, warm, and one
//! 1 ms sub-step of the plant from an extrapolated guess), and the check of a
//! 4-minute 100 Hz profile (24,000 setpoints). The `[cpu]` benchmarks report the thread's CPU
//! time, so that they compare across load on a shared machine.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "common/cpu_time.rs"]
mod cpu_time;
use cpu_time::cpu_time_of;
use rig::profile::{Profile, ProfileSample};
use rig::psr::{Mechanism, PlatformTarget, Pose, check_profile};
use rig::rigfile::RigConfig;

fn mechanism() -> Mechanism {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../profiles/rig.toml");
    RigConfig::load(&path).unwrap().mechanism(&path).unwrap()
}

/// A heave-pitch-roll motion inside the paper's box, sampled at `rate_hz` for `duration_s`.
fn hpr_profile(duration_s: f64, rate_hz: f64) -> Profile {
    let n = (duration_s * rate_hz) as usize;
    let samples = (0..=n)
        .map(|k| {
            let t_s = k as f64 / rate_hz;
            let w = 2.0 * std::f64::consts::PI / 9.0;
            ProfileSample {
                t_s,
                heave_m: 1.0 * (w * t_s).sin(),
                pitch_rad: 17f64.to_radians() * (1.3 * w * t_s).sin(),
                roll_rad: 20f64.to_radians() * (0.7 * w * t_s + 1.0).sin(),
            }
        })
        .collect();
    Profile {
        metadata: vec![],
        samples,
    }
}

/// The next pose from the last three, one sub-step apart: linear (2·c − b) or quadratic
/// (3·c − 3·b + a) extrapolation.
fn extrapolate([a, b, c]: &[Pose; 3], quadratic: bool) -> Pose {
    let q = |a: f64, b: f64, c: f64| {
        if quadratic {
            3.0 * (c - b) + a
        } else {
            2.0 * c - b
        }
    };
    Pose {
        x_m: q(a.x_m, b.x_m, c.x_m),
        y_m: q(a.y_m, b.y_m, c.y_m),
        z_m: q(a.z_m, b.z_m, c.z_m),
        roll_rad: q(a.roll_rad, b.roll_rad, c.roll_rad),
        pitch_rad: q(a.pitch_rad, b.pitch_rad, c.pitch_rad),
        yaw_rad: q(a.yaw_rad, b.yaw_rad, c.yaw_rad),
    }
}

fn bench(c: &mut Criterion) {
    let mech = mechanism();
    let target = PlatformTarget {
        heave_m: 0.7,
        pitch_rad: 15f64.to_radians(),
        roll_rad: -18f64.to_radians(),
    };
    c.bench_function("ik_cold", |b| {
        b.iter(|| mech.inverse(black_box(&target)).unwrap())
    });
    // Warm: the previous setpoint of a 100 Hz stream (about 0.1° and 1 cm away).
    let previous = mech
        .inverse(&PlatformTarget {
            heave_m: 0.69,
            pitch_rad: 14.9f64.to_radians(),
            roll_rad: -17.9f64.to_radians(),
        })
        .unwrap()
        .pose;
    c.bench_function("ik_warm", |b| {
        b.iter(|| {
            mech.inverse_from(black_box(&target), black_box(&previous))
                .unwrap()
        })
    });
    let sliders = mech.inverse(&target).unwrap().sliders_m;
    c.bench_function("fk_cold [cpu]", |b| {
        b.iter_custom(|n| {
            cpu_time_of(n, || {
                black_box(mech.forward(black_box(sliders), None).unwrap());
            })
        })
    });
    c.bench_function("fk_warm [cpu]", |b| {
        b.iter_custom(|n| {
            cpu_time_of(n, || {
                black_box(mech.forward(black_box(sliders), Some(&previous)).unwrap());
            })
        })
    });
    // The plant's regime: one 1 ms sub-step along a heave-pitch-roll motion, guessed by linear
    // extrapolation of the two previous poses (the plant before) or quadratic extrapolation of
    // the three previous poses (as `rig::plant` does now).
    let path: Vec<[f64; 3]> = hpr_profile(10.0, 1000.0)
        .samples
        .iter()
        .map(|s| mech.inverse(&PlatformTarget::from(s)).unwrap().sliders_m)
        .collect();
    for (name, quadratic) in [
        ("fk_substep_extrapolated [cpu]", false),
        ("fk_substep_quadratic [cpu]", true),
    ] {
        let start = mech.forward(path[0], None).unwrap();
        let mut poses = [start; 3];
        let mut k = 1usize;
        c.bench_function(name, |b| {
            b.iter_custom(|n| {
                cpu_time_of(n, || {
                    let guess = extrapolate(&poses, quadratic);
                    let pose = mech.forward(black_box(path[k]), Some(&guess)).unwrap();
                    poses = [poses[1], poses[2], pose];
                    k += 1;
                    if k == path.len() {
                        k = 1;
                        poses = [start; 3];
                    }
                    black_box(pose);
                })
            })
        });
    }
    let profile = hpr_profile(240.0, 100.0);
    c.bench_function("check_24000_setpoints", |b| {
        b.iter(|| check_profile(&mech, black_box(&profile)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
