//! The recording file `replay.mcap`: the writer thread and the reader (docs/replay.md).
//!
//! The tick hands [`Item`]s in batches of 256 to a bounded channel (`sync_channel`; the emptied
//! batches come back for reuse); the writer thread encodes them ([`super::codec`]) and writes the
//! MCAP file with zstd-compressed chunks of [`CHUNK_SIZE`] bytes. A run that dies keeps every chunk
//! written so far: the last chunk (at most [`CHUNK_SIZE`] bytes of messages, about 4 s of a 100 Hz
//! simulated run) and the summary are lost, plus the batch being filled and what was still in the
//! channel.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use mcap::records::{MessageHeader, Metadata, Record};

use super::codec::{Decoded, ENCODING, Encoder, EventRecord, SCHEMA_ENCODING, Topic, decode};
use super::record::{Item, TickRecord};

/// The recording's file name in a run folder.
pub const FILE_NAME: &str = "replay.mcap";
/// Uncompressed chunk size (bytes).
pub const CHUNK_SIZE: u64 = 256 * 1024;
/// Items per batch handed to the writer (about 25 ticks): one channel operation per batch.
const BATCH: usize = 256;
/// Batches in flight between the tick and the writer (~30 s of a 100 Hz run, ~13 MB at most): in
/// lock step the writer on a busy machine falls behind the tick for a while without holding it.
const CAPACITY: usize = 128;
/// The name of the run's metadata record.
pub const METADATA_NAME: &str = "rig.run";
/// The name of the attachment that holds the profile file.
pub const PROFILE_ATTACHMENT: &str = "profile";

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP container is invalid (or could not be written).
    #[error("{path}: {what}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Where (e.g. `record 12`).
        what: String,
        /// The cause.
        source: mcap::McapError,
    },
    /// The container reads but its content is not a rig recording.
    #[error("{path}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

impl RecordingError {
    fn mcap(path: &Path, what: impl Into<String>) -> impl FnOnce(mcap::McapError) -> Self {
        let (path, what) = (path.to_owned(), what.into());
        move |source| RecordingError::Mcap { path, what, source }
    }
    fn invalid(path: &Path, reason: impl Into<String>) -> Self {
        RecordingError::Invalid {
            path: path.to_owned(),
            reason: reason.into(),
        }
    }
}

/// What the file says about its run (its `rig.run` metadata record and profile attachment).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordingHeader {
    /// The run's name.
    pub run: String,
    /// The run's start, UTC (ns since the Unix epoch); log times are this plus the tick's time.
    pub start_utc_ns: u64,
    /// The tick rate (Hz).
    pub tick_rate_hz: f64,
    /// `sim` or `hw`.
    pub backend: String,
    /// Where the profile was read from.
    pub profile_path: String,
    /// The profile file's bytes.
    pub profile: Vec<u8>,
}

/// How much was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RecordingStats {
    /// Messages written.
    pub messages: u64,
    /// Items the tick could not hand over (the writer had failed).
    pub lost: u64,
}

/// The writer thread's handle (see the module docs).
pub struct RecordingWriter {
    path: PathBuf,
    tx: Option<SyncSender<Vec<Item>>>,
    /// Emptied batches coming back from the writer (no allocation once warmed up).
    spare: Receiver<Vec<Item>>,
    batch: Vec<Item>,
    thread: Option<JoinHandle<Result<u64, RecordingError>>>,
    lost: u64,
}

impl RecordingWriter {
    /// Creates the file and starts the writer thread.
    pub fn create(path: &Path, header: RecordingHeader) -> Result<RecordingWriter, RecordingError> {
        let file = File::create(path).map_err(|source| RecordingError::Io {
            path: path.to_owned(),
            source,
        })?;
        let (tx, rx) = sync_channel(CAPACITY);
        let (back, spare) = sync_channel(CAPACITY + 2);
        for _ in 0..2 {
            let _ = back.try_send(Vec::with_capacity(BATCH));
        }
        let thread_path = path.to_owned();
        let thread = std::thread::Builder::new()
            .name("rig-recorder".into())
            .spawn(move || write_file(&thread_path, file, &header, rx, back))
            .map_err(|source| RecordingError::Io {
                path: path.to_owned(),
                source,
            })?;
        Ok(RecordingWriter {
            path: path.to_owned(),
            tx: Some(tx),
            spare,
            batch: Vec::with_capacity(BATCH),
            thread: Some(thread),
            lost: 0,
        })
    }

    /// Hands an item to the writer (blocks while the channel is full; counts it lost when the
    /// writer has stopped on an error).
    pub fn send(&mut self, item: Item) {
        self.batch.push(item);
        if self.batch.len() >= BATCH {
            self.flush();
        }
    }

    /// Hands the batch to the writer (blocks while the channel is full).
    fn flush(&mut self) {
        if self.batch.is_empty() {
            return;
        }
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let batch = std::mem::replace(&mut self.batch, next);
        let n = batch.len() as u64;
        let sent = self.tx.as_ref().map(|tx| tx.send(batch).is_ok());
        if sent != Some(true) {
            self.lost += n;
        }
    }

    /// Closes the channel, waits for the writer and finishes the file (its summary).
    pub fn finish(mut self) -> Result<RecordingStats, RecordingError> {
        self.flush();
        self.tx = None;
        let joined = self.thread.take().map(JoinHandle::join);
        let messages = match joined {
            Some(Ok(result)) => result?,
            Some(Err(_)) => {
                return Err(RecordingError::invalid(
                    &self.path,
                    "the recorder thread panicked",
                ));
            }
            None => 0,
        };
        Ok(RecordingStats {
            messages,
            lost: self.lost,
        })
    }
}

impl Drop for RecordingWriter {
    fn drop(&mut self) {
        self.flush();
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn tick_time_ns(header: &RecordingHeader, tick: u64) -> u64 {
    let run_ns = (tick as f64 * 1e9 / header.tick_rate_hz).round() as u64;
    header.start_utc_ns.saturating_add(run_ns)
}

fn write_file(
    path: &Path,
    file: File,
    header: &RecordingHeader,
    rx: Receiver<Vec<Item>>,
    back: SyncSender<Vec<Item>>,
) -> Result<u64, RecordingError> {
    let options = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(CHUNK_SIZE))
        .compression_level(1)
        // Compress in this thread: zstd worker threads only compete with the tick for the cores.
        .compression_threads(0)
        .library(format!("rig {}", env!("CARGO_PKG_VERSION")));
    let mut w = options
        .create(TrackedWriter::new(file))
        .map_err(RecordingError::mcap(path, "creating"))?;
    let metadata = BTreeMap::from([
        ("format".to_owned(), ENCODING.to_owned()),
        ("run".to_owned(), header.run.clone()),
        ("start_utc_ns".to_owned(), header.start_utc_ns.to_string()),
        ("tick_rate_hz".to_owned(), header.tick_rate_hz.to_string()),
        ("backend".to_owned(), header.backend.clone()),
        ("profile_path".to_owned(), header.profile_path.clone()),
    ]);
    w.write_metadata(&Metadata {
        name: METADATA_NAME.into(),
        metadata,
    })
    .map_err(RecordingError::mcap(path, "writing the metadata"))?;
    w.attach(&mcap::Attachment {
        log_time: header.start_utc_ns,
        create_time: header.start_utc_ns,
        name: PROFILE_ATTACHMENT.into(),
        media_type: "text/csv".into(),
        data: Cow::Borrowed(&header.profile),
    })
    .map_err(RecordingError::mcap(path, "attaching the profile"))?;
    let mut ids = [0u16; Topic::ALL.len()];
    for (i, topic) in Topic::ALL.into_iter().enumerate() {
        let schema = w
            .add_schema(
                &topic.schema_name(),
                SCHEMA_ENCODING,
                topic.layout().as_bytes(),
            )
            .map_err(RecordingError::mcap(path, "adding a schema"))?;
        ids[i] = w
            .add_channel(schema, topic.name(), ENCODING, &BTreeMap::new())
            .map_err(RecordingError::mcap(path, "adding a channel"))?;
    }
    let mut out = Out {
        ids,
        sequence: [0; Topic::ALL.len()],
        encoder: Encoder::default(),
        header,
        messages: 0,
    };
    for mut batch in rx {
        for item in &batch {
            out.item(&mut w, item)
                .map_err(RecordingError::mcap(path, "writing a message"))?;
        }
        batch.clear();
        let _ = back.try_send(batch);
    }
    w.finish()
        .map_err(RecordingError::mcap(path, "writing the summary"))?;
    Ok(out.messages)
}

/// The writer thread's encoder state.
struct Out<'a> {
    ids: [u16; Topic::ALL.len()],
    sequence: [u32; Topic::ALL.len()],
    encoder: Encoder,
    header: &'a RecordingHeader,
    messages: u64,
}

type McapWriter = mcap::Writer<TrackedWriter>;

/// A buffered file that keeps its own position. `mcap` asks for the stream position several
/// times per chunk (before and after each message index), and `BufWriter`'s `Seek` answers
/// that by flushing the buffer and calling `lseek`: two system calls per small record, about
/// 3000 per 240 s run. Here `SeekFrom::Current(0)` is answered from the count of bytes
/// written; every other seek flushes and seeks the file as before. The bytes written are the
/// same.
struct TrackedWriter {
    inner: BufWriter<File>,
    /// The position in the file after everything written so far (buffered or not).
    position: u64,
}

impl TrackedWriter {
    /// Wraps a file opened for writing at its start (as `File::create` leaves it).
    fn new(file: File) -> TrackedWriter {
        TrackedWriter {
            inner: BufWriter::new(file),
            position: 0,
        }
    }
}

impl Write for TrackedWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.position += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for TrackedWriter {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        if pos != SeekFrom::Current(0) {
            self.position = self.inner.seek(pos)?;
        }
        Ok(self.position)
    }

    fn stream_position(&mut self) -> io::Result<u64> {
        Ok(self.position)
    }
}

impl Out<'_> {
    fn item(&mut self, w: &mut McapWriter, item: &Item) -> mcap::McapResult<()> {
        match item {
            Item::Tick(t) => self.tick(w, t),
            Item::Reading(tick, r) => {
                let time = tick_time_ns(self.header, *tick);
                let bytes = self.encoder.reading(*tick, r).to_vec();
                self.put(w, Topic::Sensor(r.stream()), time, &bytes)
            }
            Item::Event(e) => self.event(w, e),
        }
    }

    fn put(
        &mut self,
        w: &mut McapWriter,
        topic: Topic,
        time: u64,
        bytes: &[u8],
    ) -> mcap::McapResult<()> {
        let i = topic.index();
        let header = MessageHeader {
            channel_id: self.ids[i],
            sequence: self.sequence[i],
            log_time: time,
            publish_time: time,
        };
        self.sequence[i] = self.sequence[i].wrapping_add(1);
        self.messages += 1;
        w.write_to_known_channel(&header, bytes)
    }

    fn event(&mut self, w: &mut McapWriter, e: &EventRecord) -> mcap::McapResult<()> {
        let time = tick_time_ns(self.header, e.tick);
        let bytes = self.encoder.event(e).to_vec();
        self.put(w, Topic::Event, time, &bytes)
    }

    fn tick(&mut self, w: &mut McapWriter, t: &TickRecord) -> mcap::McapResult<()> {
        let time = tick_time_ns(self.header, t.tick);
        let k = t.tick;
        let r = &t.readings;
        let mut enc = std::mem::take(&mut self.encoder);
        let result = (|| {
            self.put(w, Topic::Tick, time, enc.tick(k, t.lateness_s, t.signal))?;
            let mut sensors = Ok(());
            r.for_each(|s| {
                if sensors.is_ok() {
                    let topic = Topic::Sensor(s.stream());
                    sensors = self.put(w, topic, time, enc.reading(k, &s));
                }
            });
            sensors?;
            self.put(w, Topic::Reel, time, enc.reel(k, &r.reel))?;
            self.put(w, Topic::Sliders, time, enc.vector(k, &r.sliders_m))?;
            if let Some(truth) = &t.truth {
                self.put(w, Topic::Truth, time, enc.truth(k, truth))?;
            }
            if let Some(c) = &t.command {
                self.put(w, Topic::Command, time, enc.command(k, c))?;
            }
            Ok(())
        })();
        self.encoder = enc;
        result
    }
}

/// A recording read back: every tick in order, the events, the header.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// The run's metadata and profile.
    pub header: RecordingHeader,
    /// Tick `k` at index `k`.
    pub ticks: Vec<TickRecord>,
    /// Every event in file order.
    pub events: Vec<EventRecord>,
}

/// Reads and checks `path` (chunk CRCs included). Errors name the file and the record or tick.
pub fn read_recording(path: &Path) -> Result<Recording, RecordingError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_recording(path, &bytes)
}

/// The largest record the reader accepts (bytes): the recorder's chunks are 256 KiB, the
/// profile attachment a few MB at most. A damaged length field beyond it is an error, not an
/// allocation.
pub const RECORD_LIMIT: usize = 64 * 1024 * 1024;

/// [`read_recording`] of bytes already read (`path` for messages).
pub fn parse_recording(path: &Path, bytes: &[u8]) -> Result<Recording, RecordingError> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let options = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_record_length_limit(RECORD_LIMIT);
    let mut reader = LinearReader::new_with_options(options);
    let mut rest = bytes;
    let mut state = Parse::default();
    let mut index = 0usize;
    while let Some(event) = reader.next_event() {
        let event = event.map_err(RecordingError::mcap(
            path,
            format!("record {index} (the file is truncated or damaged there)"),
        ))?;
        match event {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                let record = mcap::parse_record(opcode, data)
                    .map_err(RecordingError::mcap(path, format!("record {index}")))?;
                state.record(path, index, record)?;
                index += 1;
            }
        }
    }
    let Parse {
        channels: _,
        ticks,
        mut rec,
        have_meta,
        footer,
    } = state;
    if !have_meta {
        return Err(RecordingError::invalid(
            path,
            format!("no `{METADATA_NAME}` metadata record: not a rig recording"),
        ));
    }
    if !footer {
        return Err(RecordingError::invalid(
            path,
            "the file ends without its footer (the run did not finish writing it)",
        ));
    }
    rec.ticks = contiguous(path, ticks)?;
    Ok(rec)
}

/// The reader's state over the records.
#[derive(Default)]
struct Parse {
    channels: HashMap<u16, Topic>,
    ticks: BTreeMap<u64, (bool, TickRecord)>,
    rec: Recording,
    have_meta: bool,
    footer: bool,
}

impl Parse {
    fn record(
        &mut self,
        path: &Path,
        index: usize,
        record: Record<'_>,
    ) -> Result<(), RecordingError> {
        match record {
            Record::Channel(c) => {
                let topic = Topic::from_name(&c.topic).ok_or_else(|| {
                    RecordingError::invalid(path, format!("unknown channel `{}`", c.topic))
                })?;
                if c.message_encoding != ENCODING {
                    return Err(RecordingError::invalid(
                        path,
                        format!(
                            "channel `{}` is encoded `{}`, not `{ENCODING}`",
                            c.topic, c.message_encoding
                        ),
                    ));
                }
                self.channels.insert(c.id, topic);
            }
            Record::Message { header, data } => {
                let topic = *self.channels.get(&header.channel_id).ok_or_else(|| {
                    RecordingError::invalid(
                        path,
                        format!(
                            "record {index}: message on undeclared channel {}",
                            header.channel_id
                        ),
                    )
                })?;
                let decoded = decode(topic, &data).map_err(|e| {
                    RecordingError::invalid(
                        path,
                        format!("record {index} (sequence {}): {e}", header.sequence),
                    )
                })?;
                place(&mut self.ticks, &mut self.rec.events, decoded);
            }
            Record::Metadata(m) if m.name == METADATA_NAME => {
                self.rec.header = RecordingHeader {
                    profile: std::mem::take(&mut self.rec.header.profile),
                    ..header_of(path, &m.metadata)?
                };
                self.have_meta = true;
            }
            Record::Attachment { header, data, .. } if header.name == PROFILE_ATTACHMENT => {
                self.rec.header.profile = data.into_owned();
            }
            Record::Footer(_) => self.footer = true,
            _ => {}
        }
        Ok(())
    }
}

/// Tick `k`'s entry (created empty).
fn entry(ticks: &mut BTreeMap<u64, (bool, TickRecord)>, k: u64) -> &mut (bool, TickRecord) {
    ticks.entry(k).or_insert_with(|| {
        let t = TickRecord {
            tick: k,
            ..TickRecord::default()
        };
        (false, t)
    })
}

/// Puts a decoded message into its tick (or the events).
fn place(ticks: &mut BTreeMap<u64, (bool, TickRecord)>, events: &mut Vec<EventRecord>, d: Decoded) {
    match d {
        Decoded::Tick(k, late, signal) => {
            let e = entry(ticks, k);
            e.0 = true;
            e.1.lateness_s = late;
            e.1.signal = signal;
        }
        Decoded::Sensor(k, s) => entry(ticks, k).1.readings.push(s),
        Decoded::Reel(k, r) => entry(ticks, k).1.readings.reel = r,
        Decoded::Sliders(k, v) => entry(ticks, k).1.readings.sliders_m = v,
        Decoded::Truth(k, t) => entry(ticks, k).1.truth = Some(*t),
        Decoded::Command(k, c) => entry(ticks, k).1.command = Some(c),
        Decoded::Event(e) => events.push(e),
    }
}

/// Ticks 0…n−1, each with its `/rig/tick` message.
fn contiguous(
    path: &Path,
    ticks: BTreeMap<u64, (bool, TickRecord)>,
) -> Result<Vec<TickRecord>, RecordingError> {
    let mut out = Vec::with_capacity(ticks.len());
    for (expected, (k, (seen, t))) in (0u64..).zip(ticks) {
        if k != expected {
            return Err(RecordingError::invalid(
                path,
                format!("tick {expected} is missing (the next recorded tick is {k})"),
            ));
        }
        if !seen {
            return Err(RecordingError::invalid(
                path,
                format!(
                    "tick {k} has readings but no `{}` message",
                    Topic::Tick.name()
                ),
            ));
        }
        out.push(t);
    }
    Ok(out)
}

fn header_of(path: &Path, m: &BTreeMap<String, String>) -> Result<RecordingHeader, RecordingError> {
    let get = |key: &str| {
        m.get(key).cloned().ok_or_else(|| {
            RecordingError::invalid(path, format!("metadata `{METADATA_NAME}` lacks `{key}`"))
        })
    };
    let format = get("format")?;
    if format != ENCODING {
        return Err(RecordingError::invalid(
            path,
            format!("format `{format}`: this rig reads `{ENCODING}`"),
        ));
    }
    let number = |key: &str| {
        let text = get(key)?;
        text.parse::<f64>()
            .map_err(|e| RecordingError::invalid(path, format!("metadata `{key}` = `{text}`: {e}")))
    };
    let start = get("start_utc_ns")?;
    Ok(RecordingHeader {
        run: get("run")?,
        start_utc_ns: start.parse().map_err(|e| {
            RecordingError::invalid(path, format!("metadata `start_utc_ns` = `{start}`: {e}"))
        })?,
        tick_rate_hz: number("tick_rate_hz")?,
        backend: get("backend")?,
        profile_path: get("profile_path")?,
        profile: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::seams::{
        Actuation, DgpsSample, GroundTruth, ImuSample, NoteKind, Readings, SpoolCommand,
        SurrogateSample,
    };
    use crate::frame::Vector;
    use crate::replay::codec::EventWhat;

    fn ticks() -> Vec<TickRecord> {
        (0..700)
            .map(|k| TickRecord {
                tick: k,
                lateness_s: k as f64 * 1e-6,
                signal: k >= 650,
                readings: Readings {
                    surrogate: (k % 2 == 0).then_some(SurrogateSample {
                        sender_time_s: k as f64 * 0.01 + 3.0,
                        load_n: 2.0 + k as f64,
                        arrival_angle_rad: 0.5,
                    }),
                    dgps: if k % 25 == 0 {
                        vec![DgpsSample {
                            arrival_time_s: k as f64 / 100.0,
                            itow_ms: 1000 + k as u32,
                            rel_ned_m: Vector::new([1.0, 2.0, -3.0]),
                            valid: k % 50 == 0,
                        }]
                    } else {
                        Vec::new()
                    },
                    imu1: Some(ImuSample {
                        t_s: k as f64 / 100.0,
                        specific_force_mps2: Vector::new([0.1, 0.2, 9.8]),
                    }),
                    sliders_m: [1.0, 1.1, 1.2],
                    ..Readings::default()
                },
                truth: Some(GroundTruth {
                    dz_m: -(k as f64),
                    ..GroundTruth::default()
                }),
                command: Some(Actuation {
                    slider_setpoints_m: [0.0; 3],
                    spool: SpoolCommand::Torque {
                        newton_metres: -0.2,
                    },
                }),
            })
            .collect()
    }

    fn write(path: &Path) -> (Vec<TickRecord>, Vec<EventRecord>) {
        let header = RecordingHeader {
            run: "unit".into(),
            start_utc_ns: 1_700_000_000_000_000_000,
            tick_rate_hz: 100.0,
            backend: "sim".into(),
            profile_path: "p.csv".into(),
            profile: b"t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n".to_vec(),
        };
        let mut w = RecordingWriter::create(path, header).unwrap();
        let events = vec![
            EventRecord {
                tick: 3,
                what: EventWhat::Injected(Err("no such sensor".into())),
            },
            EventRecord {
                tick: 4,
                what: EventWhat::Note {
                    drain: 9,
                    kind: NoteKind::Warning,
                    text: "log-only".into(),
                },
            },
        ];
        for e in &events {
            w.send(Item::Event(e.clone()));
        }
        let ticks = ticks();
        for t in &ticks {
            for d in &t.readings.dgps {
                w.send(Item::Reading(t.tick, crate::msg::Reading::Dgps(*d)));
            }
            let mut plain = t.clone();
            plain.readings.dgps.clear();
            w.send(Item::Tick(plain));
        }
        let stats = w.finish().unwrap();
        assert_eq!(stats.lost, 0);
        (ticks, events)
    }

    #[test]
    fn a_recording_reads_back_as_written() {
        let dir = std::env::temp_dir().join(format!("rig-replay-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(FILE_NAME);
        let (ticks, events) = write(&path);
        let rec = read_recording(&path).unwrap();
        assert_eq!(rec.ticks, ticks);
        assert_eq!(rec.events, events);
        assert_eq!(rec.header.run, "unit");
        assert_eq!(rec.header.tick_rate_hz, 100.0);
        assert!(rec.header.profile.starts_with(b"t_s,"));

        // Every truncation, and garbled bytes, are refused with the file named; none panics.
        let bytes = std::fs::read(&path).unwrap();
        let step = (bytes.len() / 97).max(1);
        for n in (0..bytes.len()).step_by(step) {
            let e = parse_recording(&path, &bytes[..n]).unwrap_err();
            assert!(e.to_string().contains(FILE_NAME), "{e}");
        }
        for at in (8..bytes.len() - 8).step_by(step) {
            let mut garbled = bytes.clone();
            for b in &mut garbled[at..at + 8] {
                *b = b.wrapping_mul(31).wrapping_add(7);
            }
            if let Err(e) = parse_recording(&path, &garbled) {
                assert!(e.to_string().contains(FILE_NAME), "{e}");
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The tracked position is the file's, through writes (small and larger than the buffer),
    /// seeks back and to the end, and overwrites; the file holds exactly what a plain
    /// `BufWriter` would have written.
    #[test]
    fn tracked_writer_knows_its_position_and_writes_the_same_bytes() {
        let dir = std::env::temp_dir().join(format!("rig-tracked-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (tracked_path, plain_path) = (dir.join("tracked"), dir.join("plain"));
        fn script<W: Write + Seek>(w: &mut W) -> Vec<u64> {
            let mut positions = Vec::new();
            w.write_all(b"header").unwrap();
            positions.push(w.stream_position().unwrap());
            w.write_all(&[7u8; 40_000]).unwrap();
            // The spelling `stream_position` replaces by default: both must be answered.
            #[allow(clippy::seek_from_current)]
            positions.push(w.seek(SeekFrom::Current(0)).unwrap());
            positions.push(w.seek(SeekFrom::Start(2)).unwrap());
            w.write_all(b"XY").unwrap();
            positions.push(w.stream_position().unwrap());
            positions.push(w.seek(SeekFrom::End(0)).unwrap());
            for i in 0..100u8 {
                w.write_all(&[i; 33]).unwrap();
                positions.push(w.stream_position().unwrap());
            }
            w.flush().unwrap();
            positions
        }
        let mut tracked = TrackedWriter::new(File::create(&tracked_path).unwrap());
        let tracked_positions = script(&mut tracked);
        drop(tracked);
        let mut plain = BufWriter::new(File::create(&plain_path).unwrap());
        let plain_positions = script(&mut plain);
        drop(plain);
        assert_eq!(tracked_positions, plain_positions);
        assert_eq!(
            std::fs::read(&tracked_path).unwrap(),
            std::fs::read(&plain_path).unwrap()
        );
        assert_eq!(
            *tracked_positions.last().unwrap(),
            std::fs::metadata(&tracked_path).unwrap().len()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
