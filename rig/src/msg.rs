//! The rig's one message vocabulary: what each sensor delivers, what the tick sends to the
//! actuators, and the simulated plant's ground truth. The simulated plant ([`crate::plant`])
//! fills a [`SensorBatch`]; the plant process (`rig plant`, [`crate::plant_process`]) puts the
//! same batch on the wires; the device receivers ([`crate::devices::receive`]) deliver the
//! same sample types, one [`Reading`] each; the tick ([`crate::experiment`]) reads one [`Readings`] per tick and sends one
//! [`Actuation`]. Where `reel` has the type, it is `reel`'s: [`SpoolCommand`],
//! [`ControlInput`], [`GateDecision`]; the platform's commanded pose is
//! [`crate::psr::PlatformTarget`].
//!
//! Frames ([`crate::frame`]): positions are [`World`] vectors (z up, m); the dGPS relative
//! position is [`Ned`] (north = world +x, east = world −y, down = world −z); specific force is
//! [`Platform`] (m/s², ≈ +9.81 on z at rest). Times are f64 seconds: plant time in the simulated
//! plant, the run clock in the tick, except `sender_time_s` (the surrogate's own clock) and
//! `itow_ms` (GNSS time of week). Absent is `None`, never NaN.
//!
//! The sensor streams are declared once, in the `sensor_streams!` table below: each row names
//! the stream's field, its [`SensorStream`] id, its sample type and whether the tick keeps its
//! latest sample (`Option`) or every sample (`Vec`). From that table come [`SensorBatch`],
//! [`Readings`] (fields, `clear`, `take_latest`, `push`), the one-sample enum [`Reading`] that
//! the device receivers deliver, and the recording's sensor channels (`replay::codec`). How a
//! sample is recorded is its [`SensorSample`] implementation, next to its type (the byte
//! primitives are in [`bytes`]). A new sensor is, here, its sample type, its `SensorSample`
//! implementation and one row of the table; then its source and the stage that uses it
//! (docs/architecture.md, "Adding a sensor").

pub mod bytes;

use self::bytes::{DecodeError, Reader, Writer};
use crate::frame::{Ned, Platform, RelativePosition, Vector, World};
pub use crate::psr::PlatformTarget;
use crate::psr::Pose;
pub use reel::control::{ControlInput, SpoolCommand};
pub use reel::estimate::GateDecision;

/// One surrogate datagram's content (100 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurrogateSample {
    /// The surrogate's own clock at sampling (s).
    pub sender_time_s: f64,
    /// Load-cell reading: vertical tension component at the UAV through the fulcrum (N).
    pub load_n: f64,
    /// Arrival-angle potentiometer reading β, above the horizontal (rad).
    pub arrival_angle_rad: f64,
}

/// One motion-capture frame: the two rigid bodies (120 Hz), world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// Time of the exposure (s).
    pub capture_time_s: f64,
    /// Time the frame reaches the runner (s).
    pub arrival_time_s: f64,
    /// UAV attachment (m).
    pub uav_m: Vector<World>,
    /// Reel tether exit (m).
    pub reel_exit_m: Vector<World>,
}

impl MocapSample {
    /// Δ = UAV − reel exit.
    pub fn relative_position(&self) -> RelativePosition {
        RelativePosition::between(self.uav_m, self.reel_exit_m)
    }
}

/// One dGPS relative-position message (4 Hz): UAV − mast antenna.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DgpsSample {
    /// Time the message reaches the runner (s).
    pub arrival_time_s: f64,
    /// GNSS time of week of the solution (ms).
    pub itow_ms: u32,
    /// UAV − mast antenna (m).
    pub rel_ned_m: Vector<Ned>,
    /// The receiver's own validity flag (fix OK and relative position valid).
    pub valid: bool,
}

/// One accelerometer sample (100 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Time of the sample (s).
    pub t_s: f64,
    /// Specific force R^T·(a + g·ẑ), platform frame, bias and noise included (m/s²).
    pub specific_force_mps2: Vector<Platform>,
}

/// A sensor's sample: how the tick keeps it ([`Readings`]) and how it is recorded
/// (`replay.mcap`, docs/replay.md). Implemented next to each sample type.
pub trait SensorSample: Copy {
    /// The recording's message layout in words: the common `u64 tick`, then the fields as
    /// [`SensorSample::encode`] writes them (the MCAP schema's data).
    const LAYOUT: &'static str;

    /// Sets the sample's run-clock times to `t_s` (s since the run started), the time the
    /// hardware backend took it from its receiver; a receiver leaves them 0 (it does not know
    /// when the run started). Times of the sender's own clock are left as they are.
    fn stamp(&mut self, t_s: f64);

    /// The sample the tick keeps of one plant step's samples, in arrival order (the last to
    /// arrive unless the stream says otherwise).
    fn latest(batch: &[Self]) -> Option<Self> {
        batch.last().copied()
    }

    /// Appends the fields after the tick, in [`SensorSample::LAYOUT`]'s order.
    fn encode(&self, w: &mut Writer);

    /// Reads the fields after the tick.
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError>;
}

impl SensorSample for SurrogateSample {
    const LAYOUT: &'static str = "u64 tick; f64 sender_time_s; f64 load_n; f64 arrival_angle_rad";

    /// The surrogate's sample has only its sender's time.
    fn stamp(&mut self, _t_s: f64) {}

    fn encode(&self, w: &mut Writer) {
        w.f64(self.sender_time_s)
            .f64(self.load_n)
            .f64(self.arrival_angle_rad);
    }

    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(SurrogateSample {
            sender_time_s: r.f64()?,
            load_n: r.f64()?,
            arrival_angle_rad: r.f64()?,
        })
    }
}

impl SensorSample for MocapSample {
    const LAYOUT: &'static str = "u64 tick; f64 capture_time_s; f64 arrival_time_s; \
         f64[3] uav_m (world); f64[3] reel_exit_m (world)";

    /// The hardware backend has no exposure time of its own: capture = arrival = `t_s`.
    fn stamp(&mut self, t_s: f64) {
        self.capture_time_s = t_s;
        self.arrival_time_s = t_s;
    }

    /// The latest capture (frames may arrive out of order).
    fn latest(batch: &[Self]) -> Option<Self> {
        batch
            .iter()
            .max_by(|x, y| x.capture_time_s.total_cmp(&y.capture_time_s))
            .copied()
    }

    fn encode(&self, w: &mut Writer) {
        w.f64(self.capture_time_s)
            .f64(self.arrival_time_s)
            .vec3(self.uav_m)
            .vec3(self.reel_exit_m);
    }

    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(MocapSample {
            capture_time_s: r.f64()?,
            arrival_time_s: r.f64()?,
            uav_m: r.vec3()?,
            reel_exit_m: r.vec3()?,
        })
    }
}

impl SensorSample for DgpsSample {
    const LAYOUT: &'static str =
        "u64 tick; f64 arrival_time_s; u32 itow_ms; f64[3] rel_ned_m (NED); u8 valid (0/1)";

    fn stamp(&mut self, t_s: f64) {
        self.arrival_time_s = t_s;
    }

    fn encode(&self, w: &mut Writer) {
        w.f64(self.arrival_time_s)
            .u32(self.itow_ms)
            .vec3(self.rel_ned_m)
            .flag(self.valid);
    }

    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(DgpsSample {
            arrival_time_s: r.f64()?,
            itow_ms: r.u32()?,
            rel_ned_m: r.vec3()?,
            valid: r.flag("valid")?,
        })
    }
}

impl SensorSample for ImuSample {
    const LAYOUT: &'static str = "u64 tick; f64 t_s; f64[3] specific_force_mps2 (platform)";

    fn stamp(&mut self, t_s: f64) {
        self.t_s = t_s;
    }

    fn encode(&self, w: &mut Writer) {
        w.f64(self.t_s).vec3(self.specific_force_mps2);
    }

    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(ImuSample {
            t_s: r.f64()?,
            specific_force_mps2: r.vec3()?,
        })
    }
}

/// The reel's own readings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReelReading {
    /// Encoder: paid-out (unstretched) length (m).
    pub length_m: f64,
    /// Spool surface speed, positive paying out (m/s).
    pub spool_speed_mps: f64,
    /// Motor current (A).
    pub motor_current_a: f64,
    /// Guide-arm departure angle γ above the horizontal (rad); `None` where it has no wire
    /// (the hardware backend).
    pub departure_angle_rad: Option<f64>,
    /// The spool drive reports a fault.
    pub drive_fault: bool,
}

/// How [`Readings`] keeps a stream: its latest sample (`Option`) or every sample (`Vec`, reused:
/// no allocation per tick once it has grown).
trait Slot<T: SensorSample> {
    /// Every sample kept (a `Vec`), not only the latest.
    const EVERY: bool;
    fn clear(&mut self);
    fn put(&mut self, sample: T);
    fn take_batch(&mut self, batch: &[T]);
    fn as_slice(&self) -> &[T];
    fn copy_from(&mut self, other: &Self);
    /// A copy for a record: the latest sample, or an empty `Vec` (not allocated).
    fn latest_copy(&self) -> Self;
}

impl<T: SensorSample> Slot<T> for Option<T> {
    const EVERY: bool = false;
    fn clear(&mut self) {
        *self = None;
    }
    fn put(&mut self, sample: T) {
        *self = Some(sample);
    }
    fn take_batch(&mut self, batch: &[T]) {
        *self = T::latest(batch);
    }
    fn as_slice(&self) -> &[T] {
        Option::as_slice(self)
    }
    fn copy_from(&mut self, other: &Self) {
        *self = *other;
    }
    fn latest_copy(&self) -> Self {
        *self
    }
}

impl<T: SensorSample> Slot<T> for Vec<T> {
    const EVERY: bool = true;
    fn clear(&mut self) {
        Vec::clear(self);
    }
    fn put(&mut self, sample: T) {
        self.push(sample);
    }
    fn take_batch(&mut self, batch: &[T]) {
        self.extend_from_slice(batch);
    }
    fn as_slice(&self) -> &[T] {
        self
    }
    fn copy_from(&mut self, other: &Self) {
        self.clear();
        self.extend_from_slice(other);
    }
    fn latest_copy(&self) -> Self {
        Vec::new()
    }
}

/// The type a [`Readings`] field has: `latest` → `Option`, `every` → `Vec`.
macro_rules! kept {
    (latest, $t:ty) => { Option<$t> };
    (every, $t:ty) => { Vec<$t> };
}

/// Declares the sensor streams (the table below is its one use): [`SensorStream`],
/// [`Reading`], [`SensorBatch`] and [`Readings`] with their per-stream methods.
macro_rules! sensor_streams {
    ($(
        $(#[doc = $doc:literal])*
        $field:ident / $variant:ident : $ty:ty, $keep:ident;
    )*) => {
        /// A sensor stream (one row of the table in `msg.rs`), in table order: the recording's
        /// channel order too.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum SensorStream {
            $( $(#[doc = $doc])* $variant, )*
        }

        impl SensorStream {
            /// Every stream, in table order.
            pub const ALL: [SensorStream; [$(SensorStream::$variant),*].len()] =
                [$(SensorStream::$variant),*];

            /// Its field in [`Readings`] and [`SensorBatch`], and its key in the devices file.
            pub fn key(self) -> &'static str {
                match self { $( SensorStream::$variant => stringify!($field), )* }
            }

            /// Its recording channel (`/rig/<key>`, docs/replay.md).
            pub fn topic(self) -> &'static str {
                match self { $( SensorStream::$variant => concat!("/rig/", stringify!($field)), )* }
            }

            /// Its recording layout ([`SensorSample::LAYOUT`]).
            pub fn layout(self) -> &'static str {
                match self { $( SensorStream::$variant => <$ty as SensorSample>::LAYOUT, )* }
            }

            /// The stream of a devices-file key.
            pub fn from_key(key: &str) -> Option<SensorStream> {
                SensorStream::ALL.into_iter().find(|s| s.key() == key)
            }

            /// Whether the tick keeps every sample of the stream (else only the latest).
            pub fn keeps_every(self) -> bool {
                match self { $( SensorStream::$variant => <kept!($keep, $ty) as Slot<$ty>>::EVERY, )* }
            }
        }

        /// One sample of one stream: what a device receiver delivers and a recording holds.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum Reading {
            $( $(#[doc = $doc])* $variant($ty), )*
        }

        impl Reading {
            /// Its stream.
            pub fn stream(&self) -> SensorStream {
                match self { $( Reading::$variant(_) => SensorStream::$variant, )* }
            }

            /// The sample with its run-clock times set to `t_s` ([`SensorSample::stamp`]).
            pub fn stamped(self, t_s: f64) -> Reading {
                match self {
                    $( Reading::$variant(mut s) => {
                        s.stamp(t_s);
                        Reading::$variant(s)
                    } )*
                }
            }

            /// Appends the sample's fields ([`SensorSample::encode`]).
            pub fn encode(&self, w: &mut Writer) {
                match self { $( Reading::$variant(s) => s.encode(w), )* }
            }

            /// Reads a sample of `stream` ([`SensorSample::decode`]).
            pub fn decode(stream: SensorStream, r: &mut Reader<'_>) -> Result<Reading, DecodeError> {
                Ok(match stream {
                    $( SensorStream::$variant => Reading::$variant(<$ty as SensorSample>::decode(r)?), )*
                })
            }
        }

        /// Every sample that arrived during one plant step, in arrival order per sensor.
        /// Caller-owned and reused: cleared, never shrunk.
        #[derive(Debug, Clone, Default)]
        pub struct SensorBatch {
            $( $(#[doc = $doc])* pub $field: Vec<$ty>, )*
            /// Reel readings at the end of the interval.
            pub reel: ReelReading,
            /// Surrogate datagrams that arrived corrupted during the interval (counted, not
            /// delivered).
            pub surrogate_corrupted: u32,
        }

        impl SensorBatch {
            /// Empties every list, keeping the allocations.
            pub fn clear(&mut self) {
                $( self.$field.clear(); )*
                self.reel = ReelReading::default();
                self.surrogate_corrupted = 0;
            }

            /// The number of sensor samples in the batch (the reel's reading not counted).
            pub fn len(&self) -> usize {
                0 $( + self.$field.len() )*
            }

            /// Whether the batch has no sensor sample.
            pub fn is_empty(&self) -> bool {
                self.len() == 0
            }
        }

        /// What the tick reads: the latest sample of each `latest` stream that arrived during
        /// the tick, every sample of each `every` stream (its Vec reused: no allocation per
        /// tick), the reel and the sliders.
        #[derive(Debug, Clone, PartialEq, Default)]
        pub struct Readings {
            $( $(#[doc = $doc])* pub $field: kept!($keep, $ty), )*
            /// The reel.
            pub reel: ReelReading,
            /// Slider positions reported by the drives (m).
            pub sliders_m: [f64; 3],
        }

        impl Readings {
            /// Empties the per-tick streams (keeps the Vecs' capacity).
            pub fn clear(&mut self) {
                $( Slot::clear(&mut self.$field); )*
            }

            /// The tick's readings from one plant step's batch: the latest of each `latest`
            /// stream ([`SensorSample::latest`]; MoCap: the latest capture), every sample of the
            /// `every` streams, the reel; `sliders_m` is left to the caller.
            pub fn take_latest(&mut self, b: &SensorBatch) {
                $( Slot::take_batch(&mut self.$field, &b.$field); )*
                self.reel = b.reel;
            }

            /// Places one sample (a `latest` stream: the newest wins; an `every` stream: kept
            /// in order).
            pub fn push(&mut self, reading: Reading) {
                match reading { $( Reading::$variant(s) => Slot::put(&mut self.$field, s), )* }
            }

            /// Drops every sample of `stream` this tick.
            pub fn drop_stream(&mut self, stream: SensorStream) {
                match stream { $( SensorStream::$variant => Slot::clear(&mut self.$field), )* }
            }

            /// Calls `f` with every sample, stream by stream in table order.
            pub fn for_each(&self, mut f: impl FnMut(Reading)) {
                $( for s in Slot::as_slice(&self.$field) {
                    f(Reading::$variant(*s));
                } )*
            }

            /// Makes `self` equal to `other`, reusing its Vecs (no allocation once grown).
            pub fn copy_from(&mut self, other: &Readings) {
                $( Slot::copy_from(&mut self.$field, &other.$field); )*
                self.reel = other.reel;
                self.sliders_m = other.sliders_m;
            }

            /// A copy without the `every` streams' samples (their Vecs empty, not allocated):
            /// what a per-tick record holds when those samples go on their own.
            pub fn latest_copy(&self) -> Readings {
                Readings {
                    $( $field: Slot::latest_copy(&self.$field), )*
                    reel: self.reel,
                    sliders_m: self.sliders_m,
                }
            }
        }
    };
}

// The sensor streams: one row each (field / id: sample type, `latest` or `every`).
sensor_streams! {
    /// The surrogate's datagrams (its latest this tick).
    surrogate / Surrogate: SurrogateSample, latest;
    /// Motion-capture frames with both rigid bodies (the latest capture this tick).
    mocap / Mocap: MocapSample, latest;
    /// dGPS messages (every one, in arrival order).
    dgps / Dgps: DgpsSample, every;
    /// Accelerometer 1 (its latest sample).
    imu1 / Imu1: ImuSample, latest;
    /// Accelerometer 2 (its latest sample).
    imu2 / Imu2: ImuSample, latest;
}

/// What the tick commands: the slider setpoints and the spool (positive pays out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    /// Slider setpoints (m, slider coordinates, as `psr` inverse kinematics gives them).
    pub slider_setpoints_m: [f64; 3],
    /// The spool drive command.
    pub spool: SpoolCommand,
}

impl Default for Actuation {
    /// Sliders at 0, the spool at 0 V.
    fn default() -> Self {
        Actuation {
            slider_setpoints_m: [0.0; 3],
            spool: SpoolCommand::Voltage { volts: 0.0 },
        }
    }
}

/// The simulated plant's true state at the end of the last step (the default: everything 0,
/// no fault).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GroundTruth {
    /// Plant time (s).
    pub t_s: f64,
    /// Platform pose.
    pub pose: Pose,
    /// Slider positions (m).
    pub sliders_m: [f64; 3],
    /// Reel tether exit (m).
    pub reel_exit_m: Vector<World>,
    /// UAV attachment (m).
    pub uav_m: Vector<World>,
    /// dGPS base antenna on the mast (m).
    pub mast_top_m: Vector<World>,
    /// Δz = UAV − reel exit, vertical (m).
    pub dz_m: f64,
    /// Δr = horizontal distance UAV − reel exit (m).
    pub dr_m: f64,
    /// Rate of Δz (m/s).
    pub dz_dot_mps: f64,
    /// Paid-out unstretched length (m).
    pub length_m: f64,
    /// Stretched length of the suspended tether (m).
    pub stretched_length_m: f64,
    /// Tension at the UAV (N).
    pub tension_top_n: f64,
    /// Tension at the reel exit (N).
    pub tension_bottom_n: f64,
    /// Vertical tension component at the UAV (pulls it down) (N).
    pub v_top_n: f64,
    /// Arrival angle β (rad).
    pub arrival_angle_rad: f64,
    /// Departure angle γ (rad).
    pub departure_angle_rad: f64,
    /// Spool surface speed, positive paying out (m/s).
    pub spool_speed_mps: f64,
    /// Motor torque on the spool shaft (N·m).
    pub motor_torque_nm: f64,
    /// Motor terminal voltage (V).
    pub motor_voltage_v: f64,
    /// Motor current (A).
    pub motor_current_a: f64,
    /// The spool drive is faulted.
    pub spool_drive_fault: bool,
    /// Each slider drive is faulted.
    pub slider_drive_fault: [bool; 3],
}

impl GroundTruth {
    /// The true Δ.
    pub fn relative_position(&self) -> RelativePosition {
        RelativePosition {
            dr_m: self.dr_m,
            dz_m: self.dz_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu(t_s: f64) -> ImuSample {
        ImuSample {
            t_s,
            specific_force_mps2: Vector::new([0.0, 0.0, 9.8 + t_s]),
        }
    }

    #[test]
    fn readings_take_the_latest_of_each_stream_and_every_dgps() {
        let mocap = |capture_time_s: f64| MocapSample {
            capture_time_s,
            arrival_time_s: 0.5,
            uav_m: Vector::new([capture_time_s, 0.0, 5.0]),
            reel_exit_m: Vector::new([0.0; 3]),
        };
        let dgps = DgpsSample {
            arrival_time_s: 0.1,
            itow_ms: 7,
            rel_ned_m: Vector::new([1.0, 0.0, -2.0]),
            valid: true,
        };
        let batch = SensorBatch {
            mocap: vec![mocap(0.2), mocap(0.3), mocap(0.1)],
            dgps: vec![dgps, dgps],
            imu1: vec![imu(0.1), imu(0.2)],
            ..SensorBatch::default()
        };
        let mut r = Readings::default();
        r.take_latest(&batch);
        assert_eq!(r.mocap.map(|m| m.capture_time_s), Some(0.3));
        assert_eq!(r.dgps.len(), 2);
        assert_eq!(r.imu1, Some(imu(0.2)));
        assert_eq!(r.imu2, None);
        assert_eq!(r.surrogate, None);
        assert_eq!(batch.len(), 7);
        r.clear();
        assert!(r.dgps.is_empty() && r.imu1.is_none() && r.mocap.is_none());
    }

    #[test]
    fn readings_push_stamp_and_copy_stream_by_stream() {
        let mut r = Readings::default();
        let d = DgpsSample {
            arrival_time_s: 0.0,
            itow_ms: 1,
            rel_ned_m: Vector::new([1.0, 0.0, -2.0]),
            valid: true,
        };
        r.push(Reading::Imu1(imu(0.1)));
        r.push(Reading::Imu1(imu(0.2)).stamped(0.7));
        r.push(Reading::Dgps(d).stamped(0.5));
        r.push(Reading::Dgps(d));
        assert_eq!(r.imu1.map(|s| s.t_s), Some(0.7), "the newest wins, stamped");
        assert_eq!(
            r.dgps.iter().map(|g| g.arrival_time_s).collect::<Vec<_>>(),
            [0.5, 0.0]
        );
        let mut streams = Vec::new();
        r.for_each(|x| streams.push(x.stream()));
        assert_eq!(
            streams,
            [SensorStream::Dgps, SensorStream::Dgps, SensorStream::Imu1]
        );
        let latest = r.latest_copy();
        assert!(latest.dgps.is_empty() && latest.dgps.capacity() == 0);
        assert_eq!(latest.imu1, r.imu1);
        let mut copy = Readings::default();
        copy.copy_from(&r);
        assert_eq!(copy, r);
        copy.drop_stream(SensorStream::Dgps);
        assert!(copy.dgps.is_empty() && copy.imu1.is_some());
        let s = SurrogateSample {
            sender_time_s: 3.0,
            load_n: 1.0,
            arrival_angle_rad: 0.5,
        };
        assert_eq!(
            Reading::Surrogate(s).stamped(9.0),
            Reading::Surrogate(s),
            "the sender's clock is kept"
        );
    }

    #[test]
    fn the_stream_table_names_keys_topics_and_kinds() {
        use SensorStream::*;
        let known = [
            (Surrogate, "surrogate"),
            (Mocap, "mocap"),
            (Dgps, "dgps"),
            (Imu1, "imu1"),
            (Imu2, "imu2"),
        ];
        for (i, (s, key)) in known.into_iter().enumerate() {
            assert_eq!((SensorStream::ALL[i], s.key()), (s, key));
            assert_eq!(s.keeps_every(), s == Dgps);
        }
        for s in SensorStream::ALL {
            assert_eq!(SensorStream::from_key(s.key()), Some(s));
            assert_eq!(s.topic(), format!("/rig/{}", s.key()));
            assert!(s.layout().starts_with("u64 tick; "), "{s:?}");
        }
        assert_eq!(SensorStream::from_key("can"), None);
    }

    #[test]
    fn the_default_actuation_is_at_rest() {
        let a = Actuation::default();
        assert_eq!(a.spool, SpoolCommand::Voltage { volts: 0.0 });
        assert_eq!(a.slider_setpoints_m, [0.0; 3]);
    }
}
