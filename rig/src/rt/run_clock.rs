//! The run's clock: when each tick of an experiment run may start.
//!
//! Tick `k` is due at `k / tick_rate_hz` seconds after the run start. A [`RunClock`] paces the
//! tick loop on a [`Clock`] (the one clock abstraction of [`crate::rt`]):
//!
//! - [`RunClock::lock_step`] (the simulation) runs on a [`SimClock`]: time moves only to each
//!   deadline, so every tick is on time (lateness 0) and none is ever missed;
//! - [`RunClock::real_time`] (`backend = "hw"`) runs on the machine's monotonic clock
//!   ([`SpinningClock`]: absolute `clock_nanosleep(TIMER_ABSTIME)`, optionally to
//!   `deadline − spin` and then spinning, [`RealtimeOptions::spin_us`]) and, with a surrogate
//!   stream, slews the tick phase with a [`PhaseLock`] so that ticks start `phase_offset_us` after
//!   each datagram.
//!
//! Deadlines: `start + k·period + shift`, `start` = the first call, `shift` the phase lock's
//! (0 without one; bounded change per tick). Lateness = wake-up − deadline (s, ≥ 0), recorded for
//! every tick in a fixed histogram (allocated once, so recording never allocates). A tick is judged
//! a miss by [`Lateness::is_miss`] (it finished after the next tick's deadline) when the next tick
//! is waited for, the last one when [`RunClock::misses`] is asked.
//! The thread's scheduling and timer slack are not set here: see [`super::ThreadRealtime`]
//! (execute.rs applies `[realtime]` on the thread that runs the loop).

use super::clock::{Clock, Nanos, SimClock, SpinningClock};
use super::histogram::LatenessHistogram;
use super::periodic::Lateness;
use super::phase::{ArrivalStamp, PhaseLock, PhaseLockConfig, PhaseLockSummary};
use super::sched::RealtimeOptions;

/// What the real-time run clock does beyond sleeping.
#[derive(Debug, Clone, Default)]
pub struct RealTimeSetup {
    /// Spin this long before each deadline, ns (0: plain absolute sleep).
    pub spin_ns: Nanos,
    /// Lock the phase to this stream's arrivals (ticks start `offset` after each).
    pub phase_lock: Option<(ArrivalStamp, PhaseLockSettings)>,
}

/// The phase lock's settings from `[realtime]` (the period comes from the first tick).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhaseLockSettings {
    /// Ticks start this long after each datagram, ns.
    pub offset_ns: Nanos,
    /// The largest correction per tick, ns.
    pub max_step_ns: Nanos,
}

impl RealTimeSetup {
    /// The setup `[realtime]` asks for; the phase lock only with a stream to lock to.
    pub fn from_options(options: &RealtimeOptions, surrogate: Option<ArrivalStamp>) -> Self {
        RealTimeSetup {
            spin_ns: options.spin_ns(),
            phase_lock: surrogate.filter(|_| options.phase_lock).map(|stamp| {
                (
                    stamp,
                    PhaseLockSettings {
                        offset_ns: u64::from(options.phase_offset_us) * 1_000,
                        max_step_ns: u64::from(options.phase_step_max_us) * 1_000,
                    },
                )
            }),
        }
    }
}

/// Paces a run's ticks on a [`Clock`] (see the module docs).
pub struct RunClock {
    clock: Box<dyn Clock + Send>,
    start_ns: Option<Nanos>,
    stamp: Option<(ArrivalStamp, PhaseLockSettings)>,
    phase: Option<PhaseLock>,
    lateness: LatenessHistogram,
    /// The latest tick's deadline and period, not yet judged.
    pending: Option<(Nanos, Nanos)>,
    misses: u64,
    /// The latest tick's lateness (ns).
    last_late_ns: Nanos,
}

impl std::fmt::Debug for RunClock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunClock")
            .field("start_ns", &self.start_ns)
            .field("phase", &self.phase)
            .field("ticks", &self.lateness.count())
            .field("misses", &self.misses)
            .finish_non_exhaustive()
    }
}

impl RunClock {
    /// Lock step (the simulation): simulated time that moves only to each deadline.
    pub fn lock_step() -> Self {
        Self::on(SimClock::new(), RealTimeSetup::default())
    }

    /// Real time on the machine's monotonic clock, with the setup's spin and phase lock.
    pub fn real_time(setup: RealTimeSetup) -> Self {
        let clock = SpinningClock {
            spin_ns: setup.spin_ns,
        };
        Self::on(clock, setup)
    }

    /// Ticks on `clock` with the setup's phase lock (its spin is the clock's business).
    pub fn on(clock: impl Clock + Send + 'static, setup: RealTimeSetup) -> Self {
        RunClock {
            clock: Box::new(clock),
            start_ns: None,
            stamp: setup.phase_lock,
            phase: None,
            lateness: LatenessHistogram::new(),
            pending: None,
            misses: 0,
            last_late_ns: 0,
        }
    }

    /// The lateness of every tick so far.
    pub fn lateness(&self) -> &LatenessHistogram {
        &self.lateness
    }

    /// The latest [`RunClock::wait_for_tick`]'s lateness, as it returned it (s; 0 before tick 0).
    pub fn last_lateness_s(&self) -> f64 {
        self.last_late_ns as f64 / 1e9
    }

    /// What the phase lock did (None without one).
    pub fn phase_lock(&self) -> Option<PhaseLockSummary> {
        self.phase.as_ref().map(PhaseLock::summary)
    }

    /// Ticks that missed their deadline ([`Lateness::is_miss`]); the latest tick is judged now.
    pub fn misses(&self) -> u64 {
        self.misses + u64::from(self.pending.is_some_and(|p| self.missed(p)))
    }

    fn missed(&self, (deadline, period): (Nanos, Nanos)) -> bool {
        Lateness::of(self.clock.now(), deadline).is_miss(period)
    }

    /// Waits until tick `tick` (period `period_s`) is due; returns its lateness (s, ≥ 0).
    pub fn wait_for_tick(&mut self, tick: u64, period_s: f64) -> f64 {
        if let Some(previous) = self.pending.take() {
            self.misses += u64::from(self.missed(previous));
        }
        let period_ns = (period_s * 1e9).round().max(1.0) as Nanos;
        if self.start_ns.is_none() {
            self.start_ns = Some(self.aligned_start(period_ns));
        }
        let start = self.start_ns.unwrap_or_default();
        let nominal = start + tick * period_ns;
        let deadline = nominal.saturating_add_signed(self.phase_shift(period_ns, nominal));
        let woke = self.clock.sleep_until(deadline);
        let late = woke.saturating_sub(deadline);
        self.lateness.record(late);
        self.pending = Some((deadline, period_ns));
        self.last_late_ns = late;
        late as f64 / 1e9
    }

    /// The phase lock's shift of the deadline `nominal` (0 without a stream to lock to).
    fn phase_shift(&mut self, period_ns: Nanos, nominal: Nanos) -> i64 {
        let Some((stamp, settings)) = &self.stamp else {
            return 0;
        };
        let lock = self.phase.get_or_insert_with(|| {
            PhaseLock::new(PhaseLockConfig {
                period_ns,
                offset_ns: settings.offset_ns,
                max_step_ns: settings.max_step_ns,
            })
        });
        lock.next_shift(stamp.read(), nominal)
    }

    /// Tick 0's time: now, or with a phase lock the first arrival within [`ALIGN_PERIODS`]
    /// periods plus the lock's offset, so that the lock starts in phase instead of slewing
    /// (≤ `phase_step_max_us` per tick) for up to a second while every datagram waits.
    fn aligned_start(&self, period_ns: Nanos) -> Nanos {
        let now = self.clock.now();
        let Some((stamp, settings)) = &self.stamp else {
            return now;
        };
        let seen = stamp.read().map_or(0, |a| a.count);
        let give_up = now + ALIGN_PERIODS * period_ns;
        loop {
            if let Some(a) = stamp.read().filter(|a| a.count > seen) {
                return a.newest_ns + settings.offset_ns;
            }
            let t = self.clock.now();
            if t >= give_up {
                return t;
            }
            self.clock.sleep_until(t + ALIGN_POLL_NS);
        }
    }
}

/// How long tick 0 waits for a first arrival to align to (periods).
const ALIGN_PERIODS: u64 = 3;
/// How often it looks (ns).
const ALIGN_POLL_NS: Nanos = 50_000;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::{MonotonicClock, PhaseLockState};
    use std::time::{Duration, Instant};

    const MS: Nanos = 1_000_000;

    #[test]
    fn lock_step_never_waits_nor_misses() {
        let mut c = RunClock::lock_step();
        let t0 = Instant::now();
        assert_eq!(c.wait_for_tick(0, 0.01), 0.0);
        assert_eq!(c.wait_for_tick(1_000_000, 0.01), 0.0);
        assert!(t0.elapsed() < Duration::from_secs(1));
        assert_eq!(c.misses(), 0);
        assert_eq!(c.lateness().max_ns(), 0);
    }

    #[test]
    fn a_tick_that_finishes_after_the_next_deadline_is_a_miss() {
        // 10 ms ticks on a simulated clock; the tick's "work" advances it.
        let clock = SimClock::new();
        let work = clock.clone();
        let mut c = RunClock::on(clock, RealTimeSetup::default());
        c.wait_for_tick(0, 0.01);
        work.advance(9 * MS); // on time
        c.wait_for_tick(1, 0.01);
        work.advance(11 * MS); // starts on time, finishes 1 ms after tick 2's deadline: a miss
        let late = c.wait_for_tick(2, 0.01);
        assert!((late - 1e-3).abs() < 1e-12, "{late}");
        assert_eq!(c.misses(), 1);
        // Tick 2 started 1 ms late and finishes within its period: no miss.
        work.advance(8 * MS);
        c.wait_for_tick(3, 0.01);
        assert_eq!(c.misses(), 1);
        // The last tick is judged when the misses are asked for.
        work.advance(10 * MS + 1);
        assert_eq!(c.misses(), 2);
    }

    #[test]
    fn real_time_keeps_absolute_deadlines_and_records_lateness() {
        let mut c = RunClock::real_time(RealTimeSetup::default());
        let t0 = Instant::now();
        for k in 0..5 {
            let late = c.wait_for_tick(k, 0.002);
            assert!(late >= 0.0);
        }
        // Five ticks of 2 ms: the fifth is due 8 ms after the first.
        assert!(t0.elapsed() >= Duration::from_millis(8));
        assert_eq!(c.lateness().count(), 5);
        assert!(c.phase_lock().is_none());
    }

    #[test]
    fn the_phase_lock_follows_a_stream_and_reports() {
        // A "datagram" 3 ms into every 5 ms period, published ahead of time from a thread.
        let stamp = ArrivalStamp::new();
        let options = RealtimeOptions {
            spin_us: 100,
            phase_offset_us: 500,
            phase_step_max_us: 200,
            ..RealtimeOptions::default()
        };
        let mut c = RunClock::real_time(RealTimeSetup::from_options(&options, Some(stamp.clone())));
        let period_s = 0.005;
        let rt_clock = MonotonicClock::new();
        let mut starts = Vec::new();
        for k in 0..120 {
            c.wait_for_tick(k, period_s);
            let now = rt_clock.now();
            starts.push(now);
            // The stream: arrivals at a fixed phase, newest before now.
            let first = starts[0] + 3_000_000;
            if now >= first {
                let j = (now - first) / 5_000_000;
                stamp.publish(first + j * 5_000_000);
            }
        }
        let s = c.phase_lock().expect("a phase lock");
        assert_eq!(s.state, PhaseLockState::Locked, "{s:?}");
        // The last ticks start ~0.5 ms after an arrival (3.5 ms into each period).
        let phase_ms = |t: u64| ((t - starts[0]) % 5_000_000) as f64 / 1e6;
        let late: Vec<f64> = starts[100..].iter().map(|&t| phase_ms(t)).collect();
        let median = {
            let mut v = late.clone();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        assert!(
            (median - 3.5).abs() < 0.3,
            "tick phase {median} ms, want 3.5: {late:?}"
        );
    }

    #[test]
    fn no_stream_or_phase_lock_off_means_no_lock() {
        let off = RealtimeOptions {
            phase_lock: false,
            ..RealtimeOptions::default()
        };
        assert!(
            RealTimeSetup::from_options(&off, Some(ArrivalStamp::new()))
                .phase_lock
                .is_none()
        );
        let on = RealtimeOptions::default();
        assert!(RealTimeSetup::from_options(&on, None).phase_lock.is_none());
        let s = RealTimeSetup::from_options(&on, Some(ArrivalStamp::new()));
        assert_eq!(s.phase_lock.unwrap().1.offset_ns, 500_000);
    }
}
