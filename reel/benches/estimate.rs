//! Benchmarks: one Kalman step (dGPS and accelerometer-only), and Twiddle over 100 s of data.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use reel::estimate::{KalmanSigmas, RelativeAltitudeFilter, TwiddleParams, TwiddleTrace, twiddle};

/// A sinusoidal heave with biased accelerometers and 4 Hz position samples (deterministic noise).
fn trace(seconds: f64) -> TwiddleTrace {
    let dt = 0.01;
    let w = std::f64::consts::TAU / 9.0;
    let mut state: u64 = 99;
    let mut noise = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0
    };
    let mut t = TwiddleTrace {
        dt_s: dt,
        ..TwiddleTrace::default()
    };
    for k in 0..(seconds / dt) as usize {
        let time = k as f64 * dt;
        let z = 5.0 + 0.8 * (w * time).sin();
        let a = -0.8 * w * w * (w * time).sin();
        t.true_dz_m.push(z);
        t.dgps_dz_m.push((k % 25 == 0).then(|| z + 0.01 * noise()));
        t.acc1_mps2.push(a + 0.15 + 0.05 * noise());
        t.acc2_mps2.push(a - 0.08 + 0.03 * noise());
    }
    t
}

fn kalman_step(c: &mut Criterion) {
    let sigmas = KalmanSigmas::default();
    let mut f = RelativeAltitudeFilter::new(&sigmas, 0.01, 5.0).unwrap();
    c.bench_function("kalman_step_with_dgps", |b| {
        b.iter(|| f.step(black_box(Some(5.0)), black_box(0.1), black_box(-0.1)))
    });
    let mut f = RelativeAltitudeFilter::new(&sigmas, 0.01, 5.0).unwrap();
    c.bench_function("kalman_step_acc_only", |b| {
        b.iter(|| f.step(black_box(None), black_box(0.1), black_box(-0.1)))
    });
}

fn twiddle_100s(c: &mut Criterion) {
    let tr = trace(100.0);
    let mut g = c.benchmark_group("twiddle");
    g.sample_size(10);
    g.bench_function("twiddle_100s_to_convergence", |b| {
        b.iter(|| twiddle(&tr, &KalmanSigmas::default(), &TwiddleParams::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, kalman_step, twiddle_100s);
criterion_main!(benches);
