//! Per-stream watchdogs: a stream is **lost** when its newest good sample is too old (silent
//! device) or when it has sent too much garbage since its last good sample (babbling device).
//!
//! Times are the loop's clock ([`Nanos`]), so the same code runs on the machine's monotonic clock
//! and on a simulated clock in tests. The garbage count is the decoder's own "since last good"
//! counter (bad datagrams for UDP links; bad frames plus garbage bytes for serial links, see
//! `docs/protocols.md`), fed with [`StreamWatchdog::set_garbage_since_good`] or counted here with
//! [`StreamWatchdog::garbage`].
//!
//! Health is not latched: a good sample after a loss makes the stream [`StreamHealth::Good`]
//! again, and [`StreamWatchdog::losses`] counts the transitions into `Lost`. What a loss means
//! (hold the reel, ramp to neutral, stop) is the runner's decision.

use serde::Serialize;

use super::clock::{NANOS_PER_S, Nanos};

/// A stream's limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct WatchdogLimits {
    /// The newest good sample may be at most this old, ns.
    pub max_age_ns: Nanos,
    /// At most this much garbage since the newest good sample.
    pub garbage_limit: u64,
}

impl WatchdogLimits {
    /// Limits from a maximum age in seconds (finite, > 0) and a garbage limit.
    pub fn from_seconds(max_age_s: f64, garbage_limit: u64) -> Self {
        Self {
            max_age_ns: (max_age_s * NANOS_PER_S as f64).round() as Nanos,
            garbage_limit,
        }
    }
}

/// Why a stream is lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LostReason {
    /// No good sample since the watchdog started, for longer than the maximum age.
    NeverHeard,
    /// The newest good sample is older than the maximum age.
    Stale {
        /// Its age, ns.
        age_ns: Nanos,
    },
    /// More garbage than the limit since the newest good sample.
    Garbage {
        /// The garbage count.
        since_good: u64,
    },
}

impl std::fmt::Display for LostReason {
    /// `never heard from`, `stale: newest good sample 0.25 s old`, `garbage: 12 bad since the
    /// newest good sample`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LostReason::NeverHeard => f.write_str("never heard from"),
            LostReason::Stale { age_ns } => write!(
                f,
                "stale: newest good sample {} s old",
                *age_ns as f64 / NANOS_PER_S as f64
            ),
            LostReason::Garbage { since_good } => write!(
                f,
                "garbage: {since_good} bad datagrams, frames or bytes since the newest good sample"
            ),
        }
    }
}

/// A stream's health.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StreamHealth {
    /// No good sample yet, but the stream has not been waited on longer than its maximum age.
    Waiting,
    /// Fresh, and not babbling.
    Good,
    /// Lost.
    Lost(LostReason),
}

/// The watchdog of one input stream.
#[derive(Debug, Clone)]
pub struct StreamWatchdog {
    limits: WatchdogLimits,
    started_ns: Nanos,
    last_good_ns: Option<Nanos>,
    garbage_since_good: u64,
    health: StreamHealth,
    losses: u64,
    good_samples: u64,
}

impl StreamWatchdog {
    /// A watchdog started at `now_ns`.
    pub fn new(limits: WatchdogLimits, now_ns: Nanos) -> Self {
        Self {
            limits,
            started_ns: now_ns,
            last_good_ns: None,
            garbage_since_good: 0,
            health: StreamHealth::Waiting,
            losses: 0,
            good_samples: 0,
        }
    }

    /// The limits.
    pub fn limits(&self) -> WatchdogLimits {
        self.limits
    }

    /// A good sample arrived at `now_ns`: the garbage count starts over.
    pub fn good(&mut self, now_ns: Nanos) {
        self.last_good_ns = Some(self.last_good_ns.map_or(now_ns, |t| t.max(now_ns)));
        self.garbage_since_good = 0;
        self.good_samples += 1;
    }

    /// `count` more units of garbage (bad datagrams, bad frames, garbage bytes).
    pub fn garbage(&mut self, count: u64) {
        self.garbage_since_good = self.garbage_since_good.saturating_add(count);
    }

    /// Takes the decoder's own "since last good" count.
    pub fn set_garbage_since_good(&mut self, count: u64) {
        self.garbage_since_good = count;
    }

    /// Time of the newest good sample.
    pub fn last_good_ns(&self) -> Option<Nanos> {
        self.last_good_ns
    }

    /// Age of the newest good sample at `now_ns` (since the start when there is none).
    pub fn age_ns(&self, now_ns: Nanos) -> Nanos {
        now_ns.saturating_sub(self.last_good_ns.unwrap_or(self.started_ns))
    }

    /// Good samples seen.
    pub fn good_samples(&self) -> u64 {
        self.good_samples
    }

    /// Transitions into [`StreamHealth::Lost`] so far.
    pub fn losses(&self) -> u64 {
        self.losses
    }

    /// The health as of the last [`StreamWatchdog::check`].
    pub fn health(&self) -> StreamHealth {
        self.health
    }

    /// Evaluates the stream at `now_ns` (call once per tick) and returns its health.
    pub fn check(&mut self, now_ns: Nanos) -> StreamHealth {
        let age_ns = self.age_ns(now_ns);
        let health = if self.garbage_since_good > self.limits.garbage_limit {
            StreamHealth::Lost(LostReason::Garbage {
                since_good: self.garbage_since_good,
            })
        } else if age_ns > self.limits.max_age_ns {
            StreamHealth::Lost(match self.last_good_ns {
                None => LostReason::NeverHeard,
                Some(_) => LostReason::Stale { age_ns },
            })
        } else if self.last_good_ns.is_none() {
            StreamHealth::Waiting
        } else {
            StreamHealth::Good
        };
        if matches!(health, StreamHealth::Lost(_)) && !matches!(self.health, StreamHealth::Lost(_))
        {
            self.losses += 1;
        }
        self.health = health;
        health
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::clock::{Clock, SimClock};

    const MS: Nanos = 1_000_000;

    fn limits() -> WatchdogLimits {
        WatchdogLimits::from_seconds(0.1, 5)
    }

    #[test]
    fn from_seconds_rounds_to_nanoseconds() {
        assert_eq!(limits().max_age_ns, 100 * MS);
    }

    #[test]
    fn lost_reasons_read_as_text() {
        let stale = LostReason::Stale { age_ns: 250 * MS };
        assert_eq!(stale.to_string(), "stale: newest good sample 0.25 s old");
        assert_eq!(LostReason::NeverHeard.to_string(), "never heard from");
        let garbage = LostReason::Garbage { since_good: 12 }.to_string();
        assert!(garbage.starts_with("garbage: 12 bad"), "{garbage}");
    }

    #[test]
    fn waiting_then_never_heard() {
        let clock = SimClock::new();
        clock.advance(7 * MS);
        let mut w = StreamWatchdog::new(limits(), clock.now());
        clock.advance(100 * MS);
        assert_eq!(
            w.check(clock.now()),
            StreamHealth::Waiting,
            "exactly max age is fine"
        );
        clock.advance(1);
        assert_eq!(
            w.check(clock.now()),
            StreamHealth::Lost(LostReason::NeverHeard)
        );
        assert_eq!(w.losses(), 1);
    }

    #[test]
    fn a_silent_stream_goes_stale_and_recovers() {
        let clock = SimClock::new();
        let mut w = StreamWatchdog::new(limits(), clock.now());
        for _ in 0..10 {
            clock.advance(10 * MS);
            w.good(clock.now());
            assert_eq!(w.check(clock.now()), StreamHealth::Good);
        }
        clock.advance(150 * MS);
        assert_eq!(
            w.check(clock.now()),
            StreamHealth::Lost(LostReason::Stale { age_ns: 150 * MS })
        );
        // Still lost on the next check: one loss, not two.
        clock.advance(MS);
        assert!(matches!(w.check(clock.now()), StreamHealth::Lost(_)));
        assert_eq!(w.losses(), 1);
        w.good(clock.now());
        assert_eq!(w.check(clock.now()), StreamHealth::Good);
        assert_eq!(w.good_samples(), 11);
    }

    #[test]
    fn a_babbling_stream_is_lost_past_the_garbage_limit() {
        let clock = SimClock::new();
        let mut w = StreamWatchdog::new(limits(), clock.now());
        w.good(clock.now());
        w.garbage(5);
        assert_eq!(
            w.check(clock.now()),
            StreamHealth::Good,
            "at the limit is fine"
        );
        w.garbage(1);
        assert_eq!(
            w.check(clock.now()),
            StreamHealth::Lost(LostReason::Garbage { since_good: 6 })
        );
        // A decoder's count takes over; a good sample clears it.
        w.set_garbage_since_good(2);
        assert_eq!(w.check(clock.now()), StreamHealth::Good);
        w.set_garbage_since_good(50);
        w.good(clock.now());
        assert_eq!(w.check(clock.now()), StreamHealth::Good);
        assert_eq!(w.losses(), 1);
    }

    #[test]
    fn out_of_order_good_times_do_not_make_a_stream_older() {
        let mut w = StreamWatchdog::new(limits(), 0);
        w.good(50 * MS);
        w.good(20 * MS);
        assert_eq!(w.last_good_ns(), Some(50 * MS));
        assert_eq!(w.age_ns(60 * MS), 10 * MS);
    }
}
