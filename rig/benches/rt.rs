//! Real-time loop measurements.
//!
//! 1. Lateness on this machine: a 1 kHz and a 100 Hz loop on `MonotonicClock`, each for
//!    `RT_BENCH_SECONDS` (default 10) seconds, without real-time privileges and, where permitted,
//!    with SCHED_FIFO 80; prints p50/p99/max lateness and misses. Not an assertion: a report.
//!    `RT_BENCH_SECONDS=0` skips this part.
//! 2. Criterion: the cost of recording one lateness, and of one loop tick on the simulated clock
//!    (the loop's own overhead).
//!
//! `cargo bench -p rig-core --bench rt -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{Criterion, criterion_group};
use rig::rt::{
    LatenessHistogram, LoopConfig, Privilege, RealtimeOptions, ShutdownFlag, SimClock, TickControl,
    run_loop, spawn_periodic,
};

fn measure(rate_hz: f64, seconds: f64, realtime: RealtimeOptions) {
    let config = LoopConfig {
        max_ticks: Some((rate_hz * seconds).round() as u64),
        ..LoopConfig::at_rate_hz(rate_hz)
    };
    let handle = spawn_periodic("rt-bench", config, realtime, ShutdownFlag::new(), |_| {
        TickControl::Continue
    })
    .expect("a loop thread");
    let done = handle.join().expect("the loop thread");
    let fifo = match &done.realtime.sched_fifo {
        Privilege::Granted => "SCHED_FIFO 80",
        Privilege::NotRequested => "normal scheduling",
        Privilege::NotPermitted(_) | Privilege::Failed(_) => {
            "SCHED_FIFO refused, normal scheduling"
        }
    };
    println!(
        "rt lateness, {fifo}, {seconds} s: {}",
        done.report.summary()
    );
}

fn lateness_on_this_machine() {
    let seconds: f64 = std::env::var("RT_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0);
    if seconds <= 0.0 {
        return;
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average at start: {}", load.trim());
    for realtime in [
        RealtimeOptions::default(),
        RealtimeOptions::with_privileges(Some(80), false),
    ] {
        for rate_hz in [1000.0, 100.0] {
            measure(rate_hz, seconds, realtime);
        }
    }
}

fn overheads(c: &mut Criterion) {
    let mut h = LatenessHistogram::new();
    let mut v = 0u64;
    c.bench_function("histogram_record", |b| {
        b.iter(|| {
            v = (v + 7_919) % 12_000_000;
            h.record(black_box(v));
        })
    });
    c.bench_function("sim_loop_100k_ticks", |b| {
        b.iter(|| {
            let clock = SimClock::new();
            let config = LoopConfig {
                max_ticks: Some(100_000),
                ..LoopConfig::at_rate_hz(1000.0)
            };
            let report = run_loop(&clock, config, &ShutdownFlag::new(), |t| {
                black_box(t);
                TickControl::Continue
            });
            black_box(report.ticks)
        })
    });
}

criterion_group!(benches, overheads);

fn main() {
    lateness_on_this_machine();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
