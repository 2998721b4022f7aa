//! `Plant::advance` per 10 ms tick: sliders, spool, forward kinematics, catenary and every sensor,
//! with the platform heaving ±0.8 m and the spool under voltage control keeping the tether 3 %
//! longer than the chord (slack, a few newtons: the catenary controller's regime). Also the warm
//! catenary solve on its own, for comparison.

use criterion::{Criterion, criterion_group, criterion_main};
use reel::control::SpoolCommand;
use rig::plant::{ActuatorCommand, Plant, PlantConfig, PlantSetup, SensorBatch};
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

fn advance_at(c: &mut Criterion, substep_rate_hz: f64) {
    let mechanism = mechanism();
    let config = PlantConfig {
        substep_rate_hz,
        ..PlantConfig::default()
    };
    let setup = PlantSetup {
        mechanism: &mechanism,
        config: &config,
        initial_target: PlatformTarget::default(),
        initial_length_m: initial_length_m(&mechanism, &config),
    };
    let mut p = Plant::new(&setup, 1).expect("plant");
    let mut batch = SensorBatch::default();
    // Setpoints for one 10 s heave cycle, solved before timing (IK is the runner's cost).
    let setpoints: Vec<[f64; 3]> = (0..1000)
        .map(|k| {
            let heave_m = 0.8 * (std::f64::consts::TAU * k as f64 * 0.01 / 10.0).sin();
            let target = PlatformTarget {
                heave_m,
                pitch_rad: 0.0,
                roll_rad: 0.0,
            };
            mechanism.inverse(&target).expect("ik").sliders_m
        })
        .collect();
    let mut tick = 0usize;
    c.bench_function(
        &format!("plant advance 10 ms ({substep_rate_hz} Hz sub-steps)"),
        |b| {
            b.iter(|| {
                let command = ActuatorCommand {
                    slider_setpoints_m: setpoints[tick % setpoints.len()],
                    spool: spool_command(&p),
                };
                tick += 1;
                p.advance(0.01, &command, &mut batch).expect("advance");
                std::hint::black_box(&batch);
            })
        },
    );
}

fn advance_1000(c: &mut Criterion) {
    advance_at(c, 1000.0);
}

fn advance_500(c: &mut Criterion) {
    advance_at(c, 500.0);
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
