//! The recording's message encoding `rig.replay.v1`: one MCAP channel per stream, each message a
//! fixed little-endian layout that starts with the tick index (docs/replay.md lists them).
//!
//! Floats are IEEE 754 binary64 written bit for bit (`f64::to_le_bytes`), so NaN payloads and
//! signed zeros come back exactly: replay is byte-exact because nothing is rounded here. The
//! decoder refuses a payload of the wrong length, an unknown tag or text that is not UTF-8 with a
//! [`DecodeError`] naming the stream and why; it never panics on input.

use crate::devices::Stream;
use crate::experiment::seams::{DeviceError, NoteKind};
pub use crate::msg::bytes::DecodeError;
use crate::msg::bytes::{Reader, Writer};
use crate::msg::{Actuation, GroundTruth, Reading, ReelReading, SensorStream, SpoolCommand};
use crate::psr::Pose;

/// The MCAP `message_encoding` of every channel.
pub const ENCODING: &str = "rig.replay.v1";
/// The MCAP schema encoding: the schema data is the layout in words (docs/replay.md).
pub const SCHEMA_ENCODING: &str = "rig.replay.v1.layout";

/// The recorded streams, one MCAP channel each. The sensor streams are `rig::msg`'s table
/// ([`SensorStream`]); their layouts are their samples' ([`crate::msg::SensorSample`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// Every tick: the clock's lateness and whether the stop flag was seen.
    Tick,
    /// A sensor stream's samples of the tick (`/rig/<stream>`).
    Sensor(SensorStream),
    /// The reel's sensors, every tick.
    Reel,
    /// The slider positions, every tick.
    Sliders,
    /// The simulation's ground truth.
    Truth,
    /// The tick's final command (what the backend was sent).
    Command,
    /// Start, advance and actuate failures, fault-injection outcomes, backend notes.
    Event,
}

/// The number of sensor streams.
const SENSORS: usize = SensorStream::ALL.len();

impl Topic {
    /// Every topic, in channel order: the tick, the sensor streams in table order, then the
    /// reel, sliders, truth, command and event.
    pub const ALL: [Topic; SENSORS + 6] = {
        let mut all = [Topic::Tick; SENSORS + 6];
        let mut i = 0;
        while i < SENSORS {
            all[1 + i] = Topic::Sensor(SensorStream::ALL[i]);
            i += 1;
        }
        all[SENSORS + 1] = Topic::Reel;
        all[SENSORS + 2] = Topic::Sliders;
        all[SENSORS + 3] = Topic::Truth;
        all[SENSORS + 4] = Topic::Command;
        all[SENSORS + 5] = Topic::Event;
        all
    };

    /// Its position in [`Topic::ALL`].
    pub fn index(self) -> usize {
        match self {
            Topic::Tick => 0,
            Topic::Sensor(s) => 1 + s as usize,
            Topic::Reel => SENSORS + 1,
            Topic::Sliders => SENSORS + 2,
            Topic::Truth => SENSORS + 3,
            Topic::Command => SENSORS + 4,
            Topic::Event => SENSORS + 5,
        }
    }

    /// The MCAP topic.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Tick => "/rig/tick",
            Topic::Sensor(s) => s.topic(),
            Topic::Reel => "/rig/reel",
            Topic::Sliders => "/rig/sliders",
            Topic::Truth => "/rig/truth",
            Topic::Command => "/rig/command",
            Topic::Event => "/rig/event",
        }
    }

    /// The topic of an MCAP channel name.
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The schema's name (`rig.replay.v1.<Stream>`).
    pub fn schema_name(self) -> String {
        let stream = &self.name()["/rig/".len()..];
        format!("{ENCODING}.{stream}")
    }

    /// The schema text: the layout, little-endian, after the common `u64 tick`.
    pub fn layout(self) -> &'static str {
        match self {
            Topic::Tick => "u64 tick; f64 lateness_s; u8 flags (bit 0: stop flag seen)",
            Topic::Sensor(s) => s.layout(),
            Topic::Reel => {
                "u64 tick; f64 length_m; f64 spool_speed_mps; f64 motor_current_a; \
                 u8 has_departure_angle (0/1); f64 departure_angle_rad (0 when absent); \
                 u8 drive_fault (0/1)"
            }
            Topic::Sliders => "u64 tick; f64[3] sliders_m",
            Topic::Truth => {
                "u64 tick; f64 t_s; f64[6] pose (x_m, y_m, z_m, roll_rad, pitch_rad, yaw_rad); \
                 f64[3] sliders_m; f64[3] reel_exit_m (world); f64[3] uav_m (world); \
                 f64[3] mast_top_m (world); f64 dz_m; f64 dr_m; f64 dz_dot_mps; f64 length_m; \
                 f64 stretched_length_m; f64 tension_top_n; f64 tension_bottom_n; f64 v_top_n; \
                 f64 arrival_angle_rad; f64 departure_angle_rad; f64 spool_speed_mps; \
                 f64 motor_torque_nm; f64 motor_voltage_v; f64 motor_current_a; \
                 u8 spool_drive_fault (0/1); u8[3] slider_drive_fault (0/1)"
            }
            Topic::Command => {
                "u64 tick; f64[3] slider_setpoints_m; u8 spool_kind (0 voltage V, 1 torque N·m); \
                 f64 spool_value"
            }
            Topic::Event => {
                "u64 tick; u8 kind (0 start failed, 1 advance failed, 2 actuate failed, \
                 3 fault injected, 4 fault refused, 5 note, 6 plant step failed); u8 note_kind (0 info, 1 warning, \
                 2 fault; 0 unless a note); u32 drain (the note's drain_notes call, 0-based; 0 \
                 unless a note); u32 text_len; u8[text_len] text (UTF-8)"
            }
        }
    }
}

/// What a recorded event says.
#[derive(Debug, Clone, PartialEq)]
pub enum EventWhat {
    /// `Lifecycle::start` failed: the run ended before tick 0 ([`device_error_text`]).
    StartFailed(String),
    /// `Sensors::read` failed at this tick (a lost device): the run ended there. The text is
    /// [`device_error_text`]'s.
    AdvanceFailed(String),
    /// The simulated plant's `SteppedPlant::step` failed at this tick (it diverged): the run
    /// ended there. The text is the error's as the run reported it.
    StepFailed(String),
    /// `Actuators::actuate` failed at this tick: the run ended there ([`device_error_text`]).
    ActuateFailed(String),
    /// A fault injection at this tick, and its outcome (`Err`: why it was refused).
    Injected(Result<(), String>),
    /// A backend note, handed over by the `drain`-th `drain_notes` call of the run.
    Note {
        /// The 0-based `drain_notes` call.
        drain: u32,
        /// Its kind.
        kind: NoteKind,
        /// Its text.
        text: String,
    },
}

/// One recorded event.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRecord {
    /// The tick it belongs to (for a note: the tick during which it was drained).
    pub tick: u64,
    /// What happened.
    pub what: EventWhat,
}

/// A decoded message.
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    /// [`Topic::Tick`]: lateness (s) and the stop flag.
    Tick(u64, f64, bool),
    /// [`Topic::Sensor`]: one sample.
    Sensor(u64, Reading),
    /// [`Topic::Reel`].
    Reel(u64, ReelReading),
    /// [`Topic::Sliders`].
    Sliders(u64, [f64; 3]),
    /// [`Topic::Truth`].
    Truth(u64, Box<GroundTruth>),
    /// [`Topic::Command`].
    Command(u64, Actuation),
    /// [`Topic::Event`].
    Event(EventRecord),
}

/// Encodes one message at a time into a reused buffer (nothing allocates once it has grown).
#[derive(Debug, Default)]
pub struct Encoder {
    w: Writer,
}

impl Encoder {
    fn start(&mut self, tick: u64) -> &mut Writer {
        self.w.clear().u64(tick)
    }

    /// [`Topic::Tick`].
    pub fn tick(&mut self, tick: u64, lateness_s: f64, signal: bool) -> &[u8] {
        self.start(tick).f64(lateness_s).u8(u8::from(signal));
        self.w.bytes()
    }
    /// [`Topic::Sensor`]: one sample, on its stream's channel.
    pub fn reading(&mut self, tick: u64, r: &Reading) -> &[u8] {
        r.encode(self.start(tick));
        self.w.bytes()
    }
    /// [`Topic::Sliders`].
    pub fn vector(&mut self, tick: u64, v: &[f64; 3]) -> &[u8] {
        self.start(tick).f3(v);
        self.w.bytes()
    }
    /// [`Topic::Reel`].
    pub fn reel(&mut self, tick: u64, r: &ReelReading) -> &[u8] {
        self.start(tick)
            .f64(r.length_m)
            .f64(r.spool_speed_mps)
            .f64(r.motor_current_a)
            .flag(r.departure_angle_rad.is_some())
            .f64(r.departure_angle_rad.unwrap_or(0.0))
            .flag(r.drive_fault);
        self.w.bytes()
    }
    /// [`Topic::Truth`]: every field of the ground truth.
    pub fn truth(&mut self, tick: u64, t: &GroundTruth) -> &[u8] {
        let p = &t.pose;
        let w = self.start(tick);
        w.f64(t.t_s)
            .f3(&[p.x_m, p.y_m, p.z_m])
            .f3(&[p.roll_rad, p.pitch_rad, p.yaw_rad])
            .f3(&t.sliders_m)
            .vec3(t.reel_exit_m)
            .vec3(t.uav_m)
            .vec3(t.mast_top_m)
            .f64(t.dz_m)
            .f64(t.dr_m)
            .f64(t.dz_dot_mps)
            .f64(t.length_m)
            .f64(t.stretched_length_m)
            .f64(t.tension_top_n)
            .f64(t.tension_bottom_n)
            .f64(t.v_top_n)
            .f64(t.arrival_angle_rad)
            .f64(t.departure_angle_rad)
            .f64(t.spool_speed_mps)
            .f64(t.motor_torque_nm)
            .f64(t.motor_voltage_v)
            .f64(t.motor_current_a)
            .flag(t.spool_drive_fault);
        for f in t.slider_drive_fault {
            w.flag(f);
        }
        self.w.bytes()
    }
    /// [`Topic::Command`].
    pub fn command(&mut self, tick: u64, c: &Actuation) -> &[u8] {
        let (kind, value) = match c.spool {
            SpoolCommand::Voltage { volts } => (0, volts),
            SpoolCommand::Torque { newton_metres } => (1, newton_metres),
        };
        self.start(tick)
            .f3(&c.slider_setpoints_m)
            .u8(kind)
            .f64(value);
        self.w.bytes()
    }
    /// [`Topic::Event`].
    pub fn event(&mut self, e: &EventRecord) -> &[u8] {
        let (kind, note, drain, text) = match &e.what {
            EventWhat::StartFailed(t) => (0, 0, 0, t.as_str()),
            EventWhat::AdvanceFailed(t) => (1, 0, 0, t.as_str()),
            EventWhat::ActuateFailed(t) => (2, 0, 0, t.as_str()),
            EventWhat::Injected(Ok(())) => (3, 0, 0, ""),
            EventWhat::Injected(Err(t)) => (4, 0, 0, t.as_str()),
            EventWhat::Note { drain, kind, text } => (5, note_code(*kind), *drain, text.as_str()),
            EventWhat::StepFailed(t) => (6, 0, 0, t.as_str()),
        };
        let len = u32::try_from(text.len()).unwrap_or(u32::MAX);
        let text = &text.as_bytes()[..len as usize];
        self.start(e.tick)
            .u8(kind)
            .u8(note)
            .u32(drain)
            .u32(len)
            .raw(text);
        self.w.bytes()
    }
}

fn note_code(kind: NoteKind) -> u8 {
    match kind {
        NoteKind::Info => 0,
        NoteKind::Warning => 1,
        NoteKind::Fault => 2,
    }
}

/// Decodes one payload of `topic`.
pub fn decode(topic: Topic, bytes: &[u8]) -> Result<Decoded, DecodeError> {
    let mut r = Reader::new(topic.name(), bytes);
    let tick = r.u64()?;
    let d = match topic {
        Topic::Tick => {
            let lateness = r.f64()?;
            match r.u8()? {
                f if f & !1 == 0 => Decoded::Tick(tick, lateness, f == 1),
                f => return Err(r.error(format!("flags {f:#04x} has unknown bits"))),
            }
        }
        Topic::Sensor(stream) => Decoded::Sensor(tick, Reading::decode(stream, &mut r)?),
        Topic::Sliders => Decoded::Sliders(tick, r.f3()?),
        Topic::Reel => Decoded::Reel(tick, decode_reel(&mut r)?),
        Topic::Truth => Decoded::Truth(tick, Box::new(decode_truth(&mut r)?)),
        Topic::Command => {
            let sliders = r.f3()?;
            let kind = r.u8()?;
            let value = r.f64()?;
            let spool = match kind {
                0 => SpoolCommand::Voltage { volts: value },
                1 => SpoolCommand::Torque {
                    newton_metres: value,
                },
                k => return Err(r.error(format!("spool_kind {k} is not 0 or 1"))),
            };
            Decoded::Command(
                tick,
                Actuation {
                    slider_setpoints_m: sliders,
                    spool,
                },
            )
        }
        Topic::Event => Decoded::Event(EventRecord {
            tick,
            what: decode_event(&mut r)?,
        }),
    };
    r.end(d)
}

fn decode_reel(r: &mut Reader<'_>) -> Result<ReelReading, DecodeError> {
    let length_m = r.f64()?;
    let spool_speed_mps = r.f64()?;
    let motor_current_a = r.f64()?;
    let has_angle = r.flag("has_departure_angle")?;
    let angle = r.f64()?;
    Ok(ReelReading {
        length_m,
        spool_speed_mps,
        motor_current_a,
        departure_angle_rad: has_angle.then_some(angle),
        drive_fault: r.flag("drive_fault")?,
    })
}

fn decode_truth(r: &mut Reader<'_>) -> Result<GroundTruth, DecodeError> {
    let t_s = r.f64()?;
    let [x_m, y_m, z_m] = r.f3()?;
    let [roll_rad, pitch_rad, yaw_rad] = r.f3()?;
    Ok(GroundTruth {
        t_s,
        pose: Pose {
            x_m,
            y_m,
            z_m,
            roll_rad,
            pitch_rad,
            yaw_rad,
        },
        sliders_m: r.f3()?,
        reel_exit_m: r.vec3()?,
        uav_m: r.vec3()?,
        mast_top_m: r.vec3()?,
        dz_m: r.f64()?,
        dr_m: r.f64()?,
        dz_dot_mps: r.f64()?,
        length_m: r.f64()?,
        stretched_length_m: r.f64()?,
        tension_top_n: r.f64()?,
        tension_bottom_n: r.f64()?,
        v_top_n: r.f64()?,
        arrival_angle_rad: r.f64()?,
        departure_angle_rad: r.f64()?,
        spool_speed_mps: r.f64()?,
        motor_torque_nm: r.f64()?,
        motor_voltage_v: r.f64()?,
        motor_current_a: r.f64()?,
        spool_drive_fault: r.flag("spool_drive_fault")?,
        slider_drive_fault: [
            r.flag("slider_drive_fault")?,
            r.flag("slider_drive_fault")?,
            r.flag("slider_drive_fault")?,
        ],
    })
}

fn decode_event(r: &mut Reader<'_>) -> Result<EventWhat, DecodeError> {
    let kind = r.u8()?;
    let note = r.u8()?;
    let drain = r.u32()?;
    let len = r.u32()? as usize;
    let text = std::str::from_utf8(r.take(len)?)
        .map_err(|e| r.error(format!("text is not UTF-8: {e}")))?
        .to_owned();
    let note_kind = match note {
        0 => NoteKind::Info,
        1 => NoteKind::Warning,
        2 => NoteKind::Fault,
        n => return Err(r.error(format!("note_kind {n} is not 0, 1 or 2"))),
    };
    Ok(match kind {
        0 => EventWhat::StartFailed(text),
        1 => EventWhat::AdvanceFailed(text),
        2 => EventWhat::ActuateFailed(text),
        3 => EventWhat::Injected(Ok(())),
        4 => EventWhat::Injected(Err(text)),
        5 => EventWhat::Note {
            drain,
            kind: note_kind,
            text,
        },
        6 => EventWhat::StepFailed(text),
        k => return Err(r.error(format!("event kind {k} is not 0 to 6"))),
    })
}

/// A device error as an event's text: `lost|STREAM|REASON` or `start|STREAM|REASON`.
pub fn device_error_text(e: &DeviceError) -> String {
    let (kind, reason) = match e {
        DeviceError::Lost { reason, .. } => ("lost", reason),
        DeviceError::Start { reason, .. } => ("start", reason),
    };
    format!("{kind}|{}|{reason}", e.stream())
}

/// The device error of [`device_error_text`]'s text (a stream the run cannot name becomes
/// `device`; text without the fields is the reason of a lost `device`).
pub fn device_error_of(text: &str) -> DeviceError {
    let mut parts = text.splitn(3, '|');
    let (kind, stream, reason) = match (parts.next(), parts.next(), parts.next()) {
        (Some(k), Some(s), Some(r)) => (k, s, r),
        _ => ("lost", "device", text),
    };
    let stream = Stream::ALL
        .iter()
        .map(|s| s.key())
        .chain(OTHER_STREAMS)
        .find(|known| *known == stream)
        .unwrap_or("device");
    let reason = reason.to_owned();
    match kind {
        "start" => DeviceError::Start { stream, reason },
        _ => DeviceError::Lost { stream, reason },
    }
}

/// The streams a [`DeviceError`] names besides the devices file's ([`Stream::ALL`]).
const OTHER_STREAMS: [&str; 2] = ["receivers", "device"];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Vector;
    use crate::msg::{DgpsSample, ImuSample, MocapSample, SurrogateSample};
    use proptest::prelude::*;

    /// One sample's message on its stream's channel.
    fn sensor(e: &mut Encoder, r: Reading) -> (Topic, Vec<u8>, Decoded) {
        (
            Topic::Sensor(r.stream()),
            e.reading(8, &r).to_vec(),
            Decoded::Sensor(8, r),
        )
    }

    fn samples() -> Vec<(Topic, Vec<u8>, Decoded)> {
        let mut e = Encoder::default();
        let reel = ReelReading {
            length_m: 4.5,
            spool_speed_mps: -0.1,
            motor_current_a: 0.3,
            departure_angle_rad: Some(f64::NAN),
            drive_fault: true,
        };
        let hw_reel = ReelReading {
            departure_angle_rad: None,
            drive_fault: false,
            ..reel
        };
        let dgps = DgpsSample {
            arrival_time_s: 1.25,
            itow_ms: 123_456,
            rel_ned_m: Vector::new([1.0, -2.0, -3.5]),
            valid: true,
        };
        let command = Actuation {
            slider_setpoints_m: [0.1, 0.2, 0.3],
            spool: SpoolCommand::Torque {
                newton_metres: -0.4,
            },
        };
        let surrogate = SurrogateSample {
            sender_time_s: 12.5,
            load_n: -0.0,
            arrival_angle_rad: 0.7,
        };
        let mocap = MocapSample {
            capture_time_s: 1.0,
            arrival_time_s: 1.004,
            uav_m: Vector::new([0.1, 0.2, 5.0]),
            reel_exit_m: Vector::new([0.0, -0.1, 0.3]),
        };
        let imu = ImuSample {
            t_s: 0.99,
            specific_force_mps2: Vector::new([0.01, -0.02, 9.81]),
        };
        let truth = Box::new(GroundTruth {
            t_s: 2.0,
            pose: Pose {
                x_m: 0.01,
                y_m: 0.02,
                z_m: 1.1,
                roll_rad: 0.03,
                pitch_rad: 0.04,
                yaw_rad: 0.05,
            },
            sliders_m: [0.4, 0.5, 0.6],
            reel_exit_m: Vector::new([0.0, 0.0, 0.3]),
            uav_m: Vector::new([0.5, 0.1, 6.0]),
            mast_top_m: Vector::new([1.0, 1.0, 2.0]),
            dz_m: 5.7,
            dr_m: 0.51,
            dz_dot_mps: -0.2,
            length_m: 6.1,
            stretched_length_m: 6.12,
            tension_top_n: 3.0,
            tension_bottom_n: 3.5,
            v_top_n: 2.9,
            arrival_angle_rad: 1.2,
            departure_angle_rad: 1.0,
            spool_speed_mps: 0.05,
            motor_torque_nm: 0.2,
            motor_voltage_v: 4.0,
            motor_current_a: 0.8,
            spool_drive_fault: false,
            slider_drive_fault: [false, true, false],
        });
        let step = EventRecord {
            tick: 11,
            what: EventWhat::StepFailed("plant diverged at t = 0.110 s: NaN".into()),
        };
        let note = EventRecord {
            tick: 9,
            what: EventWhat::Note {
                drain: 19,
                kind: NoteKind::Fault,
                text: "drive 3 lost ✓".into(),
            },
        };
        vec![
            (
                Topic::Tick,
                e.tick(7, 1.5e-4, true).to_vec(),
                Decoded::Tick(7, 1.5e-4, true),
            ),
            (
                Topic::Reel,
                e.reel(8, &reel).to_vec(),
                Decoded::Reel(8, reel),
            ),
            (
                Topic::Reel,
                e.reel(8, &hw_reel).to_vec(),
                Decoded::Reel(8, hw_reel),
            ),
            sensor(&mut e, Reading::Dgps(dgps)),
            sensor(&mut e, Reading::Surrogate(surrogate)),
            sensor(&mut e, Reading::Mocap(mocap)),
            sensor(&mut e, Reading::Imu2(imu)),
            (
                Topic::Truth,
                e.truth(8, &truth).to_vec(),
                Decoded::Truth(8, truth),
            ),
            (Topic::Event, e.event(&step).to_vec(), Decoded::Event(step)),
            (
                Topic::Command,
                e.command(8, &command).to_vec(),
                Decoded::Command(8, command),
            ),
            (Topic::Event, e.event(&note).to_vec(), Decoded::Event(note)),
        ]
    }

    #[test]
    fn every_layout_round_trips_bit_for_bit() {
        for (topic, bytes, want) in samples() {
            let got = decode(topic, &bytes).unwrap();
            // NaN != NaN: compare the re-encoding instead of the values.
            assert_eq!(format!("{got:?}"), format!("{want:?}"), "{topic:?}");
        }
        let (_, bytes, _) = &samples()[1];
        let Ok(Decoded::Reel(_, r)) = decode(Topic::Reel, bytes) else {
            panic!("reel")
        };
        assert!(r.departure_angle_rad.is_some_and(f64::is_nan));
        let (_, bytes, _) = &samples()[2];
        let Ok(Decoded::Reel(_, r)) = decode(Topic::Reel, bytes) else {
            panic!("reel")
        };
        assert_eq!(r.departure_angle_rad, None);
        let all = samples();
        let surrogate = Topic::Sensor(SensorStream::Surrogate);
        let Some((_, bytes, _)) = all.iter().find(|(t, ..)| *t == surrogate) else {
            panic!("no surrogate sample")
        };
        let Ok(Decoded::Sensor(_, Reading::Surrogate(s))) = decode(surrogate, bytes) else {
            panic!("surrogate")
        };
        assert!(s.load_n.is_sign_negative(), "-0.0 keeps its sign");
    }

    #[test]
    fn channels_names_and_sensor_layouts_are_those_of_docs_replay_md() {
        // Today's channels in their order (a new sensor's channel comes after `/rig/imu2`).
        let names: Vec<_> = Topic::ALL.iter().map(|t| t.name()).collect();
        let known: Vec<_> = names
            .iter()
            .copied()
            .filter(|n| KNOWN.contains(n))
            .collect();
        const KNOWN: [&str; 11] = [
            "/rig/tick",
            "/rig/surrogate",
            "/rig/mocap",
            "/rig/dgps",
            "/rig/imu1",
            "/rig/imu2",
            "/rig/reel",
            "/rig/sliders",
            "/rig/truth",
            "/rig/command",
            "/rig/event",
        ];
        assert_eq!(known, KNOWN);
        for (i, t) in Topic::ALL.into_iter().enumerate() {
            assert_eq!(t.index(), i);
            assert_eq!(Topic::from_name(t.name()), Some(t));
        }
        let layout = |s| Topic::Sensor(s).layout();
        assert_eq!(
            layout(SensorStream::Surrogate),
            "u64 tick; f64 sender_time_s; f64 load_n; f64 arrival_angle_rad"
        );
        assert_eq!(
            layout(SensorStream::Mocap),
            "u64 tick; f64 capture_time_s; f64 arrival_time_s; f64[3] uav_m (world); \
             f64[3] reel_exit_m (world)"
        );
        assert_eq!(
            layout(SensorStream::Dgps),
            "u64 tick; f64 arrival_time_s; u32 itow_ms; f64[3] rel_ned_m (NED); u8 valid (0/1)"
        );
        for imu in [SensorStream::Imu1, SensorStream::Imu2] {
            assert_eq!(
                layout(imu),
                "u64 tick; f64 t_s; f64[3] specific_force_mps2 (platform)"
            );
        }
        // Message sizes as docs/replay.md lists them.
        let mut e = Encoder::default();
        for (topic, bytes, _) in samples() {
            let want = match topic.name() {
                "/rig/surrogate" => 32,
                "/rig/mocap" => 72,
                "/rig/dgps" => 45,
                "/rig/imu2" => 40,
                _ => continue,
            };
            assert_eq!(bytes.len(), want, "{topic:?}");
        }
        assert_eq!(e.tick(0, 0.0, false).len(), 17);
    }

    #[test]
    fn truncated_and_padded_payloads_are_refused_with_the_stream() {
        for (topic, bytes, _) in samples() {
            for n in 0..bytes.len() {
                let e = decode(topic, &bytes[..n]).unwrap_err();
                assert_eq!(e.topic, topic.name());
                assert!(e.reason.contains("ends inside"), "{e}");
            }
            let mut long = bytes.clone();
            long.push(0);
            let e = decode(topic, &long).unwrap_err();
            assert!(e.reason.contains("after its last field"), "{e}");
        }
    }

    #[test]
    fn bad_tags_are_refused() {
        let mut e = Encoder::default();
        let mut b = e.tick(1, 0.0, false).to_vec();
        b[16] = 2;
        assert!(
            decode(Topic::Tick, &b)
                .unwrap_err()
                .reason
                .contains("flags")
        );
        let mut b = e.command(1, &Actuation::default()).to_vec();
        b[8 + 24] = 7;
        assert!(
            decode(Topic::Command, &b)
                .unwrap_err()
                .reason
                .contains("spool_kind")
        );
    }

    #[test]
    fn device_errors_come_back_from_their_text() {
        let lost = DeviceError::Lost {
            stream: "imu2",
            reason: "no sample for 0.5 s | watchdog".into(),
        };
        let start = DeviceError::Start {
            stream: "can",
            reason: "devices.toml: can0: no such device".into(),
        };
        for e in [lost, start] {
            assert_eq!(device_error_of(&device_error_text(&e)), e);
        }
    }

    proptest! {
        #[test]
        fn garbage_never_panics(topic in 0usize..11, bytes in proptest::collection::vec(any::<u8>(), 0..160)) {
            let _ = decode(Topic::ALL[topic], &bytes);
        }

        #[test]
        fn flipped_bytes_decode_or_are_refused(index in 0usize..64, value in any::<u8>()) {
            for (topic, mut bytes, _) in samples() {
                let i = index % bytes.len();
                bytes[i] = value;
                let _ = decode(topic, &bytes);
            }
        }
    }
}
