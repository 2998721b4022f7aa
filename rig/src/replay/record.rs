//! The recorder's side of the tick: what one tick delivered ([`TickRecord`]) and the taps that
//! collect it from today's seam, a [`RecordingBackend`] around the run's backend and a
//! [`RecordingClock`] around its clock. This is the only file of the recorder that knows the
//! seam's traits.
//!
//! Per tick the taps collect everything the tick's outcome depends on besides the run's own
//! configuration: the clock's lateness, whether the stop flag (SIGINT/SIGTERM/SIGHUP) was set,
//! the backend's readings, its ground truth, a failed advance or actuate, every fault
//! injection's outcome, and the notes it raised (they become events). The tick reads the stop
//! flag through the tap: [`RecordingBackend`] copies the signal flag into the flag the tick
//! reads at the tick's advance, so the recorded value is exactly the one the tick saw.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};

use super::codec::{EventRecord, EventWhat};
use super::file::RecordingWriter;
use crate::experiment::clock::Clock;
use crate::experiment::seams::{Actuation, Backend, DgpsReading, NoteKind, Readings, Truth};
use crate::experiment::spec::FaultSpec;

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
    /// The backend's ground truth after the advance.
    pub truth: Option<Truth>,
    /// The tick's final command (None when the tick ended at a failed advance).
    pub command: Option<Actuation>,
}

/// What the taps hand to the writer thread.
// Unboxed on purpose: the channel's slots are allocated once; a Box would allocate every tick.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A finished tick (its `readings.dgps` empty: the messages come as [`Item::Dgps`] first).
    Tick(TickRecord),
    /// One dGPS message of the tick.
    Dgps(u64, DgpsReading),
    /// An event.
    Event(EventRecord),
}

/// Records the lateness the wrapped clock returns for the [`RecordingBackend`] to pick up.
pub struct RecordingClock<'a> {
    inner: &'a mut dyn Clock,
    lateness: &'a Cell<f64>,
}

impl<'a> RecordingClock<'a> {
    /// Wraps `inner`; each tick's lateness goes to `lateness`.
    pub fn new(inner: &'a mut dyn Clock, lateness: &'a Cell<f64>) -> Self {
        RecordingClock { inner, lateness }
    }
}

impl Clock for RecordingClock<'_> {
    fn wait_for_tick(&mut self, tick: u64, period_s: f64) -> f64 {
        let late = self.inner.wait_for_tick(tick, period_s);
        self.lateness.set(late);
        late
    }
}

/// A [`Backend`] that records what the wrapped backend delivers (module docs).
pub struct RecordingBackend<'a> {
    inner: &'a mut dyn Backend,
    writer: Option<&'a mut RecordingWriter>,
    lateness: &'a Cell<f64>,
    signal: &'a AtomicBool,
    tick_flag: &'a AtomicBool,
    pending: Option<TickRecord>,
    ticks: u64,
    drains: u32,
}

impl<'a> RecordingBackend<'a> {
    /// Wraps `inner`. `signal` is the process's stop flag; the tick must read `tick_flag`,
    /// which this backend sets from `signal` at each advance. Without a `writer` nothing is
    /// recorded (the flag is still copied).
    pub fn new(
        inner: &'a mut dyn Backend,
        writer: Option<&'a mut RecordingWriter>,
        lateness: &'a Cell<f64>,
        signal: &'a AtomicBool,
        tick_flag: &'a AtomicBool,
    ) -> Self {
        RecordingBackend {
            inner,
            writer,
            lateness,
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
}

impl Backend for RecordingBackend<'_> {
    fn advance(
        &mut self,
        dt_s: f64,
        command: &Actuation,
        out: &mut Readings,
    ) -> Result<(), String> {
        self.flush_tick();
        let advanced = self.inner.advance(dt_s, command, out);
        let signal = self.signal.load(Ordering::Relaxed);
        if signal {
            self.tick_flag.store(true, Ordering::Relaxed);
        }
        let signal = self.tick_flag.load(Ordering::Relaxed);
        let tick = self.ticks;
        self.ticks += 1;
        if self.writer.is_some() {
            for d in &out.dgps {
                self.send(Item::Dgps(tick, *d));
            }
            // Field by field: the dGPS Vec is not cloned (no allocation in the tick).
            self.pending = Some(TickRecord {
                tick,
                lateness_s: self.lateness.get(),
                signal,
                readings: Readings {
                    surrogate: out.surrogate,
                    mocap: out.mocap,
                    dgps: Vec::new(),
                    imu1: out.imu1,
                    imu2: out.imu2,
                    reel: out.reel,
                    sliders_m: out.sliders_m,
                },
                truth: self.inner.truth(),
                command: None,
            });
        }
        if let Err(why) = &advanced {
            self.flush_tick();
            self.event(tick, EventWhat::AdvanceFailed(why.clone()));
        }
        advanced
    }

    fn truth(&self) -> Option<Truth> {
        self.inner.truth()
    }

    fn inject(&mut self, fault: &FaultSpec) -> Result<(), String> {
        let outcome = self.inner.inject(fault);
        // Injections come before the tick's advance: they belong to the next tick.
        self.event(self.ticks, EventWhat::Injected(outcome.clone()));
        outcome
    }

    fn datagram_to_command(&self) -> Option<crate::rt::LatencySummary> {
        self.inner.datagram_to_command()
    }

    fn actuate(&mut self, command: &Actuation) -> Result<(), String> {
        let actuated = self.inner.actuate(command);
        if let Some(t) = self.pending.as_mut() {
            t.command = Some(*command);
        }
        self.flush_tick();
        if let Err(why) = &actuated {
            let tick = self.ticks.saturating_sub(1);
            self.event(tick, EventWhat::ActuateFailed(why.clone()));
        }
        actuated
    }

    fn start(&mut self) -> Result<(), String> {
        let started = self.inner.start();
        if let Err(why) = &started {
            self.event(0, EventWhat::StartFailed(why.clone()));
        }
        started
    }

    fn drain_notes(&mut self, sink: &mut dyn FnMut(NoteKind, &str)) {
        let drain = self.drains;
        self.drains += 1;
        let mut notes: Vec<(NoteKind, String)> = Vec::new();
        self.inner.drain_notes(&mut |kind, text| {
            notes.push((kind, text.to_owned()));
            sink(kind, text);
        });
        // The tick the notes were drained in: during tick k (after its advance) `ticks` is k + 1.
        let tick = self.ticks.saturating_sub(1);
        for (kind, text) in notes {
            self.send(Item::Event(EventRecord {
                tick,
                what: EventWhat::Note { drain, kind, text },
            }));
        }
    }

    fn surrogate_arrivals(&self) -> Option<crate::rt::ArrivalStamp> {
        self.inner.surrogate_arrivals()
    }

    fn capture_wire(&mut self, dir: &std::path::Path) {
        self.inner.capture_wire(dir);
    }
}

impl Drop for RecordingBackend<'_> {
    fn drop(&mut self) {
        self.flush_tick();
    }
}
