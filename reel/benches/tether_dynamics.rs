//! Benchmark of the lumped-mass tether over the MoorDyn fixture (tests/fixtures/tether_dynamic/):
//! one run of the first 10 s (1000 rows, 20 segments) at the default 0.2 ms step, and the cost
//! of one row (50 internal steps) at 20 and 40 segments.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use reel::tether::dynamics::{EndPoints, LineProperties, LumpedMassTether};

const MOTION: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/fixtures/tether_dynamic/MOTION.csv"
);

/// The fixture's LINE.toml.
const LINE: LineProperties = LineProperties {
    mass_kg_per_m: 0.0408,
    diameter_m: 0.0045,
    ea_n: 1e5,
    damping_ns: 15.0,
    cd_normal: 1.2,
    cd_axial: 0.008,
    ca_normal: 1.0,
    ca_axial: 0.0,
    air_density_kg_m3: 1.225,
    gravity_mps2: 9.80665,
    wind_mps: [0.0; 3],
};

const STEP_S: f64 = 2e-4;

fn rows(count: usize) -> Vec<EndPoints> {
    let text = std::fs::read_to_string(MOTION).expect("fixture readable");
    text.lines()
        .skip(1)
        .take(count)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            EndPoints {
                bottom_m: [v[1], v[2], v[3]],
                top_m: [v[4], v[5], v[6]],
                length_m: v[7],
            }
        })
        .collect()
}

fn run(rows: &[EndPoints], segments: usize) -> f64 {
    let mut t = LumpedMassTether::in_equilibrium(LINE, segments, &rows[0], STEP_S).unwrap();
    for r in &rows[1..] {
        t.advance(r, 0.01).unwrap();
    }
    t.tension_top_n()
}

fn benches(c: &mut Criterion) {
    let fixture = rows(1001);
    let mut group = c.benchmark_group("tether_dynamics");
    group.sample_size(10);
    group.bench_function("fixture_10s_20_segments", |b| {
        b.iter(|| run(black_box(&fixture), 20))
    });
    for segments in [20, 40] {
        let mut t = LumpedMassTether::in_equilibrium(LINE, segments, &fixture[0], STEP_S).unwrap();
        // Back and forth over the rows, so that consecutive rows are always neighbours.
        let mut k: usize = 0;
        group.bench_function(format!("row_50_steps_{segments}_segments"), |b| {
            b.iter(|| {
                k += 1;
                let phase = k % 2000;
                let row = if phase < 1000 { phase } else { 1999 - phase };
                t.advance(black_box(&fixture[row]), 0.01).unwrap();
            })
        });
    }
    group.finish();
}

criterion_group!(tether_dynamics, benches);
criterion_main!(tether_dynamics);
