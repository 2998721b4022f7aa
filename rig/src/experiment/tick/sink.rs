//! Sink stage: the tick's row to `samples.csv` and its events to `events.csv`, through the
//! [`Logger`] (whose thread formats and writes them, and solves the theory columns).
//!
//! Input: the tick's values ([`RowInputs`]: the pose, geometry, readings, truth, estimate,
//! control report, mode, lateness) and the tick's [`TickEvents`]; the backend's notes (device
//! faults as `fault`, the rest as `info` events). Output: one row per tick and the events in the
//! order the stages raised them. Nothing here allocates per tick but the events' own texts.

use super::TickEvents;
use crate::experiment::logger::{EventDetail, EventKind, Logger};
use crate::experiment::row::{RowInputs, build_row};
use crate::experiment::seams::{Backend, NoteKind};

/// The sink over the run's logger.
pub struct Sink<'a> {
    logger: &'a mut Logger,
}

impl<'a> Sink<'a> {
    /// The sink writing to `logger`.
    pub fn new(logger: &'a mut Logger) -> Self {
        Sink { logger }
    }

    /// The tick's row.
    pub fn row(&mut self, inputs: RowInputs<'_>) {
        self.logger.sample(&build_row(inputs));
    }

    /// Hands the buffered events to the logger (and empties the buffer).
    pub fn flush(&mut self, events: &mut TickEvents) {
        events.drain_into(self.logger);
    }

    /// One event now (outside the tick's stages: the run's start and end).
    pub fn event(&mut self, t_s: f64, kind: EventKind, detail: EventDetail) {
        self.logger.event(t_s, kind, detail);
    }
}

/// The backend's notes raised since the last call, as events at `t_s`.
pub fn notes(backend: &mut dyn Backend, t_s: f64, events: &mut TickEvents) {
    backend.drain_notes(&mut |kind, text| {
        let (kind, detail) = note_event(kind, text);
        events.push(t_s, kind, detail);
    });
}

/// The event of one backend note: a device fault is a `fault`, a warning an `info` marked so.
pub fn note_event(kind: NoteKind, text: &str) -> (EventKind, EventDetail) {
    let (kind, text) = match kind {
        NoteKind::Info => (EventKind::Info, text.to_owned()),
        NoteKind::Warning => (EventKind::Info, format!("warning: {text}")),
        NoteKind::Fault => (EventKind::Fault, text.to_owned()),
    };
    (kind, EventDetail::Text(text))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notes_become_fault_and_info_events() {
        let text = |d: EventDetail| match d {
            EventDetail::Text(t) => t,
            other => panic!("{other:?}"),
        };
        let (k, d) = note_event(NoteKind::Fault, "spool drive lost");
        assert_eq!(
            (k, text(d)),
            (EventKind::Fault, "spool drive lost".to_owned())
        );
        let (k, d) = note_event(NoteKind::Warning, "actuators log-only");
        assert_eq!(
            (k, text(d)),
            (EventKind::Info, "warning: actuators log-only".to_owned())
        );
        let (k, d) = note_event(NoteKind::Info, "links up");
        assert_eq!((k, text(d)), (EventKind::Info, "links up".to_owned()));
    }
}
