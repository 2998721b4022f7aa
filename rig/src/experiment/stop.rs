//! The stop sequencer (a controlled stop, DESIGN.md "Safety"): from the pose and velocity the
//! platform had when the stop began, a linear deceleration ([`STOP_DECEL_S`] at most, inside the
//! range the profile spans), then a cosine ramp to neutral; the reel either stays with the run's
//! controller while the platform ramps (the relative position is valid) or holds its length
//! ([`StopReel`], [`stop_reel`], [`reel_in_stop`], [`hold_length`]). Also the pose helpers the
//! pose sequencer shares ([`cosine`], [`blend`], [`profile_pose`]).

use super::logger::{EventDetail, EventKind};
use super::seams::{PlatformTarget, Readings, SpoolCommand};
use super::supervisor::{StopReason, StopReel};
use super::tick::TickEvents;
use crate::profile::Profile;

/// The longest deceleration at the start of a stop (s): the platform's commanded velocity goes
/// linearly from the profile's to zero over this time before the cosine ramp to neutral, so that
/// the stop does not step the platform's velocity (at most 2 m/s / 0.5 s = 4 m/s², inside the
/// sliders' 5 m/s²). Shorter where the deceleration would leave the range the profile spans.
pub const STOP_DECEL_S: f64 = 0.5;
/// Reel hold in a controlled stop: proportional gain (V per m of length error).
pub const HOLD_KP_V_PER_M: f64 = 60.0;
/// Reel hold: damping (V per m/s of line speed).
pub const HOLD_KD_V_PER_MPS: f64 = 4.0;
/// Reel hold: voltage saturation (V).
pub const HOLD_MAX_V: f64 = 12.0;

pub(crate) struct StopState {
    pub(crate) reason: StopReason,
    pub(crate) start_t_s: f64,
    pub(crate) from: PlatformTarget,
    /// The commanded velocity at the stop (per axis, per s).
    pub(crate) velocity: PlatformTarget,
    /// The deceleration before the ramp (s).
    pub(crate) decel_s: f64,
    /// The cosine ramp to neutral after the deceleration (s).
    pub(crate) ramp_s: f64,
    pub(crate) reel: StopReel,
}

impl StopState {
    /// The commanded pose `tau_s` after the stop began: the deceleration from the stop's pose
    /// and velocity, then the cosine ramp to neutral.
    pub(crate) fn pose_at(&self, tau_s: f64) -> PlatformTarget {
        let td = self.decel_s;
        let axis = |x: f64, v: f64, tau: f64| x + v * tau - v * tau * tau / (2.0 * td);
        let at = |tau: f64| PlatformTarget {
            heave_m: axis(self.from.heave_m, self.velocity.heave_m, tau),
            pitch_rad: axis(self.from.pitch_rad, self.velocity.pitch_rad, tau),
            roll_rad: axis(self.from.roll_rad, self.velocity.roll_rad, tau),
        };
        if td > 0.0 && tau_s < td {
            return at(tau_s);
        }
        let start = if td > 0.0 { at(td) } else { self.from };
        let u = if self.ramp_s > 0.0 {
            cosine((tau_s - td) / self.ramp_s)
        } else {
            1.0
        };
        blend(&start, &PlatformTarget::default(), u)
    }

    /// The whole motion to neutral (s).
    pub(crate) fn motion_s(&self) -> f64 {
        self.decel_s + self.ramp_s
    }

    /// The reel holds `length_m` from now on (no-op when it holds already).
    pub(crate) fn hold(&mut self, length_m: f64) {
        if self.reel == StopReel::Controller {
            self.reel = StopReel::Hold { length_m };
        }
    }
}

/// The platform's commanded motion when a stop begins.
#[derive(Clone, Copy)]
pub(crate) struct StopMotion<'a> {
    pub(crate) pose: PlatformTarget,
    pub(crate) velocity: PlatformTarget,
    pub(crate) range: &'a PoseRange,
}

/// The range each axis of the profile spans, neutral included.
pub(crate) struct PoseRange {
    pub(crate) min: PlatformTarget,
    pub(crate) max: PlatformTarget,
}

impl PoseRange {
    pub(crate) fn of(profile: &Profile) -> Self {
        let mut r = PoseRange {
            min: PlatformTarget::default(),
            max: PlatformTarget::default(),
        };
        for s in &profile.samples {
            r.min.heave_m = r.min.heave_m.min(s.heave_m);
            r.max.heave_m = r.max.heave_m.max(s.heave_m);
            r.min.pitch_rad = r.min.pitch_rad.min(s.pitch_rad);
            r.max.pitch_rad = r.max.pitch_rad.max(s.pitch_rad);
            r.min.roll_rad = r.min.roll_rad.min(s.roll_rad);
            r.max.roll_rad = r.max.roll_rad.max(s.roll_rad);
        }
        r
    }

    /// The deceleration time (≤ [`STOP_DECEL_S`]) that keeps every axis inside the range: an
    /// axis at x moving at v travels v·t/2 while decelerating over t.
    pub(crate) fn decel_s(&self, pose: &PlatformTarget, v: &PlatformTarget) -> f64 {
        let limit = |x: f64, v: f64, lo: f64, hi: f64| {
            let room = if v > 0.0 { hi - x } else { x - lo };
            if v.abs() < 1e-12 {
                STOP_DECEL_S
            } else {
                (2.0 * room.max(0.0) / v.abs()).min(STOP_DECEL_S)
            }
        };
        let (lo, hi) = (&self.min, &self.max);
        limit(pose.heave_m, v.heave_m, lo.heave_m, hi.heave_m)
            .min(limit(
                pose.pitch_rad,
                v.pitch_rad,
                lo.pitch_rad,
                hi.pitch_rad,
            ))
            .min(limit(pose.roll_rad, v.roll_rad, lo.roll_rad, hi.roll_rad))
    }
}

/// The stop for `reason` beginning at `t_s` from `motion`, the reel at `length_m`, with a cosine
/// ramp of `stop_ramp_s` (`[safety]`) after the deceleration; its events (the reason's, then
/// which way the reel goes) into `events`.
pub(crate) fn begin_stop(
    events: &mut TickEvents,
    t_s: f64,
    reason: StopReason,
    motion: &StopMotion<'_>,
    length_m: f64,
    stop_ramp_s: f64,
) -> StopState {
    let pose = &motion.pose;
    let kind = match &reason {
        StopReason::Completed => None,
        StopReason::Interrupted => Some(EventKind::Signal),
        StopReason::StaleRelativePosition { .. } => Some(EventKind::Watchdog),
        // Limits that stop the run are faults (a `limit` event is a limit that acts without
        // stopping, e.g. the tension pay-out).
        _ => Some(EventKind::Fault),
    };
    if let Some(kind) = kind {
        let detail = match kind {
            EventKind::Signal => EventDetail::Signal,
            _ => EventDetail::Stop(reason.clone()),
        };
        events.push(t_s, kind, detail);
    }
    let at_neutral =
        pose.heave_m.abs() < 0.005 && pose.pitch_rad.abs() < 0.002 && pose.roll_rad.abs() < 0.002;
    let v = &motion.velocity;
    let moving = v.heave_m.abs() > 0.01 || v.pitch_rad.abs() > 0.01 || v.roll_rad.abs() > 0.01;
    let decel_s = if moving {
        motion.range.decel_s(pose, v)
    } else {
        0.0
    };
    let (decel_s, ramp_s) = if at_neutral && !moving {
        (0.0, 0.0)
    } else {
        (decel_s, stop_ramp_s)
    };
    let reel = stop_reel(&reason, decel_s + ramp_s, length_m);
    let text = match reel {
        StopReel::Controller => {
            "stop: the controller keeps the reel while the platform ramps to neutral".to_owned()
        }
        StopReel::Hold { length_m } => format!("stop: the reel holds its length {length_m:.3} m"),
    };
    events.push(t_s, EventKind::Info, EventDetail::Text(text));
    StopState {
        reason,
        start_t_s: t_s,
        from: *pose,
        velocity: *v,
        decel_s,
        ramp_s,
        reel,
    }
}

/// What the reel does from the first tick of a stop for `reason` with a ramp to neutral of
/// `ramp_s` (0 when the platform is at neutral and at rest already), the reel at `length_m`: the run's
/// controller while the platform ramps and the relative position is valid, else the hold.
pub fn stop_reel(reason: &StopReason, ramp_s: f64, length_m: f64) -> StopReel {
    if reason.relative_position_valid() && ramp_s > 0.0 {
        StopReel::Controller
    } else {
        StopReel::Hold { length_m }
    }
}

/// Switches a stop whose controller keeps the reel to the hold when the relative position is
/// lost during it: the supervisor's [`SafetyVerdict::position_lost`](super::supervisor::SafetyVerdict)
/// this tick (watchdog, drive fault; reported even beside a more severe limit) or no feedback for
/// a controller that `uses_relative_position`. The switch is an event in `events`.
pub(crate) fn reel_in_stop(
    s: &mut StopState,
    verdict: &super::supervisor::SafetyVerdict,
    have_feedback: bool,
    uses_relative_position: bool,
    readings: &Readings,
    events: &mut TickEvents,
    t_s: f64,
) {
    if s.reel != StopReel::Controller {
        return;
    }
    let lost = verdict.position_lost.as_ref();
    if lost.is_none() && (have_feedback || !uses_relative_position) {
        return;
    }
    let length_m = readings.reel.length_m;
    s.hold(length_m);
    let why = lost.map_or_else(|| "no relative position".to_owned(), ToString::to_string);
    events.push(
        t_s,
        EventKind::Info,
        EventDetail::Text(format!(
            "stop: {why}; the reel holds its length {length_m:.3} m"
        )),
    );
}

/// The reel holds its length: PD on the encoder length → voltage.
pub(crate) fn hold_length(hold_m: f64, r: &Readings) -> SpoolCommand {
    let v =
        HOLD_KP_V_PER_M * (hold_m - r.reel.length_m) - HOLD_KD_V_PER_MPS * r.reel.spool_speed_mps;
    SpoolCommand::Voltage {
        volts: v.clamp(-HOLD_MAX_V, HOLD_MAX_V),
    }
}

/// 0 → 1 with zero slope at both ends, for u in [0, 1].
pub(crate) fn cosine(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    0.5 * (1.0 - (std::f64::consts::PI * u).cos())
}

pub(crate) fn blend(a: &PlatformTarget, b: &PlatformTarget, w: f64) -> PlatformTarget {
    PlatformTarget {
        heave_m: a.heave_m + w * (b.heave_m - a.heave_m),
        pitch_rad: a.pitch_rad + w * (b.pitch_rad - a.pitch_rad),
        roll_rad: a.roll_rad + w * (b.roll_rad - a.roll_rad),
    }
}

pub(crate) fn profile_pose(profile: &Profile, t_s: f64) -> PlatformTarget {
    profile
        .at(t_s)
        .map_or(PlatformTarget::default(), |s| PlatformTarget {
            heave_m: s.heave_m,
            pitch_rad: s.pitch_rad,
            roll_rad: s.roll_rad,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(heave_m: f64) -> PlatformTarget {
        PlatformTarget {
            heave_m,
            ..PlatformTarget::default()
        }
    }

    #[test]
    fn the_hold_is_a_saturated_pd_on_length() {
        let mut r = Readings::default();
        r.reel.length_m = 5.0;
        r.reel.spool_speed_mps = 0.1;
        // 60 V/m × 0.05 m − 4 V/(m/s) × 0.1 m/s = 2.6 V.
        let SpoolCommand::Voltage { volts } = hold_length(5.05, &r) else {
            panic!("the hold commands a voltage");
        };
        assert!((volts - 2.6).abs() < 1e-12, "{volts}");
        assert_eq!(
            hold_length(9.0, &r),
            SpoolCommand::Voltage { volts: HOLD_MAX_V }
        );
        assert_eq!(
            hold_length(1.0, &r),
            SpoolCommand::Voltage { volts: -HOLD_MAX_V }
        );
    }

    #[test]
    fn a_stop_decelerates_then_ramps_to_neutral() {
        let s = StopState {
            reason: StopReason::Completed,
            start_t_s: 10.0,
            from: pose(0.5),
            velocity: pose(0.4),
            decel_s: 0.5,
            ramp_s: 4.0,
            reel: StopReel::Controller,
        };
        assert_eq!(s.motion_s(), 4.5);
        // x + v·τ − v·τ²/(2·td): 0.5 + 0.4·0.5 − 0.4·0.25/1 = 0.6 at the end of the deceleration.
        assert!((s.pose_at(0.5).heave_m - 0.6).abs() < 1e-12);
        assert!((s.pose_at(0.25).heave_m - (0.5 + 0.1 - 0.025)).abs() < 1e-12);
        // Half way through the cosine ramp: half way to neutral.
        assert!((s.pose_at(2.5).heave_m - 0.3).abs() < 1e-12);
        assert_eq!(s.pose_at(4.5).heave_m, 0.0);
        assert_eq!(s.pose_at(9.0).heave_m, 0.0);
    }

    #[test]
    fn the_hold_takes_over_once() {
        let mut s = StopState {
            reason: StopReason::Completed,
            start_t_s: 0.0,
            from: pose(0.0),
            velocity: pose(0.0),
            decel_s: 0.0,
            ramp_s: 0.0,
            reel: StopReel::Controller,
        };
        s.hold(4.2);
        s.hold(3.0);
        assert_eq!(s.reel, StopReel::Hold { length_m: 4.2 });
    }

    #[test]
    fn the_deceleration_stays_inside_the_profile_range() {
        let range = PoseRange {
            min: pose(-1.0),
            max: pose(1.0),
        };
        // 0.1 m of room at 1 m/s: 2 · 0.1 / 1 = 0.2 s.
        let t = range.decel_s(&pose(0.9), &pose(1.0));
        assert!((t - 0.2).abs() < 1e-12, "{t}");
        assert_eq!(range.decel_s(&pose(0.0), &pose(0.1)), STOP_DECEL_S);
        assert_eq!(range.decel_s(&pose(0.0), &pose(0.0)), STOP_DECEL_S);
    }

    #[test]
    fn the_cosine_ramp_has_flat_ends() {
        assert_eq!(cosine(-1.0), 0.0);
        assert_eq!(cosine(0.0), 0.0);
        assert!((cosine(0.5) - 0.5).abs() < 1e-15);
        assert_eq!(cosine(1.0), 1.0);
        assert_eq!(cosine(2.0), 1.0);
        let b = blend(&pose(0.0), &pose(2.0), 0.25);
        assert_eq!(b.heave_m, 0.5);
    }
}
