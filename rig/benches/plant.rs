//! `Plant::advance` per 10 ms tick: sliders, spool, forward kinematics, catenary and every sensor,
//! with the platform heaving ±0.8 m (alone, or with pitch and roll) and the spool under voltage
//! control keeping the tether 3 % longer than the chord (slack, a few newtons: the catenary
//! controller's regime). Also the warm catenary solve on its own, for comparison. The `[cpu]` benchmarks report the thread's CPU time,
//! so that they compare across load on a shared machine.

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "common/cpu_time.rs"]
mod cpu_time;
use cpu_time::cpu_time_of;
use reel::control::SpoolCommand;
use rig::msg::{Actuation, SensorBatch};
use rig::plant::{Plant, PlantConfig, PlantSetup};
use rig::psr::{Mechanism, PlatformTarget};
use rig::rigfile::RigConfig;

/// A proportional length controller on the truth: volts from the length error.
fn spool_command(p: &Plant) -> SpoolCommand {
    let t = p.truth();
    let wanted_m = 1.03 * t.dr_m.hypot(t.dz_m);
    SpoolCommand::Voltage {
        volts: 40.0 * (wanted_m - t.length_m),
    }
}

fn mechanism() -> Mechanism {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/rig.toml"));
    RigConfig::load(path)
        .expect("rig.toml")
        .mechanism(path)
        .expect("mechanism")
}

/// 3 % longer than the chord from the neutral pose's reel exit to the surrogate.
fn initial_length_m(mechanism: &Mechanism, config: &PlantConfig) -> f64 {
    let site = rig::plant::Site::place(mechanism, &config.site).expect("site");
    let exit = mechanism.reel_exit_world_m(&mechanism.neutral_pose());
    let a = site.attachment_m;
    1.03 * ((a[0] - exit.x).powi(2) + (a[1] - exit.y).powi(2) + (a[2] - exit.z).powi(2)).sqrt()
}

/// The platform motion of a benchmark: one 10 s cycle, repeated.
#[derive(Clone, Copy)]
enum Motion {
    /// Heave ±0.8 m alone.
    Heave,
    /// Heave ±0.8 m with pitch ±15° and roll ±16° (periods 10, 5 and 3.33 s): the parasitic
    /// x, y and yaw move too, as in the HPR runs.
    HeavePitchRoll,
}

impl Motion {
    fn target(self, t_s: f64) -> PlatformTarget {
        let w = std::f64::consts::TAU / 10.0;
        let heave_m = 0.8 * (w * t_s).sin();
        match self {
            Motion::Heave => PlatformTarget {
                heave_m,
                pitch_rad: 0.0,
                roll_rad: 0.0,
            },
            Motion::HeavePitchRoll => PlatformTarget {
                heave_m,
                pitch_rad: 15f64.to_radians() * (2.0 * w * t_s).sin(),
                roll_rad: 16f64.to_radians() * (3.0 * w * t_s + 1.0).sin(),
            },
        }
    }

    fn name(self) -> &'static str {
        match self {
            Motion::Heave => "heave",
            Motion::HeavePitchRoll => "heave-pitch-roll",
        }
    }
}

fn advance_at(c: &mut Criterion, substep_rate_hz: f64, motion: Motion) {
    let mechanism = mechanism();
    let config = PlantConfig {
        substep_rate_hz,
        ..PlantConfig::default()
    };
    let setup = PlantSetup {
        mechanism: &mechanism,
        config: &config,
        initial_target: motion.target(0.0),
        initial_length_m: initial_length_m(&mechanism, &config),
    };
    let mut p = Plant::new(&setup, 1).expect("plant");
    let mut batch = SensorBatch::default();
    // Setpoints for one 10 s cycle, solved before timing (IK is the runner's cost).
    let setpoints: Vec<[f64; 3]> = (0..1000)
        .map(|k| {
            let target = motion.target(k as f64 * 0.01);
            mechanism.inverse(&target).expect("ik").sliders_m
        })
        .collect();
    let mut tick = 0usize;
    c.bench_function(
        &format!(
            "plant advance 10 ms, {} ({substep_rate_hz} Hz sub-steps) [cpu]",
            motion.name()
        ),
        |b| {
            b.iter_custom(|n| {
                cpu_time_of(n, || {
                    let command = Actuation {
                        slider_setpoints_m: setpoints[tick % setpoints.len()],
                        spool: spool_command(&p),
                    };
                    tick += 1;
                    p.advance(0.01, &command, &mut batch).expect("advance");
                    std::hint::black_box(&batch);
                })
            })
        },
    );
}

fn advance_1000(c: &mut Criterion) {
    advance_at(c, 1000.0, Motion::Heave);
    advance_at(c, 1000.0, Motion::HeavePitchRoll);
}

fn advance_500(c: &mut Criterion) {
    advance_at(c, 500.0, Motion::Heave);
}

fn warm_catenary(c: &mut Criterion) {
    use reel::tether::{Span, TetherProperties, solve, solve_near};
    let props = TetherProperties {
        weight_n_per_m: 0.4,
        ea_n: 1e5,
    };
    let span = Span {
        dr_m: 2.8,
        dz_m: 5.0,
        length_m: 5.9,
    };
    let mut guess = solve(&span, &props).expect("solve");
    let mut k = 0u64;
    c.bench_function("catenary solve_near, 1 ms of heave apart", |b| {
        b.iter(|| {
            k += 1;
            let dz_m = 5.0 + 0.8 * (k as f64 * 1e-3 * 0.6).sin();
            guess = solve_near(&Span { dz_m, ..span }, &props, &guess).expect("solve");
            std::hint::black_box(&guess);
        })
    });
}

fn stepped_catenary(c: &mut Criterion) {
    use reel::tether::{Span, TetherProperties, solve};
    use rig::plant::tether_step::newton_step;
    let props = TetherProperties {
        weight_n_per_m: 0.4,
        ea_n: 1e5,
    };
    let span = Span {
        dr_m: 2.8,
        dz_m: 5.0,
        length_m: 5.9,
    };
    let mut guess = solve(&span, &props).expect("solve");
    let mut k = 0u64;
    c.bench_function(
        "catenary newton_step (plant fast path), 1 ms of heave apart",
        |b| {
            b.iter(|| {
                k += 1;
                let dz_m = 5.0 + 0.8 * (k as f64 * 1e-3 * 0.6).sin();
                guess = newton_step(&Span { dz_m, ..span }, &props, &guess).expect("fast path");
                std::hint::black_box(&guess);
            })
        },
    );
}

criterion_group!(
    benches,
    advance_1000,
    advance_500,
    warm_catenary,
    stepped_catenary
);
criterion_main!(benches);
