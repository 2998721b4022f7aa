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
//!   (`dgps_dz_m`) and the latest Δr.
//! - **dGPS** (`dgps-kf`): UAV − mast antenna (NED; world = (N, −E, −D)) plus mast − reel exit
//!   from the commanded (IK) geometry gives Δ (`dgps_raw_dz_m`); the gate decides
//!   (`dgps_gate`); accepted samples are the filter's Δz and the latest Δr; dropped ones are
//!   counted and logged as `dgps_drop` events. Messages flagged invalid by the receiver are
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

use super::logger::{EventDetail, EventKind, Logger};
use super::seams::{AltitudeState, DgpsGateCheck, IkGeometry};
use super::spec::FeedbackKind;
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
    derate_period_s: f64,
    next_derate_t_s: f64,
    last_mocap: Option<(f64, f64, f64)>,
    mocap_dz_dot_mps: f64,
    mocap_rate_ready: bool,
    latest_dr_m: Option<f64>,
    last_relative_time_s: Option<f64>,
    acc1: Option<f64>,
    acc2: Option<f64>,
    /// Whether the Kalman filter has been started (at its first Δz sample).
    pub filter_started: bool,
    /// dGPS messages dropped so far.
    pub dgps_dropped: u64,
}

impl FeedbackProcessor {
    /// A processor for this setup.
    pub fn new(setup: &FeedbackSetup) -> Self {
        FeedbackProcessor {
            setup: *setup,
            derate_period_s: 1.0 / setup.derated_rate_hz,
            next_derate_t_s: 0.0,
            last_mocap: None,
            mocap_dz_dot_mps: 0.0,
            mocap_rate_ready: false,
            latest_dr_m: None,
            last_relative_time_s: None,
            acc1: None,
            acc2: None,
            filter_started: false,
            dgps_dropped: 0,
        }
    }

    /// Processes one tick's readings (at the tick's end time `t_s`).
    pub fn process(
        &mut self,
        t_s: f64,
        r: &Readings,
        geometry: &IkGeometry,
        gate: &mut dyn DgpsGateCheck,
        logger: &mut Logger,
    ) -> TickFeedback {
        let mut fb = TickFeedback::default();
        if let Some(s) = r.surrogate
            && s.arrival_angle_rad > MIN_ANGLE_FOR_TENSION_RAD
            && s.load_n.is_finite()
        {
            fb.tension_sample_n = Some(s.load_n / s.arrival_angle_rad.sin());
        }
        fb.tension_n = fb.tension_sample_n;
        self.mocap(t_s, r, &mut fb);
        self.dgps(r, geometry, gate, logger, &mut fb);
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

    fn mocap(&mut self, t_s: f64, r: &Readings, fb: &mut TickFeedback) {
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
        let derate = t_s + 1e-9 >= self.next_derate_t_s;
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
            while self.next_derate_t_s <= t_s + 1e-9 {
                self.next_derate_t_s += self.derate_period_s;
            }
        }
    }

    fn dgps(
        &mut self,
        r: &Readings,
        geometry: &IkGeometry,
        gate: &mut dyn DgpsGateCheck,
        logger: &mut Logger,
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
                logger.event(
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
