//! Turning one tick's readings into the controller's feedback and the filter's inputs.
//!
//! - **Tension** `tension_n = load_n / sin β` from the surrogate's load cell (vertical component
//!   through the fulcrum) and potentiometer; no value when β < 2° (the division is meaningless).
//! - **MoCap** (`mocap`): Δ = UAV − reel exit from the tick's latest frame: `mocap_dz_m`,
//!   `mocap_dr_m` (horizontal norm). Δż by differencing consecutive frames over their capture
//!   times, then a first-order low pass with time constant [`MOCAP_RATE_TAU_S`] (0.05 s: at
//!   120 Hz and 0.2 mm noise the raw difference is ~3 cm/s noisy; the low pass brings it to
//!   ~0.5 cm/s for ~50 ms of lag, well inside the controller's 0.1/0.3 m/s thresholds).
//! - **De-rated MoCap** (`mocap-derated-kf`, and alongside in `mocap` mode for the report): the
//!   latest frame once every `1/derated_mocap_rate_hz` (4 Hz) is the filter's Δz sample
//!   (`dgps_dz_m`) and the latest Δr. Scheduled on integer ticks: the instants `j / rate` are
//!   due at the first tick whose end reaches them ([`super::ticks::reaching_tick`]); the first
//!   tick with a frame at or after a due tick takes the sample and passes every instant up to its
//!   end (a gap in the frames does not make a burst of samples afterwards).
//! - **dGPS** (`dgps-kf`): UAV − mast antenna (NED; world = (N, −E, −D)) plus mast − reel exit
//!   from the commanded (IK) geometry gives Δ (`dgps_raw_dz_m`); the gate decides
//!   (`dgps_gate`); accepted samples are the filter's Δz and the latest Δr; dropped ones are
//!   counted and returned as `dgps_drop` events (into the tick's [`TickEvents`]). Messages flagged invalid by the receiver are
//!   dropped as `invalid` without reaching the gate. In the MoCap modes dGPS messages are still
//!   gated and logged but not used.
//! - **Accelerometers**: each IMU's specific force f (platform frame) turned into a measurement
//!   of Δz̈: the UAV surrogate does not move, so Δz̈ = −z̈_reel, and z̈_reel = f_world,z − g,
//!   hence `acc = −(ẑ_world·f − g)` where ẑ_world in platform coordinates comes from the
//!   commanded attitude (a level platform gives the issue's `acc = −(f_z − g)`; using the
//!   attitude removes the g·(1 − cos tilt) error at 20° of tilt, 0.6 m/s²). Between samples the
//!   last value is held.
//! - **Relative-position age** (watchdog): since the last MoCap frame (`mocap`), the last
//!   de-rated sample (`mocap-derated-kf`) or the last accepted dGPS sample (`dgps-kf`).

use super::logger::{EventDetail, EventKind};
use super::seams::{AltitudeState, DgpsGateCheck, IkGeometry};
use super::spec::FeedbackKind;
use super::tick::{TickEvents, TickTime};
use super::ticks::reaching_tick;
use crate::frame::{Platform, RelativePosition, Vector};
use crate::msg::{ControlInput, GateDecision, Readings};

/// Time constant of the MoCap Δż low pass (s).
pub const MOCAP_RATE_TAU_S: f64 = 0.05;
/// Below this arrival angle the tension is not derived from the load (rad).
pub const MIN_ANGLE_FOR_TENSION_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// How the processor is set up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackSetup {
    /// The controller's feedback.
    pub kind: FeedbackKind,
    /// MoCap de-rated to this rate (Hz).
    pub derated_rate_hz: f64,
    /// The tick rate (Hz): the de-rating is scheduled on its ticks.
    pub tick_rate_hz: f64,
    /// Gravity (m/s²).
    pub gravity_mps2: f64,
}

/// One tick's processed feedback (the logged columns and what the supervisor sees).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickFeedback {
    /// The tension derived this tick (N), for the log and the supervisor.
    pub tension_sample_n: Option<f64>,
    /// Same as `tension_sample_n` (what the supervisor checks).
    pub tension_n: Option<f64>,
    /// MoCap Δ this tick.
    pub mocap: Option<RelativePosition>,
    /// dGPS Δz this tick, after the mast correction (m).
    pub dgps_raw_dz_m: Option<f64>,
    /// The gate's decision on it.
    pub dgps_gate: Option<GateDecision>,
    /// The Δz sample fed to the filter this tick (m).
    pub filter_sample_dz_m: Option<f64>,
    /// Accelerometer 1's Δz̈ measurement (held) (m/s²).
    pub acc1_mps2: Option<f64>,
    /// Accelerometer 2's Δz̈ measurement (held) (m/s²).
    pub acc2_mps2: Option<f64>,
    /// Age of the relative position the controller uses (s).
    pub relative_position_age_s: f64,
}

/// The feedback state carried from tick to tick.
#[derive(Debug, Clone)]
pub struct FeedbackProcessor {
    setup: FeedbackSetup,
    derate: DerateSchedule,
    last_mocap: Option<(f64, f64, f64)>,
    mocap_dz_dot_mps: f64,
    mocap_rate_ready: bool,
    latest_dr_m: Option<f64>,
    last_relative_time_s: Option<f64>,
    acc1: Option<f64>,
    acc2: Option<f64>,
    dgps_dropped: u64,
}

/// The de-rated MoCap instants `j / rate_hz` (j = 0, 1, …) as due ticks at `tick_rate_hz`.
#[derive(Debug, Clone, PartialEq)]
struct DerateSchedule {
    rate_hz: f64,
    tick_rate_hz: f64,
    /// The next instant's index `j`.
    next: u64,
    /// The tick at which instant `next` is due.
    due_tick: u64,
}

impl DerateSchedule {
    fn new(rate_hz: f64, tick_rate_hz: f64) -> Self {
        DerateSchedule {
            rate_hz,
            tick_rate_hz,
            next: 0,
            due_tick: reaching_tick(0, 0.0, tick_rate_hz),
        }
    }

    /// Whether a sample is due at `tick`.
    fn is_due(&self, tick: u64) -> bool {
        tick >= self.due_tick
    }

    /// Passes every instant due at or before `tick`.
    fn pass(&mut self, tick: u64) {
        while self.due_tick <= tick {
            self.next += 1;
            let at_s = self.next as f64 / self.rate_hz;
            self.due_tick = reaching_tick(self.due_tick, at_s, self.tick_rate_hz);
        }
    }
}

impl FeedbackProcessor {
    /// A processor for this setup.
    pub fn new(setup: &FeedbackSetup) -> Self {
        FeedbackProcessor {
            setup: *setup,
            derate: DerateSchedule::new(setup.derated_rate_hz, setup.tick_rate_hz),
            last_mocap: None,
            mocap_dz_dot_mps: 0.0,
            mocap_rate_ready: false,
            latest_dr_m: None,
            last_relative_time_s: None,
            acc1: None,
            acc2: None,
            dgps_dropped: 0,
        }
    }

    /// dGPS messages dropped so far.
    pub fn dgps_dropped(&self) -> u64 {
        self.dgps_dropped
    }

    /// Processes one tick's readings (read at the tick's end, `at.end_s`); the `dgps_drop`
    /// events go into `events`.
    pub fn process(
        &mut self,
        at: &TickTime,
        r: &Readings,
        geometry: &IkGeometry,
        gate: &mut dyn DgpsGateCheck,
        events: &mut TickEvents,
    ) -> TickFeedback {
        let t_s = at.end_s;
        let mut fb = TickFeedback::default();
        if let Some(s) = r.surrogate
            && s.arrival_angle_rad > MIN_ANGLE_FOR_TENSION_RAD
            && s.load_n.is_finite()
        {
            fb.tension_sample_n = Some(s.load_n / s.arrival_angle_rad.sin());
        }
        fb.tension_n = fb.tension_sample_n;
        self.mocap(at.index, r, &mut fb);
        self.dgps(r, geometry, gate, events, &mut fb);
        let z = geometry.world_z_in_platform;
        let g = self.setup.gravity_mps2;
        let vertical = |f: Vector<Platform>| -(z.dot(f) - g);
        if let Some(s) = r.imu1 {
            self.acc1 = Some(vertical(s.specific_force_mps2));
        }
        if let Some(s) = r.imu2 {
            self.acc2 = Some(vertical(s.specific_force_mps2));
        }
        fb.acc1_mps2 = self.acc1;
        fb.acc2_mps2 = self.acc2;
        fb.relative_position_age_s = t_s - self.last_relative_time_s.unwrap_or(0.0);
        fb
    }

    fn mocap(&mut self, tick: u64, r: &Readings, fb: &mut TickFeedback) {
        let Some(m) = r.mocap else { return };
        let d = m.relative_position();
        let (dz, dr) = (d.dz_m, d.dr_m);
        fb.mocap = Some(d);
        if let Some((t0, dz0, _)) = self.last_mocap {
            let h = m.capture_time_s - t0;
            if h > 0.0 {
                let raw = (dz - dz0) / h;
                if self.mocap_rate_ready {
                    self.mocap_dz_dot_mps +=
                        h / (MOCAP_RATE_TAU_S + h) * (raw - self.mocap_dz_dot_mps);
                } else {
                    self.mocap_dz_dot_mps = raw;
                    self.mocap_rate_ready = true;
                }
            }
        }
        self.last_mocap = Some((m.capture_time_s, dz, dr));
        let derate = self.derate.is_due(tick);
        match self.setup.kind {
            FeedbackKind::Mocap => {
                self.latest_dr_m = Some(dr);
                self.last_relative_time_s = Some(m.capture_time_s);
            }
            FeedbackKind::MocapDeratedKf if derate => {
                self.latest_dr_m = Some(dr);
                self.last_relative_time_s = Some(m.capture_time_s);
            }
            _ => {}
        }
        if derate && self.setup.kind != FeedbackKind::DgpsKf {
            fb.filter_sample_dz_m = Some(dz);
            self.derate.pass(tick);
        }
    }

    fn dgps(
        &mut self,
        r: &Readings,
        geometry: &IkGeometry,
        gate: &mut dyn DgpsGateCheck,
        events: &mut TickEvents,
        fb: &mut TickFeedback,
    ) {
        let c = geometry.mast_minus_reel_exit_m;
        for s in &r.dgps {
            let d = RelativePosition::from_world(s.rel_ned_m.to_world() + c);
            let (dz, dr) = (d.dz_m, d.dr_m);
            let label = if s.valid && dz.is_finite() && dr.is_finite() {
                gate.check(s.arrival_time_s, s.itow_ms, dz)
            } else {
                GateDecision::Invalid
            };
            fb.dgps_raw_dz_m = Some(dz).filter(|v| v.is_finite());
            fb.dgps_gate = Some(label);
            if label == GateDecision::Accepted {
                if self.setup.kind == FeedbackKind::DgpsKf {
                    fb.filter_sample_dz_m = Some(dz);
                    self.latest_dr_m = Some(dr);
                    self.last_relative_time_s = Some(s.arrival_time_s);
                }
            } else {
                self.dgps_dropped += 1;
                events.push(
                    s.arrival_time_s,
                    EventKind::DgpsDrop,
                    EventDetail::DgpsDrop {
                        decision: label,
                        itow_ms: s.itow_ms,
                        dz_m: if dz.is_finite() { dz } else { 0.0 },
                    },
                );
            }
        }
    }

    /// The controller's inputs: MoCap (full rate) or the filter's state with the latest Δr.
    /// `None` until the feedback has its first relative position.
    pub fn control_inputs(
        &self,
        _fb: &TickFeedback,
        est: Option<&AltitudeState>,
        r: &Readings,
    ) -> Option<ControlInput> {
        let dr_m = self.latest_dr_m?;
        let (dz_m, dz_dot_mps) = match self.setup.kind {
            FeedbackKind::Mocap => {
                let (_, dz, _) = self.last_mocap?;
                (dz, self.mocap_dz_dot_mps)
            }
            _ => {
                let e = est?;
                (e.dz_m, e.dz_dot_mps)
            }
        };
        Some(ControlInput {
            dz_m,
            dz_dot_mps,
            dr_m,
            length_m: r.reel.length_m,
            spool_speed_mps: r.reel.spool_speed_mps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::World;
    use crate::msg::{MocapSample, SurrogateSample};

    struct AcceptAll;
    impl DgpsGateCheck for AcceptAll {
        fn check(&mut self, _: f64, _: u32, _: f64) -> GateDecision {
            GateDecision::Accepted
        }
    }

    fn processor(kind: FeedbackKind, derated_rate_hz: f64, tick_rate_hz: f64) -> FeedbackProcessor {
        FeedbackProcessor::new(&FeedbackSetup {
            kind,
            derated_rate_hz,
            tick_rate_hz,
            gravity_mps2: 9.81,
        })
    }

    /// A frame at the end of tick `k` with Δz = `k` mm, Δr = 2 m.
    fn frame(k: u64, rate_hz: f64) -> Readings {
        let t = (k + 1) as f64 / rate_hz;
        Readings {
            mocap: Some(MocapSample {
                capture_time_s: t,
                arrival_time_s: t,
                uav_m: Vector::<World>::new([2.0, 0.0, k as f64 * 1e-3]),
                reel_exit_m: Vector::new([0.0, 0.0, 0.0]),
            }),
            ..Readings::default()
        }
    }

    /// The ticks in `0..ticks` whose feedback carries a de-rated sample (a frame every tick
    /// except in `gap`).
    fn sample_ticks(
        kind: FeedbackKind,
        derated_hz: f64,
        tick_hz: f64,
        ticks: u64,
        gap: std::ops::Range<u64>,
    ) -> Vec<u64> {
        let mut p = processor(kind, derated_hz, tick_hz);
        let mut events = TickEvents::with_capacity(4);
        let g = IkGeometry::default();
        (0..ticks)
            .filter(|&k| {
                let r = if gap.contains(&k) {
                    Readings::default()
                } else {
                    frame(k, tick_hz)
                };
                let at = TickTime::of(k, tick_hz);
                let fb = p.process(&at, &r, &g, &mut AcceptAll, &mut events);
                fb.filter_sample_dz_m.is_some()
            })
            .collect()
    }

    #[test]
    fn the_standard_derating_samples_every_25th_tick_from_tick_0() {
        let ticks = sample_ticks(FeedbackKind::MocapDeratedKf, 4.0, 100.0, 200, 0..0);
        assert_eq!(ticks, [0, 24, 49, 74, 99, 124, 149, 174, 199]);
        // `mocap` mode: the same de-rated samples for the report's filter.
        let ticks = sample_ticks(FeedbackKind::Mocap, 4.0, 100.0, 200, 0..0);
        assert_eq!(ticks, [0, 24, 49, 74, 99, 124, 149, 174, 199]);
        assert!(sample_ticks(FeedbackKind::DgpsKf, 4.0, 100.0, 200, 0..0).is_empty());
    }

    #[test]
    fn a_rate_that_does_not_divide_the_tick_rate_keeps_its_average_rate() {
        // 3 Hz at 100 Hz: instant j/3 s is due at the first tick whose end reaches it.
        let ticks = sample_ticks(FeedbackKind::MocapDeratedKf, 3.0, 100.0, 24_000, 0..0);
        assert_eq!(&ticks[..5], [0, 33, 66, 99, 133]);
        for (j, &k) in ticks.iter().enumerate().skip(1) {
            let instant = j as f64 / 3.0;
            assert!(
                (k + 1) as f64 / 100.0 + 1e-9 >= instant,
                "tick {k} reaches {instant}"
            );
            assert!(
                (k as f64) / 100.0 < instant - 1e-9,
                "tick {k} is the first to reach it"
            );
        }
        // 240 s: 720 periods and the sample at 0 s, no drift (a rounded divider of 33 ticks
        // would give 728).
        assert_eq!(ticks.len(), 721);
        assert_eq!(ticks.last(), Some(&23_999));
        // 4 Hz at 30 Hz: 7 or 8 ticks apart, 7.5 on average.
        let ticks = sample_ticks(FeedbackKind::MocapDeratedKf, 4.0, 30.0, 31, 0..0);
        assert_eq!(ticks, [0, 7, 14, 22, 29]);
    }

    #[test]
    fn a_gap_in_the_frames_gives_one_sample_after_it_not_a_burst() {
        let ticks = sample_ticks(FeedbackKind::MocapDeratedKf, 4.0, 100.0, 160, 20..110);
        // 24, 49, 74 and 99 fall in the gap: one sample at the first frame (110), then on time.
        assert_eq!(ticks, [0, 110, 124, 149]);
    }

    #[test]
    fn the_tension_needs_an_arrival_angle_and_the_age_counts_from_the_last_frame() {
        let mut p = processor(FeedbackKind::Mocap, 4.0, 100.0);
        let mut events = TickEvents::with_capacity(4);
        let g = IkGeometry::default();
        let mut r = frame(0, 100.0);
        r.surrogate = Some(SurrogateSample {
            sender_time_s: 0.0,
            load_n: 1.0,
            arrival_angle_rad: 30f64.to_radians(),
        });
        let fb = p.process(&TickTime::of(0, 100.0), &r, &g, &mut AcceptAll, &mut events);
        assert!((fb.tension_n.unwrap() - 2.0).abs() < 1e-12, "1 N / sin 30°");
        assert_eq!(fb.relative_position_age_s, 0.0);
        r.mocap = None;
        r.surrogate.as_mut().unwrap().arrival_angle_rad = 1f64.to_radians();
        let fb = p.process(&TickTime::of(9, 100.0), &r, &g, &mut AcceptAll, &mut events);
        assert_eq!(fb.tension_n, None, "below 2°");
        assert!((fb.relative_position_age_s - 0.09).abs() < 1e-12);
        assert!(events.as_slice().is_empty());
    }
}
