//! Clocks for the real-time loops: the monotonic clock of the machine and a simulated clock for
//! tests.
//!
//! Time is a [`Nanos`] count (u64 nanoseconds) on one monotonic time line: `CLOCK_MONOTONIC` for
//! [`MonotonicClock`], a counter that starts at 0 for [`SimClock`]. Deadlines are absolute points
//! on that line, so a loop that sleeps to `start + k·period` never accumulates drift.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A time on a clock's monotonic time line, in nanoseconds.
pub type Nanos = u64;

/// Nanoseconds per second.
pub const NANOS_PER_S: u64 = 1_000_000_000;

/// A monotonic clock that can sleep to an absolute deadline.
pub trait Clock {
    /// The current time.
    fn now(&self) -> Nanos;
    /// Sleeps until `deadline` (returns at once if it has passed). Returns the time of waking.
    fn sleep_until(&self, deadline: Nanos) -> Nanos;
}

/// The machine's `CLOCK_MONOTONIC`; sleeps with `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`,
/// resuming after signals (EINTR) so that a wake-up never comes before the deadline.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl MonotonicClock {
    /// The monotonic clock.
    pub fn new() -> Self {
        MonotonicClock
    }
}

fn to_timespec(t: Nanos) -> libc::timespec {
    libc::timespec {
        tv_sec: (t / NANOS_PER_S) as libc::time_t,
        tv_nsec: (t % NANOS_PER_S) as libc::c_long,
    }
}

impl Clock for MonotonicClock {
    fn now(&self) -> Nanos {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: a valid clock id and a pointer to a live timespec.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        debug_assert_eq!(rc, 0, "CLOCK_MONOTONIC is always available on Linux");
        ts.tv_sec as u64 * NANOS_PER_S + ts.tv_nsec as u64
    }

    fn sleep_until(&self, deadline: Nanos) -> Nanos {
        let ts = to_timespec(deadline);
        loop {
            // SAFETY: a valid clock id, flags, a pointer to a live timespec and a null remainder
            // (not used with TIMER_ABSTIME).
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // clock_nanosleep returns the error number itself; EINTR: a signal, sleep again.
            if rc != libc::EINTR {
                break;
            }
        }
        self.now()
    }
}

impl MonotonicClock {
    /// Sleeps (absolute, like [`Clock::sleep_until`]) to `deadline − spin_ns`, then spins on the
    /// clock until `deadline`. The spin trades CPU (`spin_ns` per tick plus what the sleep woke
    /// early) for the wake-up latency of the kernel timer; `spin_ns = 0` is a plain sleep.
    pub fn sleep_until_spinning(&self, deadline: Nanos, spin_ns: Nanos) -> Nanos {
        if spin_ns == 0 {
            return self.sleep_until(deadline);
        }
        let mut now = self.sleep_until(deadline.saturating_sub(spin_ns));
        while now < deadline {
            std::hint::spin_loop();
            now = self.now();
        }
        now
    }
}

/// The monotonic clock with a spin before each deadline
/// ([`MonotonicClock::sleep_until_spinning`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct SpinningClock {
    /// Spin this long before each deadline, ns (0: plain absolute sleep).
    pub spin_ns: Nanos,
}

impl Clock for SpinningClock {
    fn now(&self) -> Nanos {
        MonotonicClock.now()
    }

    fn sleep_until(&self, deadline: Nanos) -> Nanos {
        MonotonicClock.sleep_until_spinning(deadline, self.spin_ns)
    }
}

/// A simulated clock: time moves only when someone sleeps or calls [`SimClock::advance`].
///
/// Clones share one time line, so the tick code can hold a clone and "spend" time with
/// [`SimClock::advance`] (work that takes that long), and a test can make a wake-up late with
/// [`SimClock::set_wake_delay`].
#[derive(Debug, Clone, Default)]
pub struct SimClock {
    now_ns: Arc<AtomicU64>,
    wake_delay_ns: Arc<AtomicU64>,
}

impl SimClock {
    /// A simulated clock at time 0, waking exactly at each deadline.
    pub fn new() -> Self {
        Self::default()
    }

    /// Moves time forward by `d` (work that takes `d`).
    pub fn advance(&self, d: Nanos) {
        self.now_ns.fetch_add(d, Ordering::SeqCst);
    }

    /// From now on every wake-up comes `delay` after its deadline (scheduling latency).
    pub fn set_wake_delay(&self, delay: Nanos) {
        self.wake_delay_ns.store(delay, Ordering::SeqCst);
    }
}

impl Clock for SimClock {
    fn now(&self) -> Nanos {
        self.now_ns.load(Ordering::SeqCst)
    }

    fn sleep_until(&self, deadline: Nanos) -> Nanos {
        let woken = deadline + self.wake_delay_ns.load(Ordering::SeqCst);
        self.now_ns.fetch_max(woken, Ordering::SeqCst);
        self.now()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_clock_sleeps_to_an_absolute_deadline() {
        let clock = MonotonicClock::new();
        let start = clock.now();
        let deadline = start + 2_000_000;
        let woke = clock.sleep_until(deadline);
        assert!(woke >= deadline, "woke {woke} before deadline {deadline}");
        // A deadline in the past returns at once, without going back in time.
        let again = clock.sleep_until(start);
        assert!(again >= woke);
    }

    #[test]
    fn a_spinning_sleep_never_wakes_early() {
        let clock = SpinningClock { spin_ns: 300_000 };
        for _ in 0..5 {
            let deadline = clock.now() + 1_000_000;
            let woke = clock.sleep_until(deadline);
            assert!(woke >= deadline, "woke {woke} before {deadline}");
        }
        // A spin longer than the wait: spins from now.
        let deadline = clock.now() + 100_000;
        assert!(MonotonicClock.sleep_until_spinning(deadline, 5_000_000) >= deadline);
    }

    #[test]
    fn sim_clock_moves_only_when_told() {
        let clock = SimClock::new();
        assert_eq!(clock.now(), 0);
        assert_eq!(clock.sleep_until(1_000), 1_000);
        clock.advance(250);
        assert_eq!(clock.now(), 1_250);
        // A past deadline does not move time back.
        assert_eq!(clock.sleep_until(500), 1_250);
        clock.set_wake_delay(30);
        assert_eq!(clock.sleep_until(2_000), 2_030);
        let shared = clock.clone();
        shared.advance(5);
        assert_eq!(clock.now(), 2_035);
    }
}
