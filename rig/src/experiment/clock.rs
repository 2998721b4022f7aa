//! The run's clock: when each tick may start.
//!
//! Tick `k` is due at `k / tick_rate_hz` seconds after the run start. [`SimClock`] (lock step)
//! never waits and reports zero lateness. [`MonotonicClock`] (real time, `backend = "hw"`) sleeps
//! to **absolute** deadlines on `CLOCK_MONOTONIC` with `clock_nanosleep(TIMER_ABSTIME)` (the
//! `rt` path: no drift, no relative-sleep error), optionally to `deadline − spin` and then spins
//! ([`RealtimeOptions::spin_us`]); it records every tick's lateness in a fixed histogram
//! (allocated once, so recording never allocates) and, with a surrogate stream, slews the tick
//! phase with an [`rt::PhaseLock`] so that ticks start `phase_offset_us` after each datagram.
//!
//! Deadlines: `start + k·period + shift`, `start` = the first call, `shift` the phase lock's
//! (0 without one; bounded change per tick). Lateness = wake-up − deadline (s, ≥ 0).
//! The thread's scheduling and timer slack are not set here: see [`rt::ThreadRealtime`]
//! (execute.rs applies `[realtime]` on the thread that runs the loop).

use crate::rt::{
    self, ArrivalStamp, Clock as _, LatenessHistogram, Nanos, PhaseLock, PhaseLockConfig,
    RealtimeOptions,
};

/// A source of tick deadlines.
pub trait Clock {
    /// Waits until tick `tick` (period `period_s`) is due; returns its lateness (s, ≥ 0).
    fn wait_for_tick(&mut self, tick: u64, period_s: f64) -> f64;
}

/// Lock-step simulated time: every tick is due immediately.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimClock;

impl Clock for SimClock {
    fn wait_for_tick(&mut self, _tick: u64, _period_s: f64) -> f64 {
        0.0
    }
}

/// What the real-time clock does beyond sleeping.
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

/// Wall-clock time with absolute deadlines from the first call (see the module docs).
#[derive(Debug)]
pub struct MonotonicClock {
    clock: rt::MonotonicClock,
    start_ns: Option<Nanos>,
    spin_ns: Nanos,
    stamp: Option<(ArrivalStamp, PhaseLockSettings)>,
    phase: Option<PhaseLock>,
    lateness: LatenessHistogram,
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl MonotonicClock {
    /// A clock that starts at its first tick, plain absolute sleeps, no phase lock.
    pub fn new() -> Self {
        Self::with_setup(RealTimeSetup::default())
    }

    /// A clock with a spin and/or a phase lock.
    pub fn with_setup(setup: RealTimeSetup) -> Self {
        MonotonicClock {
            clock: rt::MonotonicClock::new(),
            start_ns: None,
            spin_ns: setup.spin_ns,
            stamp: setup.phase_lock,
            phase: None,
            lateness: LatenessHistogram::new(),
        }
    }

    /// The lateness of every tick so far.
    pub fn lateness(&self) -> &LatenessHistogram {
        &self.lateness
    }

    /// What the phase lock did (None without one).
    pub fn phase_lock(&self) -> Option<rt::PhaseLockSummary> {
        self.phase.as_ref().map(PhaseLock::summary)
    }
}

impl MonotonicClock {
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

impl Clock for MonotonicClock {
    fn wait_for_tick(&mut self, tick: u64, period_s: f64) -> f64 {
        let period_ns = (period_s * 1e9).round().max(1.0) as Nanos;
        if self.start_ns.is_none() {
            self.start_ns = Some(self.aligned_start(period_ns));
        }
        let start = self.start_ns.unwrap_or_default();
        let nominal = start + tick * period_ns;
        let shift = match &self.stamp {
            Some((stamp, settings)) => {
                let lock = self.phase.get_or_insert_with(|| {
                    PhaseLock::new(PhaseLockConfig {
                        period_ns,
                        offset_ns: settings.offset_ns,
                        max_step_ns: settings.max_step_ns,
                    })
                });
                lock.next_shift(stamp.read(), nominal)
            }
            None => 0,
        };
        let deadline = nominal.saturating_add_signed(shift);
        let woke = self.clock.sleep_until_spinning(deadline, self.spin_ns);
        let late = woke.saturating_sub(deadline);
        self.lateness.record(late);
        late as f64 / 1e9
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn sim_clock_never_waits() {
        let mut c = SimClock;
        assert_eq!(c.wait_for_tick(1_000_000, 0.01), 0.0);
    }

    #[test]
    fn monotonic_clock_keeps_absolute_deadlines_and_records_lateness() {
        let mut c = MonotonicClock::new();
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
        let mut c =
            MonotonicClock::with_setup(RealTimeSetup::from_options(&options, Some(stamp.clone())));
        let period_s = 0.005;
        let rt_clock = rt::MonotonicClock::new();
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
        assert_eq!(s.state, rt::PhaseLockState::Locked, "{s:?}");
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
