//! Fault injection stage: the experiment's `[[faults]]`, sorted by `at_s`, each due at the start
//! of the tick `due_tick(at_s)` ([`crate::experiment::ticks::due_tick`]).
//!
//! Input: the tick index and its start `t_s` (s), the backend's fault injection (simulation
//! only; asked once per due fault, as a replay backend answers per fault). Output: the faults injected (each an `inject` event at `t_s`), or on a backend without
//! fault injection an `info` event saying the fault was not injected.

use super::TickEvents;
use crate::experiment::logger::{EventDetail, EventKind};
use crate::experiment::seams::FaultInjection;
use crate::experiment::spec::FaultSpec;
use crate::experiment::ticks::due_tick;

/// The faults still to inject, in order.
#[derive(Debug, Clone)]
pub struct FaultSchedule {
    faults: Vec<FaultSpec>,
    due_ticks: Vec<u64>,
    next: usize,
}

impl FaultSchedule {
    /// The schedule of `faults` at `tick_rate_hz`.
    pub fn new(faults: &[FaultSpec], tick_rate_hz: f64) -> Self {
        let mut faults = faults.to_vec();
        faults.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        let due_ticks = faults
            .iter()
            .map(|f| due_tick(f.at_s, tick_rate_hz))
            .collect();
        FaultSchedule {
            faults,
            due_ticks,
            next: 0,
        }
    }

    /// The faults due at or before `tick` and not handed out yet (each once).
    pub fn due(&mut self, tick: u64) -> &[FaultSpec] {
        let from = self.next;
        while self.next < self.faults.len() && self.due_ticks[self.next] <= tick {
            self.next += 1;
        }
        &self.faults[from..self.next]
    }
}

/// Injects one due `fault` at `t_s` into `plant` (the backend's fault injection, asked once per
/// fault), or says in an event that the backend cannot inject it.
pub fn inject(
    fault: &FaultSpec,
    t_s: f64,
    plant: Option<&mut dyn FaultInjection>,
    events: &mut TickEvents,
) {
    match plant {
        Some(plant) => {
            plant.inject(fault);
            events.push(t_s, EventKind::Inject, EventDetail::Fault(*fault));
        }
        None => events.push(
            t_s,
            EventKind::Info,
            EventDetail::Text(
                "fault not injected: faults are injected only into the simulated backend".into(),
            ),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::spec::FaultKind;

    fn fault(at_s: f64) -> FaultSpec {
        FaultSpec {
            at_s,
            kind: FaultKind::SpoolDrive,
            duration_s: None,
            sensor: None,
            slider: None,
        }
    }

    #[derive(Default)]
    struct Plant(Vec<f64>);
    impl FaultInjection for Plant {
        fn inject(&mut self, fault: &FaultSpec) {
            self.0.push(fault.at_s);
        }
    }

    #[test]
    fn faults_come_due_in_time_order_once() {
        let mut s = FaultSchedule::new(&[fault(0.3), fault(0.1), fault(0.1)], 100.0);
        assert!(s.due(9).is_empty());
        assert_eq!(s.due(10).len(), 2);
        assert!(s.due(10).is_empty(), "handed out once");
        assert!(s.due(29).is_empty());
        assert_eq!(s.due(35).iter().map(|f| f.at_s).collect::<Vec<_>>(), [0.3]);
    }

    #[test]
    fn injected_faults_are_events_and_a_backend_without_injection_says_so() {
        let mut plant = Plant::default();
        let mut events = TickEvents::with_capacity(4);
        inject(&fault(0.0), 0.0, Some(&mut plant), &mut events);
        assert_eq!(plant.0, [0.0]);
        assert_eq!(events.as_slice()[0].kind, EventKind::Inject);
        events.clear();
        inject(&fault(0.0), 0.0, None, &mut events);
        assert_eq!(events.as_slice()[0].kind, EventKind::Info);
    }
}
