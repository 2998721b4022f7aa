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
use rig::psr::{Mechanism, PlatformTarget, check_profile};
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
    // extrapolation of the two previous poses (as `rig::plant` does).
    let path: Vec<[f64; 3]> = hpr_profile(10.0, 1000.0)
        .samples
        .iter()
        .map(|s| mech.inverse(&PlatformTarget::from(s)).unwrap().sliders_m)
        .collect();
    let mut poses = [mech.forward(path[0], None).unwrap(); 2];
    let mut k = 1usize;
    c.bench_function("fk_substep_extrapolated [cpu]", |b| {
        b.iter_custom(|n| {
            cpu_time_of(n, || {
                let [a, p] = poses;
                let guess = rig::psr::Pose {
                    x_m: 2.0 * p.x_m - a.x_m,
                    y_m: 2.0 * p.y_m - a.y_m,
                    z_m: 2.0 * p.z_m - a.z_m,
                    roll_rad: 2.0 * p.roll_rad - a.roll_rad,
                    pitch_rad: 2.0 * p.pitch_rad - a.pitch_rad,
                    yaw_rad: 2.0 * p.yaw_rad - a.yaw_rad,
                };
                let pose = mech.forward(black_box(path[k]), Some(&guess)).unwrap();
                poses = [p, pose];
                k += 1;
                if k == path.len() {
                    k = 1;
                    poses = [mech.forward(path[0], None).unwrap(); 2];
                }
                black_box(pose);
            })
        })
    });
    let profile = hpr_profile(240.0, 100.0);
    c.bench_function("check_24000_setpoints", |b| {
        b.iter(|| check_profile(&mech, black_box(&profile)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
