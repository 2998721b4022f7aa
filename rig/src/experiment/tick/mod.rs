//! The tick's owned stages: [`super::runner::run_loop`] calls them in this order, once per tick
//! `k` (lock step or real time, `t = k / tick_rate_hz`):
//!
//! | stage | owns | in → out |
//! |---|---|---|
//! | [`faults`] | the injected faults, sorted, with their due ticks | tick → faults injected (events) |
//! | [`pose`] | profile, ramp-in, previous pose, pose range, IK, last good geometry | `t_s`, the stop → [`pose::PoseStep`] |
//! | [`estimation`] | feedback processor, filter, gate, hold, `filter_started`, `dgps_dropped` | readings, geometry → [`estimation::Estimate`] (events) |
//! | [`control`] | the reel controller, its divider, the demand and the last report | estimate, who is in charge → spool demand |
//! | [`super::supervisor`] | the limits and the pay-out latch | measurements → verdict |
//! | [`stopping`] | the stop, its at-rest and end ticks, the mode | verdict, signal, run end → the stop's pose and reel (events) |
//! | [`sink`] | the logger | the tick's values → `samples.csv` row; the tick's events → `events.csv` |
//!
//! Every stage reports its events into one [`TickEvents`] buffer (allocated once, cleared every
//! tick) in the order they happen; the sink hands them to the logger at the end of the tick (and
//! after an early exit), so `events.csv` is written in the same order as when each stage wrote
//! to the logger itself. Times: run time in s (`t_s` the tick's start, `t_end_s` its end);
//! frames and units are those of [`crate::msg`] (world z up, Δ = UAV − reel exit, SI).

pub mod control;
pub mod estimation;
pub mod faults;
pub mod pose;
pub mod sink;
pub mod stopping;

use super::logger::{Event, EventDetail, EventKind, Logger};

/// Events buffered per tick: the loop holds one ([`TickEvents::with_capacity`]), every stage
/// pushes into it, the sink drains it into the logger. Draining keeps the capacity, so a steady
/// tick does not allocate for its events.
#[derive(Debug, Default)]
pub struct TickEvents {
    list: Vec<Event>,
}

impl TickEvents {
    /// An empty buffer with room for `capacity` events.
    pub fn with_capacity(capacity: usize) -> Self {
        TickEvents {
            list: Vec::with_capacity(capacity),
        }
    }

    /// Adds an event at run time `t_s`.
    pub fn push(&mut self, t_s: f64, kind: EventKind, detail: EventDetail) {
        self.list.push(Event { t_s, kind, detail });
    }

    /// The events since the last drain, oldest first.
    pub fn as_slice(&self) -> &[Event] {
        &self.list
    }

    /// Hands every event to `logger`, oldest first, and empties the buffer.
    pub fn drain_into(&mut self, logger: &mut Logger) {
        for e in self.list.drain(..) {
            logger.event(e.t_s, e.kind, e.detail);
        }
    }

    /// Empties the buffer (tests and callers that do not log).
    pub fn clear(&mut self) {
        self.list.clear();
    }
}

/// The times of tick `k`: its start `k / rate` (the row's `t_s`) and its end `(k + 1) / rate`
/// (the readings' time), both computed as `index / rate` so that `2999 / 100` prints as `29.99`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickTime {
    /// The tick index `k`.
    pub index: u64,
    /// The tick's start (s).
    pub start_s: f64,
    /// The tick's end (s).
    pub end_s: f64,
}

impl TickTime {
    /// Tick `index` at `rate_hz`.
    pub fn of(index: u64, rate_hz: f64) -> Self {
        TickTime {
            index,
            start_s: index as f64 / rate_hz,
            end_s: (index + 1) as f64 / rate_hz,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_times_are_index_over_rate() {
        let t = TickTime::of(2999, 100.0);
        assert_eq!((t.start_s, t.end_s), (29.99, 30.0));
        assert_eq!(TickTime::of(0, 100.0).start_s, 0.0);
    }

    #[test]
    fn events_keep_their_order_and_the_buffer_its_capacity() {
        let mut events = TickEvents::with_capacity(8);
        events.push(1.0, EventKind::Info, EventDetail::Signal);
        events.push(0.5, EventKind::Mode, EventDetail::Signal);
        let kinds: Vec<_> = events.as_slice().iter().map(|e| e.kind).collect();
        assert_eq!(kinds, [EventKind::Info, EventKind::Mode]);
        let capacity = events.list.capacity();
        events.clear();
        assert!(events.as_slice().is_empty());
        assert_eq!(events.list.capacity(), capacity);
    }
}
