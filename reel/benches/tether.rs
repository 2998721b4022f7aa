//! Benchmarks of the catenary solver over the MoorPy fixture's rows (cold start, and warm start
//! from the solution of a span 1 mm / 0.1 % away, as in the plant's tick) and of the reference
//! length model. Throughput is per case: criterion's "elem/s" inverted is the time per case.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use reel::reference::reference_length_m;
use reel::tether::{self, CatenarySolution, Span, TetherProperties};

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/fixtures/catenary.csv"
);

fn cases() -> Vec<(Span, TetherProperties)> {
    let text = std::fs::read_to_string(FIXTURE).expect("fixture readable");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("dr_m") && !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            let span = Span {
                dr_m: v[0],
                dz_m: v[1],
                length_m: v[2],
            };
            (
                span,
                TetherProperties {
                    weight_n_per_m: v[3],
                    ea_n: v[4],
                },
            )
        })
        .collect()
}

/// The previous tick's solution: the UAV 0.1 % of Δz (at most 5 mm) lower.
fn previous_tick(span: &Span, props: &TetherProperties) -> CatenarySolution {
    let step_m = (1e-3 * span.dz_m).min(5e-3);
    let previous = Span {
        dz_m: span.dz_m - step_m,
        ..*span
    };
    tether::solve(&previous, props).unwrap()
}

fn bench(c: &mut Criterion) {
    let cases = cases();
    let guesses: Vec<_> = cases.iter().map(|(s, p)| previous_tick(s, p)).collect();
    let mut group = c.benchmark_group("tether");
    group.throughput(Throughput::Elements(cases.len() as u64));
    group.bench_function("solve_cold_fixture_rows", |b| {
        b.iter(|| {
            for (span, props) in &cases {
                black_box(tether::solve(black_box(span), props).unwrap());
            }
        })
    });
    group.bench_function("solve_warm_fixture_rows", |b| {
        b.iter(|| {
            for ((span, props), guess) in cases.iter().zip(&guesses) {
                black_box(tether::solve_near(black_box(span), props, guess).unwrap());
            }
        })
    });
    let positions: Vec<(f64, f64)> = (0..100).map(|i| (0.02 * i as f64 * 5.0, 5.0)).collect();
    group.throughput(Throughput::Elements(positions.len() as u64));
    group.bench_function("reference_length", |b| {
        b.iter(|| {
            for &(dr, dz) in &positions {
                black_box(reference_length_m(black_box(dr), dz).unwrap());
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
