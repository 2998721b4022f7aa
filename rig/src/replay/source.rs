//! The replay's side of the seam: a [`ReplayBackend`] that hands back a [`Recording`]'s readings,
//! truth, failures, fault-injection outcomes and notes tick by tick, and a [`ReplayClock`] that
//! returns the recorded lateness without waiting. This is the only file of the replay that knows
//! the seam's traits.
//!
//! The commands the tick sends are ignored: replay is open loop (recorded readings, new
//! commands). With the run's own configuration the commands equal the recorded ones, so the
//! replay is the run again. A replay that goes on past the recording's last tick (an override
//! that stops later) ends there with an error naming the tick.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use super::codec::{EventRecord, EventWhat};
use super::file::Recording;
use crate::experiment::clock::Clock;
use crate::experiment::seams::{Actuation, Backend, NoteKind, Readings, Truth};
use crate::experiment::spec::FaultSpec;

/// The recorded run as a backend (module docs).
pub struct ReplayBackend {
    recording: Arc<Recording>,
    /// Ticks advanced so far.
    next: usize,
    /// Events not yet handed back, in file order.
    events: VecDeque<EventRecord>,
    /// `drain_notes` calls so far.
    drains: u32,
    truth: Option<Truth>,
    stop_flag: Arc<AtomicBool>,
}

impl ReplayBackend {
    /// Replays `recording`; sets `stop_flag` at the tick where the run saw its stop flag.
    pub fn new(recording: Arc<Recording>, stop_flag: Arc<AtomicBool>) -> Self {
        let events = recording.events.iter().cloned().collect();
        ReplayBackend {
            recording,
            next: 0,
            events,
            drains: 0,
            truth: None,
            stop_flag,
        }
    }

    /// Takes the first pending event of `tick` that `wanted` accepts.
    fn take(&mut self, tick: u64, wanted: impl Fn(&EventWhat) -> bool) -> Option<EventWhat> {
        let i = self
            .events
            .iter()
            .position(|e| e.tick == tick && wanted(&e.what))?;
        self.events.remove(i).map(|e| e.what)
    }
}

impl Backend for ReplayBackend {
    fn advance(
        &mut self,
        _dt_s: f64,
        _command: &Actuation,
        out: &mut Readings,
    ) -> Result<(), String> {
        let k = self.next;
        let Some(t) = self.recording.ticks.get(k) else {
            return Err(format!(
                "the recording ends after tick {} (t = {:.2} s): nothing to replay beyond",
                k.saturating_sub(1),
                k as f64 / self.recording.header.tick_rate_hz
            ));
        };
        self.next += 1;
        out.clear();
        out.surrogate = t.readings.surrogate;
        out.mocap = t.readings.mocap;
        out.dgps.extend_from_slice(&t.readings.dgps);
        out.imu1 = t.readings.imu1;
        out.imu2 = t.readings.imu2;
        out.reel = t.readings.reel;
        out.sliders_m = t.readings.sliders_m;
        self.truth = t.truth;
        if t.signal {
            self.stop_flag.store(true, Ordering::Relaxed);
        }
        match self.take(k as u64, |w| matches!(w, EventWhat::AdvanceFailed(_))) {
            Some(EventWhat::AdvanceFailed(why)) => Err(why),
            _ => Ok(()),
        }
    }

    fn truth(&self) -> Option<Truth> {
        self.truth
    }

    fn inject(&mut self, _fault: &FaultSpec) -> Result<(), String> {
        let tick = self.next as u64;
        match self.take(tick, |w| matches!(w, EventWhat::Injected(_))) {
            Some(EventWhat::Injected(outcome)) => outcome,
            _ => Err(format!(
                "the recording has no outcome for this injection at tick {tick}"
            )),
        }
    }

    fn actuate(&mut self, _command: &Actuation) -> Result<(), String> {
        let tick = self.next.saturating_sub(1) as u64;
        match self.take(tick, |w| matches!(w, EventWhat::ActuateFailed(_))) {
            Some(EventWhat::ActuateFailed(why)) => Err(why),
            _ => Ok(()),
        }
    }

    fn start(&mut self) -> Result<(), String> {
        match self.take(0, |w| matches!(w, EventWhat::StartFailed(_))) {
            Some(EventWhat::StartFailed(why)) => Err(why),
            _ => Ok(()),
        }
    }

    fn drain_notes(&mut self, sink: &mut dyn FnMut(NoteKind, &str)) {
        let drain = self.drains;
        self.drains += 1;
        while let Some(i) = self
            .events
            .iter()
            .position(|e| matches!(e.what, EventWhat::Note { drain: d, .. } if d == drain))
        {
            if let Some(EventRecord {
                what: EventWhat::Note { kind, text, .. },
                ..
            }) = self.events.remove(i)
            {
                sink(kind, &text);
            }
        }
    }
}

/// The recorded lateness of each tick, at once (0 past the recording).
#[derive(Debug, Clone)]
pub struct ReplayClock {
    recording: Arc<Recording>,
}

impl ReplayClock {
    /// The clock of `recording`.
    pub fn new(recording: Arc<Recording>) -> Self {
        ReplayClock { recording }
    }
}

impl Clock for ReplayClock {
    fn wait_for_tick(&mut self, tick: u64, _period_s: f64) -> f64 {
        usize::try_from(tick)
            .ok()
            .and_then(|k| self.recording.ticks.get(k))
            .map_or(0.0, |t| t.lateness_s)
    }
}
