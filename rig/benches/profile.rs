//! Generating the stored profiles' kind: a 4-minute 100 Hz profile (24,001 samples) with the
//! record grid's sinusoids, heave only and heave-pitch-roll, and the statistics of such a profile.

use criterion::{Criterion, criterion_group, criterion_main};
use rig::profile::hpr::{self, HprOptions, HprTargets};
use rig::profile::jonswap::{self, HeaveScaling, JonswapOptions};
use rig::profile::response::ResponseTable;
use rig::profile::spectrum::Jonswap;
use rig::profile::stats::ProfileStats;
use rig::profile::waves::{Band, ComponentResponse, Components, Timing, synthesize};

fn timing() -> Timing {
    Timing {
        duration_s: 240.0,
        rate_hz: 100.0,
        ramp_s: 10.0,
    }
}

fn bench_generate(c: &mut Criterion) {
    let heave = JonswapOptions {
        spectrum: Jonswap {
            hs_m: 1.0,
            tp_s: 10.0,
            gamma: 3.3,
        },
        scaling: HeaveScaling::PeakToPeak(1.6),
        timing: timing(),
        band: Band::default_for(10.0, 1000),
        seed: 1,
    };
    c.bench_function("jonswap 4 min 100 Hz (grid: 56 components)", |b| {
        b.iter(|| jonswap::generate(std::hint::black_box(&heave)).unwrap())
    });
    let hpr_options = HprOptions {
        spectrum: Jonswap {
            hs_m: 1.9,
            tp_s: 9.0,
            gamma: 3.3,
        },
        timing: timing(),
        band: Band::default_for(9.0, 1000),
        seed: 1,
        targets: HprTargets {
            max_heave_range_m: 2.2,
            max_pitch_rad: 18f64.to_radians(),
            max_roll_rad: 21f64.to_radians(),
        },
        response: ResponseTable::default_table(),
        response_name: "default".into(),
    };
    c.bench_function("hpr 4 min 100 Hz (grid: 61 components)", |b| {
        b.iter(|| hpr::generate(std::hint::black_box(&hpr_options)).unwrap())
    });
    let components = Components::jonswap(&heave.spectrum, &heave.band, &heave.timing, 1).unwrap();
    let identity = [ComponentResponse::identity(components.len())];
    c.bench_function(
        "synthesis alone, 4 min 100 Hz, the grid's 56 components",
        |b| b.iter(|| synthesize(&components, std::hint::black_box(&identity), &heave.timing)),
    );
    let profile = jonswap::generate(&heave).unwrap().profile;
    c.bench_function("as_stored of a 4 min 100 Hz profile", |b| {
        b.iter(|| std::hint::black_box(&profile).as_stored())
    });
    c.bench_function("stats of a 4 min 100 Hz profile", |b| {
        b.iter(|| ProfileStats::of(std::hint::black_box(&profile)))
    });
}

criterion_group!(benches, bench_generate);
criterion_main!(benches);
