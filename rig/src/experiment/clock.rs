//! The run's clock: when each tick may start.
//!
//! Tick `k` is due at `k / tick_rate_hz` seconds after the run start. [`SimClock`] (lock step)
//! never waits and reports zero lateness; [`MonotonicClock`] (real time) sleeps to absolute
//! deadlines on `std::time::Instant` (so errors do not accumulate) and reports how late the tick
//! started.

use std::time::{Duration, Instant};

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

/// Wall-clock time with absolute deadlines from the first call.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock {
    start: Option<Instant>,
}

impl MonotonicClock {
    /// A clock that starts at its first tick.
    pub fn new() -> Self {
        MonotonicClock { start: None }
    }
}

impl Clock for MonotonicClock {
    fn wait_for_tick(&mut self, tick: u64, period_s: f64) -> f64 {
        let start = *self.start.get_or_insert_with(Instant::now);
        let deadline = start + Duration::from_secs_f64(tick as f64 * period_s);
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
        }
        Instant::now()
            .saturating_duration_since(deadline)
            .as_secs_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_never_waits() {
        let mut c = SimClock;
        assert_eq!(c.wait_for_tick(1_000_000, 0.01), 0.0);
    }

    #[test]
    fn monotonic_clock_keeps_absolute_deadlines() {
        let mut c = MonotonicClock::new();
        let t0 = Instant::now();
        for k in 0..5 {
            let late = c.wait_for_tick(k, 0.002);
            assert!(late >= 0.0);
        }
        // Five ticks of 2 ms: the fifth is due 8 ms after the first.
        assert!(t0.elapsed() >= Duration::from_millis(8));
    }
}
