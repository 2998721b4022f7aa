//! Benchmarks: one catenary-controller tick and one taut-controller tick.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use reel::control::{CatenaryController, CatenaryParams, ControlInput, TautController, TautParams};

fn controller_step(c: &mut Criterion) {
    let mut cat = CatenaryController::new(&CatenaryParams::default()).unwrap();
    let mut k = 0u32;
    c.bench_function("catenary_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let phase = f64::from(k % 500) * 0.002;
            cat.step(black_box(&ControlInput {
                dz_m: 5.0 + phase,
                dz_dot_mps: 0.5 - phase,
                dr_m: 2.3,
                length_m: 5.6,
                spool_speed_mps: 0.2,
            }))
        })
    });
    let mut taut = TautController::new(&TautParams::default()).unwrap();
    c.bench_function("taut_step", |b| {
        b.iter(|| {
            taut.step(black_box(&ControlInput {
                spool_speed_mps: 1.2,
                ..ControlInput::default()
            }))
        })
    });
}

criterion_group!(benches, controller_step);
criterion_main!(benches);
