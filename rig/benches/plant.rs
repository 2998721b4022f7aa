//! `Plant::advance` per 10 ms tick: sliders, spool, forward kinematics, catenary and every sensor,
//! with the platform heaving and the spool under voltage control.

use criterion::{Criterion, criterion_group, criterion_main};
use rig::plant::interim::{InterimSpoolCommand, Mechanism, PlatformTarget};
use rig::plant::{ActuatorCommand, Plant, PlantConfig, PlantSetup, SensorBatch};

fn plant() -> Plant {
    let mechanism = Mechanism;
    let config = PlantConfig::default();
    let setup = PlantSetup {
        mechanism: &mechanism,
        config: &config,
        initial_target: PlatformTarget::default(),
        initial_length_m: 5.9,
    };
    Plant::new(&setup, 1).expect("plant")
}

fn advance(c: &mut Criterion) {
    let mechanism = Mechanism;
    let mut p = plant();
    let mut batch = SensorBatch::default();
    let mut tick = 0u64;
    c.bench_function("plant advance 10 ms (1 kHz sub-steps)", |b| {
        b.iter(|| {
            let t = tick as f64 * 0.01;
            tick += 1;
            let heave_m = 0.8 * (std::f64::consts::TAU * t / 10.0).sin();
            let ik = mechanism
                .inverse(&PlatformTarget { heave_m, pitch_rad: 0.0, roll_rad: 0.0 })
                .expect("ik");
            let command = ActuatorCommand {
                slider_setpoints_m: ik.sliders_m,
                spool: InterimSpoolCommand::Voltage { volts: -2.0 * heave_m },
            };
            p.advance(0.01, &command, &mut batch).expect("advance");
            std::hint::black_box(&batch);
        })
    });
}

criterion_group!(benches, advance);
criterion_main!(benches);
