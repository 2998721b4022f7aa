//! The logger thread: `samples.csv` and `events.csv`.
//!
//! The tick sends plain `Copy` messages ([`SampleRow`], [`Event`]) over a bounded
//! `std::sync::mpsc::sync_channel`; the writer thread formats and writes them. Nothing inside
//! the tick allocates, locks a mutex or formats text (the bounded channel's buffer is allocated
//! once). A full channel blocks the tick (no row is ever lost), in lock step and in real time:
//! the run's 1024-row channel holds about 10 s at 100 Hz, so only a writer stalled that long
//! could hold a real-time tick. [`Logger::try_sample`] is there for a caller that must never
//! block (it counts what it drops).
//!
//! The writer thread also solves each row's theory columns before formatting it
//! ([`super::row::fill_theory`] with the run's [`TheoryModel`], given to
//! [`Logger::with_theory`]), so that no catenary is solved inside a tick.
//!
//! Events are written and flushed as they arrive (and the samples written so far with them), so
//! a run that dies still leaves its events on disk. Dropping the [`Logger`] (also while
//! unwinding from a panic) closes the channel and waits for the writer to flush everything.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use super::row::fill_theory;
use super::sample::{GateLabel, HEADER, Mode, RowFormatter, SampleRow};
use super::seams::TheoryModel;
use super::spec::FaultSpec;
use super::supervisor::{LimitKind, StopReason};

/// The header of `events.csv`.
pub const EVENTS_HEADER: &str = "t_s,kind,detail";

/// What an event says (formatted by the writer thread).
#[derive(Debug, Clone, PartialEq)]
pub enum EventDetail {
    /// Free text (only outside ticks: start and end of a run).
    Text(String),
    /// The run entered a mode.
    Mode(Mode),
    /// Why the run stopped.
    Stop(StopReason),
    /// A limit became active (`true`) or cleared (`false`) with the measured value.
    Limit(LimitKind, bool, f64),
    /// The dGPS gate dropped a sample.
    DgpsDrop {
        /// Why.
        decision: GateLabel,
        /// The sample's GNSS time of week (ms).
        itow_ms: u32,
        /// The sample's Δz (m).
        dz_m: f64,
    },
    /// An injected fault started.
    Fault(FaultSpec),
    /// SIGINT, SIGTERM or SIGHUP arrived.
    Signal,
}

/// Event kinds (the `kind` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// The run started.
    Start,
    /// A mode change.
    Mode,
    /// A fault that stops the run.
    Fault,
    /// An injected fault started (simulation; it may or may not stop the run).
    Inject,
    /// A safety limit.
    Limit,
    /// A dropped dGPS message.
    DgpsDrop,
    /// A watchdog (stale input).
    Watchdog,
    /// The run stopped (completed or not).
    Stop,
    /// A signal.
    Signal,
    /// Anything else worth noting (setup and teardown).
    Info,
}

impl EventKind {
    /// The CSV label.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Start => "start",
            EventKind::Mode => "mode",
            EventKind::Fault => "fault",
            EventKind::Inject => "inject",
            EventKind::Limit => "limit",
            EventKind::DgpsDrop => "dgps_drop",
            EventKind::Watchdog => "watchdog",
            EventKind::Stop => "stop",
            EventKind::Signal => "signal",
            EventKind::Info => "info",
        }
    }
}

/// One row of `events.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Run time (s).
    pub t_s: f64,
    /// Kind.
    pub kind: EventKind,
    /// Detail.
    pub detail: EventDetail,
}

impl EventDetail {
    /// The detail text: no commas, no quotes, no newlines.
    pub fn text(&self) -> String {
        let raw = match self {
            EventDetail::Text(t) => t.clone(),
            EventDetail::Mode(m) => m.as_str().to_owned(),
            EventDetail::Stop(r) => r.to_string(),
            EventDetail::Limit(kind, active, value) => format!(
                "{} {} at {value:.4}",
                kind.as_str(),
                if *active { "active" } else { "cleared" }
            ),
            EventDetail::DgpsDrop {
                decision,
                itow_ms,
                dz_m,
            } => format!("{} itow_ms={itow_ms} dz_m={dz_m:.4}", decision.as_str()),
            EventDetail::Fault(f) => {
                let mut s = format!("{} injected", f.kind.as_str());
                if let Some(d) = f.duration_s {
                    s.push_str(&format!(" duration_s={d}"));
                }
                if let Some(sensor) = f.sensor {
                    s.push_str(&format!(" sensor={}", sensor.as_str()));
                }
                if let Some(slider) = f.slider {
                    s.push_str(&format!(" slider={slider}"));
                }
                s
            }
            EventDetail::Signal => "SIGINT/SIGTERM/SIGHUP".to_owned(),
        };
        sanitise(&raw)
    }
}

/// Replaces commas, quotes and line breaks so that a detail is one plain CSV cell.
pub fn sanitise(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            ',' => ';',
            '"' => '\'',
            '\n' | '\r' => ' ',
            c => c,
        })
        .collect()
}

/// What the writer wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LogStats {
    /// Sample rows written.
    pub rows: u64,
    /// Events written.
    pub events: u64,
    /// Non-finite values written as empty cells (should be 0).
    pub non_finite: u64,
    /// Rows dropped by [`Logger::try_sample`] because the channel was full.
    pub dropped: u64,
}

/// A channel message: rows travel by value (no allocation per tick), hence the size difference.
#[allow(clippy::large_enum_variant)]
enum Slot {
    Sample(SampleRow),
    Event(Event),
}

/// The logging front end held by the tick; the writer thread behind it.
pub struct Logger {
    tx: Option<SyncSender<Slot>>,
    handle: Option<JoinHandle<io::Result<LogStats>>>,
    dropped: u64,
}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger")
            .field("dropped", &self.dropped)
            .finish()
    }
}

impl Logger {
    /// Creates `samples.csv` and `events.csv` in `dir` (headers written) and starts the writer
    /// thread with a channel of `capacity` messages. The theory columns stay empty (see
    /// [`Logger::with_theory`]).
    pub fn create(dir: &Path, capacity: usize) -> io::Result<Logger> {
        Logger::start(dir, capacity, None)
    }

    /// [`Logger::create`], the writer thread filling every row's theory columns with `theory`.
    pub fn with_theory(
        dir: &Path,
        capacity: usize,
        theory: Box<dyn TheoryModel + Send>,
    ) -> io::Result<Logger> {
        Logger::start(dir, capacity, Some(theory))
    }

    fn start(
        dir: &Path,
        capacity: usize,
        theory: Option<Box<dyn TheoryModel + Send>>,
    ) -> io::Result<Logger> {
        let samples = File::create(dir.join("samples.csv"))?;
        let events = File::create(dir.join("events.csv"))?;
        let mut samples = BufWriter::with_capacity(1 << 18, samples);
        let mut events = BufWriter::new(events);
        writeln!(samples, "{HEADER}")?;
        writeln!(events, "{EVENTS_HEADER}")?;
        events.flush()?;
        let (tx, rx) = sync_channel(capacity.max(1));
        let handle = std::thread::Builder::new()
            .name("rig-logger".into())
            .spawn(move || write_loop(rx, samples, events, theory))?;
        Ok(Logger {
            tx: Some(tx),
            handle: Some(handle),
            dropped: 0,
        })
    }

    /// Sends a row, waiting while the channel is full (lock-step simulation: nothing is lost).
    pub fn sample(&mut self, row: &SampleRow) {
        if let Some(tx) = &self.tx
            && tx.send(Slot::Sample(*row)).is_err()
        {
            self.dropped += 1;
        }
    }

    /// Sends a row if the channel has room, else counts it as dropped (real time).
    pub fn try_sample(&mut self, row: &SampleRow) -> bool {
        match &self.tx {
            Some(tx) => match tx.try_send(Slot::Sample(*row)) {
                Ok(()) => true,
                Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                    self.dropped += 1;
                    false
                }
            },
            None => false,
        }
    }

    /// Sends an event (written and flushed as soon as the writer gets it).
    pub fn event(&mut self, t_s: f64, kind: EventKind, detail: EventDetail) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Slot::Event(Event { t_s, kind, detail }));
        }
    }

    /// Closes the channel, waits for the writer to flush and returns what it wrote.
    pub fn finish(mut self) -> io::Result<LogStats> {
        self.close()
    }

    fn close(&mut self) -> io::Result<LogStats> {
        self.tx = None;
        let dropped = self.dropped;
        match self.handle.take() {
            Some(h) => match h.join() {
                Ok(stats) => stats.map(|s| LogStats { dropped, ..s }),
                Err(_) => Err(io::Error::other("the logger thread panicked")),
            },
            None => Ok(LogStats::default()),
        }
    }
}

impl Drop for Logger {
    fn drop(&mut self) {
        let _ = self.close();
    }
}

fn write_loop(
    rx: Receiver<Slot>,
    mut samples: BufWriter<File>,
    mut events: BufWriter<File>,
    mut theory: Option<Box<dyn TheoryModel + Send>>,
) -> io::Result<LogStats> {
    let mut formatter = RowFormatter::default();
    let mut stats = LogStats::default();
    let mut first_error: Option<io::Error> = None;
    for slot in rx {
        let result = match slot {
            Slot::Sample(mut row) => {
                stats.rows += 1;
                if let Some(theory) = theory.as_deref_mut() {
                    fill_theory(&mut row, theory);
                }
                samples.write_all(formatter.format(&row))
            }
            Slot::Event(e) => {
                stats.events += 1;
                let line = format!("{},{},{}\n", e.t_s, e.kind.as_str(), e.detail.text());
                events
                    .write_all(line.as_bytes())
                    .and_then(|_| events.flush())
                    .and_then(|_| samples.flush())
            }
        };
        // Keep draining the channel after an error so that the tick never blocks forever.
        if let Err(e) = result {
            first_error.get_or_insert(e);
        }
    }
    stats.non_finite = formatter.non_finite;
    let flushed = samples.flush().and_then(|_| events.flush());
    match (first_error, flushed) {
        (Some(e), _) | (None, Err(e)) => Err(e),
        (None, Ok(())) => Ok(stats),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("rig-logger-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn writes_rows_and_events() {
        let dir = scratch("rows");
        let mut log = Logger::create(&dir, 4).unwrap();
        for i in 0..1000 {
            let row = SampleRow {
                t_s: i as f64 * 0.01,
                ..SampleRow::default()
            };
            log.sample(&row);
        }
        log.event(
            1.5,
            EventKind::Stop,
            EventDetail::Text("done, really \"done\"".into()),
        );
        let stats = log.finish().unwrap();
        assert_eq!(stats.rows, 1000);
        assert_eq!(stats.events, 1);
        let samples = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
        assert_eq!(samples.lines().count(), 1001);
        assert_eq!(samples.lines().next().unwrap(), HEADER);
        let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
        assert_eq!(events, "t_s,kind,detail\n1.5,stop,done; really 'done'\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn dropping_the_logger_while_panicking_keeps_what_was_logged() {
        let dir = scratch("panic");
        let d = dir.clone();
        let result = std::panic::catch_unwind(move || {
            let mut log = Logger::create(&d, 16).unwrap();
            for i in 0..50 {
                log.sample(&SampleRow {
                    t_s: i as f64,
                    ..SampleRow::default()
                });
            }
            log.event(
                49.0,
                EventKind::Info,
                EventDetail::Text("before the panic".into()),
            );
            panic!("boom");
        });
        assert!(result.is_err());
        let samples = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
        assert_eq!(samples.lines().count(), 51);
        let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
        assert!(events.contains("before the panic"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
