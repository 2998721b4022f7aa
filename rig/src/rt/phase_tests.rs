//! Simulated arrival sequences against the phase lock: convergence, steady-state error, loss,
//! duplicates, drift, other rates.

use super::*;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const MS: u64 = 1_000_000;
const US: u64 = 1_000;
const P: u64 = 10 * MS;
const START: u64 = 1_000 * MS;

fn config() -> PhaseLockConfig {
    PhaseLockConfig {
        period_ns: P,
        offset_ns: 500 * US,
        max_step_ns: 50 * US,
    }
}

/// A stream: first arrival at `START + phase_ns`, period `P·(1 + ppm·1e-6)`, each stamp late
/// by `jitter_ns` (uniform 0..jitter, receive latency is never early), `keep` decides losses.
fn stream(
    phase_ns: u64,
    ppm: f64,
    jitter_ns: u64,
    n: usize,
    keep: impl Fn(usize) -> bool,
) -> Vec<u64> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let period = P as f64 * (1.0 + ppm * 1e-6);
    (0..n)
        .filter(|&j| keep(j))
        .map(|j| {
            let jitter = if jitter_ns > 0 {
                rng.random_range(0..jitter_ns)
            } else {
                0
            };
            START + phase_ns + (j as f64 * period).round() as u64 + jitter
        })
        .collect()
}

/// One tick of the simulated loop.
#[derive(Debug, Clone, Copy)]
struct SimTick {
    /// Tick start (= deadline; the simulated loop is never late), ns.
    start_ns: u64,
    /// Tick start − the newest arrival before it, ns.
    since_arrival_ns: Option<u64>,
    /// Shift change at this tick, ns.
    step_ns: i64,
}

/// Runs `ticks` ticks: the deadline of tick k is computed 1 ms after tick k−1 started (its
/// work), from the arrivals seen by then.
fn run(lock: &mut PhaseLock, arrivals: &[u64], ticks: usize) -> Vec<SimTick> {
    let newest = |t: u64| arrivals.iter().copied().filter(|&a| a <= t).max();
    let seen = |t: u64| Arrivals {
        newest_ns: newest(t).unwrap_or(0),
        count: arrivals.iter().filter(|&&a| a <= t).count() as u64,
    };
    let mut out: Vec<SimTick> = Vec::with_capacity(ticks);
    let mut shift = 0i64;
    for k in 0..ticks as u64 {
        let computed_at = out.last().map_or(START, |t| t.start_ns + MS);
        let nominal = START + k * P;
        let arrivals_now = seen(computed_at);
        let new_shift = lock.next_shift((arrivals_now.count > 0).then_some(arrivals_now), nominal);
        let start = ((nominal as i64 + new_shift) as u64).max(computed_at);
        out.push(SimTick {
            start_ns: start,
            since_arrival_ns: newest(start).map(|a| start - a),
            step_ns: new_shift - shift,
        });
        shift = new_shift;
    }
    out
}

/// The phase error of a tick against `offset`, modulo the period, ns.
fn error_ns(t: &SimTick) -> i64 {
    wrap(
        t.since_arrival_ns.unwrap_or(0) as i64 - 500 * US as i64,
        P as i64,
    )
}

/// The first tick from which |error| stays within `tol_ns`.
fn converged_at(ticks: &[SimTick], tol_ns: i64) -> Option<usize> {
    let last_bad = ticks.iter().rposition(|t| error_ns(t).abs() > tol_ns);
    match last_bad {
        None => Some(0),
        Some(i) if i + 1 < ticks.len() => Some(i + 1),
        Some(_) => None,
    }
}

#[test]
fn converges_from_any_phase_with_drift_and_holds_zero_error() {
    for phase_us in [0, 300, 2_700, 4_990, 5_010, 7_400, 9_900] {
        for ppm in [-500.0, 0.0, 500.0] {
            let arrivals = stream(phase_us * US, ppm, 0, 1_200, |_| true);
            let mut lock = PhaseLock::new(config());
            let ticks = run(&mut lock, &arrivals, 1_200);
            let at = converged_at(&ticks, 10 * US as i64)
                .unwrap_or_else(|| panic!("phase {phase_us} µs, {ppm} ppm: never converged"));
            // Rate window (0.25 s) + slewing at ≤ 50 µs per tick (≤ 1 s for 5 ms) + settling.
            assert!(
                at <= 200,
                "phase {phase_us} µs, {ppm} ppm: converged at tick {at}"
            );
            assert_eq!(lock.state(), PhaseLockState::Locked);
            let tail_max = ticks[1_000..]
                .iter()
                .map(|t| error_ns(t).abs())
                .max()
                .unwrap();
            assert!(
                tail_max <= 2 * US as i64,
                "steady-state error {tail_max} ns"
            );
            let s = lock.summary();
            assert!(
                (s.drift_ppm - ppm).abs() < 50.0,
                "learned drift {} for {ppm}",
                s.drift_ppm
            );
        }
    }
}

#[test]
fn every_step_is_bounded() {
    let arrivals = stream(4_900 * US, 500.0, 2 * MS, 600, |_| true);
    let mut lock = PhaseLock::new(config());
    let ticks = run(&mut lock, &arrivals, 600);
    assert!(ticks.iter().all(|t| t.step_ns.abs() <= 50 * US as i64));
}

#[test]
fn jitter_keeps_the_datagram_to_tick_latency_small() {
    // Receive stamps late by 0..300 µs (a quiet machine's receiver thread).
    let arrivals = stream(6_000 * US, 300.0, 300 * US, 3_000, |_| true);
    let mut lock = PhaseLock::new(config());
    let ticks = run(&mut lock, &arrivals, 3_000);
    let mut since: Vec<u64> = ticks[500..]
        .iter()
        .filter_map(|t| t.since_arrival_ns)
        .collect();
    since.sort_unstable();
    let p99 = since[since.len() * 99 / 100];
    let p1 = since[since.len() / 100];
    assert!(p99 <= 900 * US, "datagram → tick start p99 {p99} ns");
    assert!(
        p1 >= 100 * US,
        "ticks must not start before their datagram: p1 {p1} ns"
    );
    let s = lock.summary();
    assert_eq!(s.state, PhaseLockState::Locked);
    assert!(s.error.p99_s < 300e-6, "{s:?}");
}

#[test]
fn lost_datagrams_do_not_break_the_lock() {
    // 30 % lost at random and a burst of 15 in a row.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let lost: Vec<bool> = (0..2_000)
        .map(|j| (700..715).contains(&j) || rng.random_bool(0.3))
        .collect();
    let arrivals = stream(1_000 * US, -500.0, 100 * US, 2_000, |j| !lost[j]);
    let mut lock = PhaseLock::new(config());
    let ticks = run(&mut lock, &arrivals, 2_000);
    assert_eq!(lock.state(), PhaseLockState::Locked);
    let worst = ticks[400..]
        .iter()
        .map(|t| error_ns(t).abs())
        .max()
        .unwrap();
    // Stamps are late by up to 100 µs; the burst costs drift holdover only.
    assert!(worst <= 150 * US as i64, "worst error {worst} ns");
}

#[test]
fn delayed_datagrams_and_bursts_are_harmless() {
    // Every 7th datagram is held up 8 ms (the sender or the network stalled) and arrives just
    // before the next one. (Duplicates of a sequence number never reach the stamp: the receiver
    // drops them.)
    let mut arrivals = stream(3_000 * US, 200.0, 0, 1_000, |_| true);
    for (j, a) in arrivals.iter_mut().enumerate() {
        if j % 7 == 3 {
            *a += 8 * MS;
        }
    }
    arrivals.sort_unstable();
    let mut lock = PhaseLock::new(config());
    let ticks = run(&mut lock, &arrivals, 1_000);
    assert_eq!(lock.state(), PhaseLockState::Locked);
    let mut errors: Vec<i64> = ticks[300..].iter().map(|t| error_ns(t).abs()).collect();
    errors.sort_unstable();
    // The ticks after a held-up datagram see it 8 ms late; the others stay locked.
    let p80 = errors[errors.len() * 80 / 100];
    assert!(p80 <= 5 * US as i64, "p80 error {p80} ns");
}

#[test]
fn a_stream_at_another_rate_is_left_alone_and_named() {
    for rate_hz in [120.0, 60.0, 101.0, 99.0, 200.0, 73.0] {
        let ppm = (100.0 / rate_hz - 1.0) * 1e6;
        let n = (1_000.0 * rate_hz / 100.0) as usize + 20;
        let arrivals = stream(2_000 * US, ppm, 50 * US, n, |_| true);
        let mut lock = PhaseLock::new(config());
        let ticks = run(&mut lock, &arrivals, 1_000);
        assert_eq!(lock.state(), PhaseLockState::RateMismatch, "{rate_hz} Hz");
        assert!(
            ticks.iter().all(|t| t.step_ns == 0),
            "{rate_hz} Hz: the phase moved"
        );
        let s = lock.summary();
        let measured = s.stream_rate_hz.unwrap();
        assert!(
            (measured - rate_hz).abs() < 1.0,
            "{rate_hz} Hz measured as {measured}"
        );
        assert!(s.message.starts_with("off:"), "{}", s.message);
    }
}

#[test]
fn a_sub_multiple_rate_locks() {
    // 50 Hz against a 100 Hz tick: every other tick gets a fresh datagram, 0.5 ms old.
    let arrivals = stream(7_000 * US, 0.0, 0, 1_000, |_| true);
    let arrivals: Vec<u64> = arrivals.iter().step_by(2).copied().collect();
    let mut lock = PhaseLock::new(config());
    let ticks = run(&mut lock, &arrivals, 1_000);
    assert_eq!(lock.state(), PhaseLockState::Locked);
    assert!(error_ns(&ticks[999]).abs() <= 10 * US as i64);
}

#[test]
fn silence_stops_the_correction_and_no_stream_changes_nothing() {
    let arrivals = stream(5_000 * US, 0.0, 0, 300, |_| true);
    let mut lock = PhaseLock::new(config());
    let ticks = run(&mut lock, &arrivals, 600);
    assert_eq!(lock.state(), PhaseLockState::Acquiring);
    let moved_late = ticks[340..].iter().any(|t| t.step_ns != 0);
    assert!(!moved_late, "the phase moved after the stream fell silent");

    let mut none = PhaseLock::new(config());
    let ticks = run(&mut none, &[], 100);
    assert!(ticks.iter().all(|t| t.step_ns == 0));
    assert_eq!(none.state(), PhaseLockState::NoStream);
    assert!(none.summary().message.contains("no datagram"));
}

#[test]
fn the_stamp_is_shared() {
    let stamp = ArrivalStamp::new();
    assert_eq!(stamp.read(), None);
    let writer = stamp.clone();
    std::thread::spawn(move || {
        writer.publish(40);
        writer.publish(42);
    })
    .join()
    .unwrap();
    assert_eq!(
        stamp.read(),
        Some(Arrivals {
            newest_ns: 42,
            count: 2
        })
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn locks_within_two_seconds_for_any_phase_drift_and_jitter(
        phase_us in 0u64..10_000,
        ppm in -500.0f64..500.0,
        jitter_us in 0u64..200,
    ) {
        let arrivals = stream(phase_us * US, ppm, jitter_us * US + 1, 400, |_| true);
        let mut lock = PhaseLock::new(config());
        let ticks = run(&mut lock, &arrivals, 400);
        prop_assert_eq!(lock.state(), PhaseLockState::Locked);
        prop_assert!(ticks.iter().all(|t| t.step_ns.abs() <= 50 * US as i64));
        let tol = (jitter_us * US) as i64 + 20 * US as i64;
        let at = converged_at(&ticks, tol);
        prop_assert!(at.is_some_and(|a| a <= 200), "converged at {:?}", at);
    }
}
