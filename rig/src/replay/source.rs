//! The replay's side of the seam: a [`ReplayBackend`] that hands back a [`Recording`]'s readings,
//! truth, failures, fault-injection outcomes and notes tick by tick, on a run clock that returns
//! the recorded lateness without waiting ([`ScriptedClock`]). This is the only file of the
//! replay that knows the seam's traits.
//!
//! The commands the tick sends are ignored: replay is open loop (recorded readings, new
//! commands). With the run's own configuration the commands equal the recorded ones, so the
//! replay is the run again. A replay that goes on past the recording's last tick (an override
//! that stops later) ends there with an error naming the tick.
//!
//! The recorded run was lock step (it had a simulated plant) when the recording has ground
//! truth or a failed plant step; then [`Backend::stepped`] answers with a plant whose step
//! replays the recorded step failure, so the stop reason comes out as the run's.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use super::codec::{EventRecord, EventWhat, device_error_of};
use super::file::Recording;
use crate::experiment::seams::{
    Actuation, Actuators, Backend, DeviceError, FaultInjection, GroundTruth, Lifecycle, NoteKind,
    Readings, RealTimeReport, Sensors, SteppedPlant,
};
use crate::experiment::spec::FaultSpec;
use crate::plant::PlantError;
use crate::rt::{Clock, Nanos, RealTimeSetup, RunClock};

/// The recorded run as a backend (module docs).
pub struct ReplayBackend {
    recording: Arc<Recording>,
    /// Ticks read so far.
    next: usize,
    /// Events not yet handed back, in file order.
    events: VecDeque<EventRecord>,
    /// `drain_notes` calls so far.
    drains: u32,
    truth: Option<GroundTruth>,
    /// The plant's truth for [`SteppedPlant::truth`] (None: the run was not lock step).
    plant_truth: Option<GroundTruth>,
    stop_flag: Arc<AtomicBool>,
    clock: RunClock,
    late_ns: Arc<AtomicU64>,
}

impl ReplayBackend {
    /// Replays `recording`; sets `stop_flag` at the tick where the run saw its stop flag.
    pub fn new(recording: Arc<Recording>, stop_flag: Arc<AtomicBool>) -> Self {
        let events: VecDeque<EventRecord> = recording.events.iter().cloned().collect();
        let lock_step = events
            .iter()
            .any(|e| matches!(e.what, EventWhat::StepFailed(_)));
        let plant_truth = recording
            .ticks
            .iter()
            .find_map(|t| t.truth)
            .or_else(|| lock_step.then(GroundTruth::default));
        let late_ns = Arc::new(AtomicU64::new(0));
        let clock = RunClock::on(
            ScriptedClock {
                late_ns: late_ns.clone(),
                woke_ns: AtomicU64::new(0),
            },
            RealTimeSetup::default(),
        );
        let mut backend = ReplayBackend {
            recording,
            next: 0,
            events,
            drains: 0,
            truth: None,
            plant_truth,
            stop_flag,
            clock,
            late_ns,
        };
        backend.script_lateness(0);
        backend
    }

    /// Makes the clock's next wait come back as late as tick `k` was (0 past the recording).
    fn script_lateness(&mut self, k: usize) {
        let late_s = self.recording.ticks.get(k).map_or(0.0, |t| t.lateness_s);
        let ns = (late_s * 1e9).round() as u64;
        self.late_ns.store(ns, Ordering::Relaxed);
    }

    /// Takes the first pending event of `tick` that `wanted` accepts.
    fn take(&mut self, tick: u64, wanted: impl Fn(&EventWhat) -> bool) -> Option<EventWhat> {
        let i = self
            .events
            .iter()
            .position(|e| e.tick == tick && wanted(&e.what))?;
        self.events.remove(i).map(|e| e.what)
    }

    /// Whether the run injected a fault at `tick` (`Some(false)`: it refused it).
    fn injected(&self, tick: u64) -> Option<bool> {
        self.events.iter().find_map(|e| match &e.what {
            EventWhat::Injected(outcome) if e.tick == tick => Some(outcome.is_ok()),
            _ => None,
        })
    }
}

impl Sensors for ReplayBackend {
    fn read(&mut self, out: &mut Readings) -> Result<(), DeviceError> {
        let k = self.next;
        let Some(t) = self.recording.ticks.get(k) else {
            return Err(DeviceError::Lost {
                stream: "device",
                reason: format!(
                    "the recording ends after tick {} (t = {:.2} s): nothing to replay beyond",
                    k.saturating_sub(1),
                    k as f64 / self.recording.header.tick_rate_hz
                ),
            });
        };
        self.next += 1;
        out.copy_from(&t.readings);
        self.truth = t.truth;
        if let Some(truth) = t.truth {
            self.plant_truth = Some(truth);
        }
        if t.signal {
            self.stop_flag.store(true, Ordering::Relaxed);
        }
        self.script_lateness(k + 1);
        match self.take(k as u64, |w| matches!(w, EventWhat::AdvanceFailed(_))) {
            Some(EventWhat::AdvanceFailed(why)) => Err(device_error_of(&why)),
            _ => Ok(()),
        }
    }
}

impl Actuators for ReplayBackend {
    fn actuate(&mut self, _command: &Actuation) -> Result<(), DeviceError> {
        let tick = self.next.saturating_sub(1) as u64;
        match self.take(tick, |w| matches!(w, EventWhat::ActuateFailed(_))) {
            Some(EventWhat::ActuateFailed(why)) => Err(device_error_of(&why)),
            _ => Ok(()),
        }
    }
}

impl Lifecycle for ReplayBackend {
    fn start(&mut self) -> Result<(), DeviceError> {
        match self.take(0, |w| matches!(w, EventWhat::StartFailed(_))) {
            Some(EventWhat::StartFailed(why)) => Err(device_error_of(&why)),
            _ => Ok(()),
        }
    }

    fn stop(&mut self) {}
}

impl SteppedPlant for ReplayBackend {
    fn step(&mut self, _dt_s: f64, _slider_setpoints_m: &[f64; 3]) -> Result<(), PlantError> {
        let tick = self.next as u64;
        match self.take(tick, |w| matches!(w, EventWhat::StepFailed(_))) {
            Some(EventWhat::StepFailed(why)) => Err(PlantError::Replayed(why)),
            _ => Ok(()),
        }
    }

    fn truth(&self) -> GroundTruth {
        self.plant_truth.unwrap_or_default()
    }
}

impl FaultInjection for ReplayBackend {
    fn inject(&mut self, _fault: &FaultSpec) {
        // The recorded readings already carry the fault's effect.
        let tick = self.next as u64;
        self.take(tick, |w| matches!(w, EventWhat::Injected(Ok(()))));
    }
}

impl Backend for ReplayBackend {
    fn clock(&mut self) -> &mut RunClock {
        &mut self.clock
    }

    fn is_real_time(&self) -> bool {
        false
    }

    fn stepped(&mut self) -> Option<&mut dyn SteppedPlant> {
        if self.plant_truth.is_some() {
            Some(self)
        } else {
            None
        }
    }

    fn fault_injection(&mut self) -> Option<&mut dyn FaultInjection> {
        let tick = self.next as u64;
        match self.injected(tick) {
            Some(true) => Some(self),
            Some(false) => {
                self.take(tick, |w| matches!(w, EventWhat::Injected(Err(_))));
                None
            }
            // No outcome recorded (an override that injects where the run did not): refused.
            None => None,
        }
    }

    fn truth(&self) -> Option<GroundTruth> {
        self.truth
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

    fn real_time_report(&self) -> Option<RealTimeReport> {
        None
    }
}

/// A clock that never waits: each wake comes exactly the scripted lateness after its deadline,
/// so the [`RunClock`] over it reports the recorded lateness to the nanosecond.
#[derive(Debug)]
pub struct ScriptedClock {
    /// The next wake's lateness (ns), set by the [`ReplayBackend`].
    late_ns: Arc<AtomicU64>,
    /// The last wake (ns).
    woke_ns: AtomicU64,
}

impl Clock for ScriptedClock {
    fn now(&self) -> Nanos {
        self.woke_ns.load(Ordering::Relaxed)
    }

    fn sleep_until(&self, deadline: Nanos) -> Nanos {
        let woke = deadline.saturating_add(self.late_ns.load(Ordering::Relaxed));
        self.woke_ns.store(woke, Ordering::Relaxed);
        woke
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::file::RecordingHeader;
    use crate::replay::record::TickRecord;

    fn recording(lateness_s: &[f64], events: Vec<EventRecord>, truth: bool) -> Arc<Recording> {
        let ticks = lateness_s
            .iter()
            .enumerate()
            .map(|(k, &l)| TickRecord {
                tick: k as u64,
                lateness_s: l,
                truth: truth.then(GroundTruth::default),
                ..TickRecord::default()
            })
            .collect();
        Arc::new(Recording {
            header: RecordingHeader {
                run: "unit".into(),
                start_utc_ns: 0,
                tick_rate_hz: 100.0,
                backend: "hw".into(),
                profile_path: "p.csv".into(),
                profile: Vec::new(),
            },
            ticks,
            events,
        })
    }

    #[test]
    fn the_run_clock_reports_the_recorded_lateness_to_the_bit() {
        // As a real-time run records them: nanoseconds / 1e9.
        let late: Vec<f64> = [0_u64, 1, 999_999, 12_345_678_901, 7]
            .iter()
            .map(|&ns| ns as f64 / 1e9)
            .collect();
        let mut b = ReplayBackend::new(
            recording(&late, Vec::new(), false),
            Arc::new(AtomicBool::new(false)),
        );
        let mut readings = Readings::default();
        for (k, want) in late.iter().enumerate() {
            let got = b.clock().wait_for_tick(k as u64, 0.01);
            assert_eq!(got.to_bits(), want.to_bits(), "tick {k}");
            assert_eq!(b.clock().last_lateness_s().to_bits(), want.to_bits());
            b.read(&mut readings).unwrap();
        }
        assert!(
            b.stepped().is_none(),
            "no truth, no step failure: not lock step"
        );
        assert!(b.fault_injection().is_none());
    }

    #[test]
    fn a_recorded_step_failure_and_injection_come_back_as_the_run_had_them() {
        let text = "plant diverged at t = 0.010 s: tension non-finite";
        let events = vec![
            EventRecord {
                tick: 1,
                what: EventWhat::Injected(Ok(())),
            },
            EventRecord {
                tick: 1,
                what: EventWhat::Injected(Err("refused".into())),
            },
            EventRecord {
                tick: 1,
                what: EventWhat::StepFailed(text.into()),
            },
        ];
        let mut b = ReplayBackend::new(
            recording(&[0.0], events, true),
            Arc::new(AtomicBool::new(false)),
        );
        let mut readings = Readings::default();
        assert_eq!(b.stepped().map(|p| p.step(0.01, &[0.0; 3])), Some(Ok(())));
        b.read(&mut readings).unwrap();
        assert!(Backend::truth(&b).is_some());
        let fault = FaultSpec {
            at_s: 0.01,
            kind: crate::experiment::spec::FaultKind::SpoolDrive,
            duration_s: None,
            sensor: None,
            slider: None,
        };
        match b.fault_injection() {
            Some(f) => f.inject(&fault),
            None => panic!("the run injected its first fault"),
        }
        assert!(b.fault_injection().is_none(), "the run refused its second");
        let Some(plant) = b.stepped() else {
            panic!("lock step")
        };
        let e = plant.step(0.01, &[0.0; 3]).unwrap_err();
        assert_eq!(e, PlantError::Replayed(text.into()));
        assert_eq!(e.to_string(), text);
    }
}
