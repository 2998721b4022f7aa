//! Phase lock of a periodic loop to an external stream (the surrogate's 100 Hz datagrams).
//!
//! The loop's period stays `1/tick_rate`; only its **phase** moves: the tick deadlines are
//! `start + k·period + shift`, and before each tick [`PhaseLock::next_shift`] moves `shift` by at
//! most `max_step_ns` so that ticks start `offset_ns` after the stream's arrivals. A datagram is
//! then consumed ~`offset_ns` after it arrived instead of anywhere in the period (a
//! datagram → command latency of `offset + work` rather than up to a whole period).
//!
//! ## How
//!
//! - The receiver thread publishes the newest arrival (monotonic ns) in an [`ArrivalStamp`]
//!   (one `AtomicU64`, lock-free); the loop reads it once per tick.
//! - Each new arrival `a` gives a phase error `e = wrap(d − a − offset)` modulo the period
//!   (`d` = the coming tick's deadline, `wrap` into (−P/2, P/2]), so any recent arrival serves,
//!   not only the newest: a lost datagram costs one measurement, not the lock. The control uses
//!   the median of the last [`MEDIAN_OF`] errors (robust to a late-stamped datagram).
//! - A PI law per tick: `step = clamp(KP·e + drift, ±max_step)`, `shift −= step`; the integral
//!   `drift` learns the sender's clock drift (±500 ppm of 10 ms = ±5 µs per tick), so the
//!   steady-state error is zero; it is not updated while the step saturates (no wind-up).
//! - **Rate check**: every [`RATE_WINDOW`] arrivals, the arrival phases' drift per period
//!   (telescoped, so jitter cancels), their coherence and the arrival count per period (≤ 1.05:
//!   the loop sees only the newest arrival per tick, the count reveals faster streams) decide: same rate (or a sub-multiple,
//!   e.g. 50 Hz against 100 Hz) → [`PhaseLockState::Locked`]; another rate → the lock does
//!   nothing ([`PhaseLockState::RateMismatch`], with the measured stream rate); two bad windows
//!   in a row are needed to drop an established lock. No arrival for [`LOST_AFTER_PERIODS`]
//!   periods → back to acquiring (the correction stops; the shift reached is kept).
//!
//! Units: ns on the clock's monotonic time line; shifts are signed ns.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

use super::clock::{NANOS_PER_S, Nanos};
use super::histogram::{LatencySummary, LatenessHistogram};

/// The newest arrival time of a stream and the number of arrivals, shared lock-free between its
/// receiver thread (writes) and the loop (reads): two `AtomicU64`s behind an `Arc`.
#[derive(Debug, Clone, Default)]
pub struct ArrivalStamp(Arc<StampInner>);

#[derive(Debug, Default)]
struct StampInner {
    newest_ns: AtomicU64,
    count: AtomicU64,
}

/// What an [`ArrivalStamp`] holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Arrivals {
    /// The newest arrival, monotonic ns.
    pub newest_ns: Nanos,
    /// Arrivals so far (the count may run one ahead of `newest_ns` while a publish is under way).
    pub count: u64,
}

impl ArrivalStamp {
    /// No arrival yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Publishes an arrival at `t_ns` (monotonic ns).
    pub fn publish(&self, t_ns: Nanos) {
        self.0.newest_ns.store(t_ns, Ordering::Release);
        self.0.count.fetch_add(1, Ordering::AcqRel);
    }

    /// The newest arrival and the count, once something arrived.
    pub fn read(&self) -> Option<Arrivals> {
        let count = self.0.count.load(Ordering::Acquire);
        let newest_ns = self.0.newest_ns.load(Ordering::Acquire);
        (count > 0).then_some(Arrivals { newest_ns, count })
    }
}

/// Proportional gain per tick (of the median phase error).
pub const KP: f64 = 0.3;
/// Integral gain per arrival (drift learning); with [`KP`] the loop is about critically damped
/// (double pole near z = 0.84: ~6 ticks time constant once out of the slew limit).
pub const KI: f64 = 0.025;
/// The control error is the median of this many recent errors.
pub const MEDIAN_OF: usize = 5;
/// Arrivals per rate check.
pub const RATE_WINDOW: u32 = 25;
/// Periods without an arrival after which the lock is dropped.
pub const LOST_AFTER_PERIODS: u64 = 25;

/// How the lock is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhaseLockConfig {
    /// The loop period, ns.
    pub period_ns: Nanos,
    /// Ticks start this long after each arrival, ns (< period).
    pub offset_ns: Nanos,
    /// The largest shift per tick, ns (> 0).
    pub max_step_ns: Nanos,
}

/// Where the lock is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PhaseLockState {
    /// No arrival yet.
    NoStream,
    /// Checking the stream's rate (no correction yet), or re-acquiring after a silence.
    Acquiring,
    /// Locked: the phase follows the stream.
    Locked,
    /// The stream runs at another rate: the lock does nothing.
    RateMismatch,
}

/// What the lock did, for the run's timing report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseLockSummary {
    /// The state at the end.
    pub state: PhaseLockState,
    /// One sentence saying what the lock did.
    pub message: String,
    /// Arrivals the loop saw (at most one per tick).
    pub arrivals: u64,
    /// The stream's measured rate (arrivals per second over the last rate window), Hz.
    pub stream_rate_hz: Option<f64>,
    /// Ticks run / ticks in the locked state.
    pub ticks: u64,
    /// Ticks in the locked state.
    pub locked_ticks: u64,
    /// The target offset after each arrival, s.
    pub offset_s: f64,
    /// |phase error| at each arrival while locked and not slewing (tick start − arrival −
    /// offset, modulo the period), s.
    pub error: LatencySummary,
    /// The learned drift of the stream against the loop, ppm (positive: the stream's period is
    /// longer than the loop's).
    pub drift_ppm: f64,
    /// The total phase shift at the end, s.
    pub total_shift_s: f64,
}

/// The phase lock (see the module docs).
#[derive(Debug, Clone)]
pub struct PhaseLock {
    config: PhaseLockConfig,
    state: PhaseLockState,
    last_arrival: Option<Arrivals>,
    saturated: bool,
    errors: [i64; MEDIAN_OF],
    n_errors: usize,
    next_error: usize,
    drift_ns: f64,
    shift_ns: i64,
    window: RateWindow,
    bad_windows: u32,
    stream_rate_hz: Option<f64>,
    periods_since_arrival: u64,
    arrivals: u64,
    ticks: u64,
    locked_ticks: u64,
    error_hist: LatenessHistogram,
}

#[derive(Debug, Clone, Copy, Default)]
struct RateWindow {
    arrivals: u32,
    count: u64,
    periods: u64,
    phase_sum_ns: i64,
    incoherent: u32,
    span_ns: u64,
}

/// `x` modulo `p`, in (−p/2, p/2].
fn wrap(x: i64, p: i64) -> i64 {
    let r = x.rem_euclid(p);
    if r > p / 2 { r - p } else { r }
}

impl PhaseLock {
    /// A lock that has seen nothing (allocates its error histogram once, here).
    pub fn new(config: PhaseLockConfig) -> Self {
        PhaseLock {
            config: PhaseLockConfig {
                period_ns: config.period_ns.max(2),
                max_step_ns: config.max_step_ns.max(1),
                ..config
            },
            state: PhaseLockState::NoStream,
            last_arrival: None,
            saturated: true,
            errors: [0; MEDIAN_OF],
            n_errors: 0,
            next_error: 0,
            drift_ns: 0.0,
            shift_ns: 0,
            window: RateWindow::default(),
            bad_windows: 0,
            stream_rate_hz: None,
            periods_since_arrival: 0,
            arrivals: 0,
            ticks: 0,
            locked_ticks: 0,
            error_hist: LatenessHistogram::new(),
        }
    }

    /// The state.
    pub fn state(&self) -> PhaseLockState {
        self.state
    }

    /// The shift now in force, ns.
    pub fn shift_ns(&self) -> i64 {
        self.shift_ns
    }

    fn period(&self) -> i64 {
        self.config.period_ns as i64
    }

    /// Called once per tick before sleeping, with what the stream's [`ArrivalStamp`] holds and
    /// the tick's nominal deadline (`start + k·period`); returns the shift to add to it (ns).
    /// No allocation.
    pub fn next_shift(&mut self, arrivals: Option<Arrivals>, nominal_deadline_ns: Nanos) -> i64 {
        self.ticks += 1;
        self.periods_since_arrival += 1;
        if let Some(a) = arrivals
            && self
                .last_arrival
                .is_none_or(|last| a.newest_ns > last.newest_ns && a.count > last.count)
        {
            self.on_arrival(a, nominal_deadline_ns);
        }
        if self.periods_since_arrival > LOST_AFTER_PERIODS && self.state != PhaseLockState::NoStream
        {
            self.state = PhaseLockState::Acquiring;
            self.window = RateWindow::default();
            self.n_errors = 0;
            self.drift_ns = 0.0;
        }
        if self.state == PhaseLockState::Locked {
            self.locked_ticks += 1;
            let max = self.config.max_step_ns as f64;
            let wanted = KP * self.median_error() as f64 + self.drift_ns;
            self.saturated = wanted.abs() >= max;
            let step = wanted.clamp(-max, max).round() as i64;
            self.shift_ns -= step;
            // The stored errors age: each tick moves the true error by −step − δ, δ ≈ −drift.
            let aged = step - self.drift_ns.round() as i64;
            for e in &mut self.errors[..self.n_errors] {
                *e -= aged;
            }
        }
        self.shift_ns
    }

    fn on_arrival(&mut self, arrivals: Arrivals, nominal_deadline_ns: Nanos) {
        let p = self.period();
        let a = arrivals.newest_ns;
        self.arrivals += 1;
        self.periods_since_arrival = 0;
        if let Some(prev) = self.last_arrival {
            self.rate_step(prev, arrivals);
        } else {
            self.state = PhaseLockState::Acquiring;
        }
        self.last_arrival = Some(arrivals);
        let planned = nominal_deadline_ns as i64 + self.shift_ns;
        let e = wrap(planned - a as i64 - self.config.offset_ns as i64, p);
        self.errors[self.next_error] = e;
        self.next_error = (self.next_error + 1) % MEDIAN_OF;
        self.n_errors = (self.n_errors + 1).min(MEDIAN_OF);
        if self.state == PhaseLockState::Locked {
            if !self.saturated {
                self.error_hist.record(e.unsigned_abs());
            }
            let m = self.median_error() as f64;
            if (KP * m + self.drift_ns).abs() < self.config.max_step_ns as f64 {
                let max = self.config.max_step_ns as f64;
                self.drift_ns = (self.drift_ns + KI * m).clamp(-max, max);
            }
        }
    }

    /// The rate check's bookkeeping for one arrival after `prev`.
    fn rate_step(&mut self, prev: Arrivals, now: Arrivals) {
        let p = self.period();
        let gap = (now.newest_ns - prev.newest_ns) as i64;
        self.window.count += now.count - prev.count;
        let periods = (gap as f64 / p as f64).round() as i64;
        if periods == 0 {
            self.window.span_ns += gap as u64;
            return; // a burst or a duplicate: no phase information
        }
        let delta = wrap(gap, p);
        let w = &mut self.window;
        w.arrivals += 1;
        w.periods += periods as u64;
        w.phase_sum_ns += delta;
        w.span_ns += gap as u64;
        if delta.abs() > p / 4 {
            w.incoherent += 1;
        }
        if w.arrivals >= RATE_WINDOW {
            let drift_per_period = w.phase_sum_ns as f64 / w.periods as f64;
            // Faster streams show up in the count (the loop sees one arrival per tick).
            let coherent = w.incoherent * 4 <= w.arrivals && w.count * 20 <= w.periods * 21;
            self.stream_rate_hz = Some(w.count as f64 * NANOS_PER_S as f64 / w.span_ns as f64);
            let same_rate =
                coherent && drift_per_period.abs() <= self.config.max_step_ns as f64 / 2.0;
            if same_rate {
                self.bad_windows = 0;
                self.state = PhaseLockState::Locked;
            } else {
                self.bad_windows += 1;
                if self.state != PhaseLockState::Locked || self.bad_windows >= 2 {
                    self.state = PhaseLockState::RateMismatch;
                    self.drift_ns = 0.0;
                }
            }
            self.window = RateWindow::default();
        }
    }

    fn median_error(&self) -> i64 {
        let mut v = self.errors;
        let v = &mut v[..self.n_errors];
        if v.is_empty() {
            return 0;
        }
        v.sort_unstable();
        v[v.len() / 2]
    }

    /// What the lock did.
    pub fn summary(&self) -> PhaseLockSummary {
        let s = |ns: f64| ns / NANOS_PER_S as f64;
        let offset_ms = s(self.config.offset_ns as f64) * 1e3;
        let tick_hz = NANOS_PER_S as f64 / self.config.period_ns as f64;
        let message = match self.state {
            PhaseLockState::NoStream => "no datagram arrived: the tick phase was not moved".into(),
            PhaseLockState::Acquiring => format!(
                "not locked at the end (checking the stream's rate, or it fell silent); locked \
                 for {} of {} ticks",
                self.locked_ticks, self.ticks
            ),
            PhaseLockState::Locked => format!(
                "locked: ticks start {offset_ms:.2} ms after each datagram ({} of {} ticks locked)",
                self.locked_ticks, self.ticks
            ),
            PhaseLockState::RateMismatch => format!(
                "off: the stream runs at {:.1} Hz, not at the tick rate {tick_hz:.1} Hz or a \
                 sub-multiple of it; the tick phase was left alone",
                self.stream_rate_hz.unwrap_or(0.0)
            ),
        };
        PhaseLockSummary {
            state: self.state,
            message,
            arrivals: self.arrivals,
            stream_rate_hz: self.stream_rate_hz,
            ticks: self.ticks,
            locked_ticks: self.locked_ticks,
            offset_s: s(self.config.offset_ns as f64),
            error: self.error_hist.summary(),
            drift_ppm: -self.drift_ns / self.config.period_ns as f64 * 1e6,
            total_shift_s: s(self.shift_ns as f64),
        }
    }
}

#[cfg(test)]
#[path = "phase_tests.rs"]
mod tests;
