//! The recorder's side of the tick: what one tick delivered ([`TickRecord`]) and the tap that
//! collects it from the seam, a [`RecordingBackend`] around the run's backend. This is the only
//! file of the recorder that knows the seam's traits.
//!
//! Per tick the tap collects everything the tick's outcome depends on besides the run's own
//! configuration: the clock's lateness (read from the backend's [`crate::rt::RunClock`] after
//! the tick's wait), whether the stop flag (SIGINT/SIGTERM/SIGHUP) was set, the backend's
//! readings, its ground truth, a failed start, plant step, read or actuate, every fault
//! injection's outcome, and the notes it raised (they become events). The tick reads the stop
//! flag through the tap: [`RecordingBackend`] copies the signal flag into the flag the tick
//! reads at the tick's read, so the recorded value is exactly the one the tick saw.

use std::sync::atomic::{AtomicBool, Ordering};

use super::codec::{EventRecord, EventWhat, device_error_text};
use super::file::RecordingWriter;
use crate::experiment::seams::{
    Actuation, Actuators, Backend, DeviceError, FaultInjection, GroundTruth, Lifecycle, NoteKind,
    Readings, RealTimeReport, Sensors, SteppedPlant,
};
use crate::experiment::spec::FaultSpec;
use crate::msg::Reading;
use crate::plant::PlantError;
use crate::rt::RunClock;

/// What the runner says when a backend has no fault injection (recorded as the refusal).
pub const NO_FAULT_INJECTION: &str = "faults are injected only into the simulated backend";

/// Everything one tick got from its backend and clock, and the command it sent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TickRecord {
    /// The tick index (0-based).
    pub tick: u64,
    /// The clock's lateness for the tick (s; `tick_lateness_s` of samples.csv).
    pub lateness_s: f64,
    /// Whether the stop flag was set when the tick read it.
    pub signal: bool,
    /// The readings the backend returned.
    pub readings: Readings,
    /// The backend's ground truth after the read.
    pub truth: Option<GroundTruth>,
    /// The tick's final command (None when the tick ended at a failed read).
    pub command: Option<Actuation>,
}

/// What the tap hands to the writer thread.
// Unboxed on purpose: the channel's slots are allocated once; a Box would allocate every tick.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A finished tick (the streams that keep every sample, dGPS, empty: their samples come as
    /// [`Item::Reading`]s first).
    Tick(TickRecord),
    /// One sample of a stream that keeps every sample (dGPS) of the tick.
    Reading(u64, Reading),
    /// An event.
    Event(EventRecord),
}

/// A [`Backend`] that records what the wrapped backend delivers (module docs).
pub struct RecordingBackend<'a> {
    inner: &'a mut dyn Backend,
    writer: Option<&'a mut RecordingWriter>,
    signal: &'a AtomicBool,
    tick_flag: &'a AtomicBool,
    pending: Option<TickRecord>,
    /// Reads so far (during tick k, after its read: k + 1).
    ticks: u64,
    drains: u32,
}

impl<'a> RecordingBackend<'a> {
    /// Wraps `inner`. `signal` is the process's stop flag; the tick must read `tick_flag`,
    /// which this backend sets from `signal` at each read. Without a `writer` nothing is
    /// recorded (the flag is still copied).
    pub fn new(
        inner: &'a mut dyn Backend,
        writer: Option<&'a mut RecordingWriter>,
        signal: &'a AtomicBool,
        tick_flag: &'a AtomicBool,
    ) -> Self {
        RecordingBackend {
            inner,
            writer,
            signal,
            tick_flag,
            pending: None,
            ticks: 0,
            drains: 0,
        }
    }

    fn send(&mut self, item: Item) {
        if let Some(w) = self.writer.as_deref_mut() {
            w.send(item);
        }
    }

    fn event(&mut self, tick: u64, what: EventWhat) {
        self.send(Item::Event(EventRecord { tick, what }));
    }

    fn flush_tick(&mut self) {
        if let Some(t) = self.pending.take() {
            self.send(Item::Tick(t));
        }
    }

    /// The tick now running: before its read `ticks`, after it `ticks − 1`.
    fn current_tick(&self) -> u64 {
        self.ticks.saturating_sub(1)
    }

    /// Keeps tick `tick`'s record (the samples of the streams that keep every sample go at
    /// once, one item each).
    fn keep(&mut self, tick: u64, out: &Readings, signal: bool) {
        out.for_each(|r| {
            if r.stream().keeps_every() {
                self.send(Item::Reading(tick, r));
            }
        });
        // Those streams' Vecs are not cloned (no allocation in the tick).
        self.pending = Some(TickRecord {
            tick,
            lateness_s: self.inner.clock().last_lateness_s(),
            signal,
            readings: out.latest_copy(),
            truth: self.inner.truth(),
            command: None,
        });
    }
}

impl Sensors for RecordingBackend<'_> {
    fn read(&mut self, out: &mut Readings) -> Result<(), DeviceError> {
        self.flush_tick();
        let read = self.inner.read(out);
        if self.signal.load(Ordering::Relaxed) {
            self.tick_flag.store(true, Ordering::Relaxed);
        }
        let signal = self.tick_flag.load(Ordering::Relaxed);
        let tick = self.ticks;
        self.ticks += 1;
        if self.writer.is_some() {
            self.keep(tick, out, signal);
        }
        if let Err(e) = &read {
            self.flush_tick();
            self.event(tick, EventWhat::AdvanceFailed(device_error_text(e)));
        }
        read
    }
}

impl Actuators for RecordingBackend<'_> {
    fn actuate(&mut self, command: &Actuation) -> Result<(), DeviceError> {
        let actuated = self.inner.actuate(command);
        if let Some(t) = self.pending.as_mut() {
            t.command = Some(*command);
        }
        self.flush_tick();
        if let Err(e) = &actuated {
            let tick = self.current_tick();
            self.event(tick, EventWhat::ActuateFailed(device_error_text(e)));
        }
        actuated
    }
}

impl Lifecycle for RecordingBackend<'_> {
    fn start(&mut self) -> Result<(), DeviceError> {
        let started = self.inner.start();
        if let Err(e) = &started {
            self.event(0, EventWhat::StartFailed(device_error_text(e)));
        }
        started
    }

    fn stop(&mut self) {
        self.inner.stop();
    }
}

impl SteppedPlant for RecordingBackend<'_> {
    fn step(&mut self, dt_s: f64, slider_setpoints_m: &[f64; 3]) -> Result<(), PlantError> {
        let Some(plant) = self.inner.stepped() else {
            return Ok(());
        };
        let stepped = plant.step(dt_s, slider_setpoints_m);
        if let Err(e) = &stepped {
            // The step comes before the tick's read: it belongs to tick `ticks`.
            self.event(self.ticks, EventWhat::StepFailed(e.to_string()));
        }
        stepped
    }

    fn truth(&self) -> GroundTruth {
        self.inner.truth().unwrap_or_default()
    }
}

impl FaultInjection for RecordingBackend<'_> {
    fn inject(&mut self, fault: &FaultSpec) {
        if let Some(f) = self.inner.fault_injection() {
            f.inject(fault);
        }
        // Injections come before the tick's read: they belong to tick `ticks`.
        self.event(self.ticks, EventWhat::Injected(Ok(())));
    }
}

impl Backend for RecordingBackend<'_> {
    fn clock(&mut self) -> &mut RunClock {
        self.inner.clock()
    }

    fn is_real_time(&self) -> bool {
        self.inner.is_real_time()
    }

    fn stepped(&mut self) -> Option<&mut dyn SteppedPlant> {
        if self.inner.stepped().is_some() {
            Some(self)
        } else {
            None
        }
    }

    fn fault_injection(&mut self) -> Option<&mut dyn FaultInjection> {
        if self.inner.fault_injection().is_some() {
            Some(self)
        } else {
            self.event(
                self.ticks,
                EventWhat::Injected(Err(NO_FAULT_INJECTION.to_owned())),
            );
            None
        }
    }

    fn truth(&self) -> Option<GroundTruth> {
        self.inner.truth()
    }

    fn drain_notes(&mut self, sink: &mut dyn FnMut(NoteKind, &str)) {
        let drain = self.drains;
        self.drains += 1;
        let mut notes: Vec<(NoteKind, String)> = Vec::new();
        self.inner.drain_notes(&mut |kind, text| {
            notes.push((kind, text.to_owned()));
            sink(kind, text);
        });
        let tick = self.current_tick();
        for (kind, text) in notes {
            self.send(Item::Event(EventRecord {
                tick,
                what: EventWhat::Note { drain, kind, text },
            }));
        }
    }

    fn real_time_report(&self) -> Option<RealTimeReport> {
        self.inner.real_time_report()
    }
}

impl Drop for RecordingBackend<'_> {
    fn drop(&mut self) {
        self.flush_tick();
    }
}
