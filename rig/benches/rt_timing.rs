//! Tick lateness of a 100 Hz loop on this machine, with and without the timer-slack and spin
//! settings of `[realtime]`, quiet and under load, plus the phase lock's cost per tick.
//!
//! Not an assertion: a report (docs/realtime.md "Timing" holds the measured table). Each row runs
//! an empty 100 Hz loop (`rt::spawn_periodic`, absolute deadlines) for `RT_TIMING_SECONDS`
//! (default 30) seconds and prints lateness p50/p99/max, misses and the loop thread's CPU use.
//! "load" adds two busy threads of normal priority in this process (on a 2-core machine: both
//! cores busy), on top of whatever else runs (the load average is printed).
//! `RT_TIMING_SECONDS=0` skips the loops; `RT_TIMING_ROWS=quiet` or `load` runs half of them.
//!
//! `cargo bench -p rig-core --bench rt_timing -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use criterion::{Criterion, criterion_group};
use rig::rt::{
    Arrivals, LoopConfig, PhaseLock, PhaseLockConfig, Privilege, RealtimeOptions, ShutdownFlag,
    TickControl, spawn_periodic,
};

/// One measured configuration.
struct Row {
    name: &'static str,
    options: RealtimeOptions,
}

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid clock id and a pointer to a live timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn measure(row: &Row, seconds: f64, load: &str) {
    let rate_hz = 100.0;
    let config = LoopConfig {
        max_ticks: Some((rate_hz * seconds).round() as u64),
        ..LoopConfig::at_rate_hz(rate_hz)
    };
    let cpu = Arc::new(AtomicU64::new(0));
    let cpu_in = Arc::clone(&cpu);
    let mut first_cpu = None;
    let handle = spawn_periodic(
        "rt-timing",
        config,
        row.options,
        ShutdownFlag::new(),
        move |_| {
            let now = thread_cpu_ns();
            let first = *first_cpu.get_or_insert(now);
            cpu_in.store(now - first, Ordering::Relaxed);
            TickControl::Continue
        },
    )
    .expect("a loop thread");
    let done = handle.join().expect("the loop thread");
    let s = done.report.summary();
    let cpu_pct = cpu.load(Ordering::Relaxed) as f64 / (seconds * 1e9) * 100.0;
    let fifo = match done.realtime.sched_fifo {
        Privilege::Granted => "FIFO",
        Privilege::NotRequested => "normal",
        _ => "FIFO refused",
    };
    println!(
        "| {load} | {} | {fifo} | {} | {} | {} | {:.0} µs | {:.0} µs | {:.2} ms | {:.1} % |",
        row.name,
        s.ticks,
        s.misses,
        done.realtime.timer_slack_ns,
        s.lateness_p50_s * 1e6,
        s.lateness_p99_s * 1e6,
        s.lateness_max_s * 1e3,
        cpu_pct
    );
}

fn rows() -> Vec<Row> {
    let base = RealtimeOptions::default();
    vec![
        Row {
            name: "slack 50 µs (Linux default), no spin",
            options: RealtimeOptions {
                timer_slack_ns: 50_000,
                ..base
            },
        },
        Row {
            name: "slack 1 ns, no spin",
            options: base,
        },
        Row {
            name: "slack 1 ns, spin 200 µs",
            options: RealtimeOptions {
                spin_us: 200,
                ..base
            },
        },
        Row {
            name: "slack 1 ns, spin 500 µs",
            options: RealtimeOptions {
                spin_us: 500,
                ..base
            },
        },
    ]
}

/// Two busy threads until the returned flag is set.
fn busy_threads() -> (Arc<AtomicBool>, Vec<std::thread::JoinHandle<()>>) {
    let stop = Arc::new(AtomicBool::new(false));
    let threads = (0..2)
        .map(|i| {
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                let mut x = i as u64 + 1;
                while !stop.load(Ordering::Relaxed) {
                    for _ in 0..10_000 {
                        x = black_box(x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1));
                    }
                }
            })
        })
        .collect();
    (stop, threads)
}

fn lateness_on_this_machine() {
    let seconds: f64 = std::env::var("RT_TIMING_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30.0);
    if seconds <= 0.0 {
        return;
    }
    let which = std::env::var("RT_TIMING_ROWS").unwrap_or_default();
    println!("100 Hz empty loop, {seconds} s per row");
    println!(
        "| load | setting | scheduling | ticks | misses | slack ns | p50 | p99 | max | loop CPU |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for load in ["quiet", "2 busy threads"] {
        let wanted = match which.as_str() {
            "" => true,
            "quiet" => load == "quiet",
            _ => load != "quiet",
        };
        if !wanted {
            continue;
        }
        let busy = (load != "quiet").then(busy_threads);
        for row in rows() {
            let avg = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
            eprintln!("load average {}", avg.trim());
            measure(&row, seconds, load);
        }
        if let Some((stop, threads)) = busy {
            stop.store(true, Ordering::Relaxed);
            for t in threads {
                let _ = t.join();
            }
        }
    }
}

fn phase_lock_cost(c: &mut Criterion) {
    let period = 10_000_000u64;
    c.bench_function("phase_lock_next_shift", |b| {
        let mut lock = PhaseLock::new(PhaseLockConfig {
            period_ns: period,
            offset_ns: 500_000,
            max_step_ns: 50_000,
        });
        let mut k = 0u64;
        b.iter(|| {
            k += 1;
            let arrivals = Arrivals {
                newest_ns: 1_000_000_000 + k * period + 3_000_000,
                count: k,
            };
            black_box(lock.next_shift(Some(black_box(arrivals)), 1_000_000_000 + (k + 1) * period))
        })
    });
}

criterion_group!(benches, phase_lock_cost);

fn main() {
    lateness_on_this_machine();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
