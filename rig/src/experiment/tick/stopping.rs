//! Stop sequencer stage: when a run stops, the stop's state, its ticks and the run's [`Mode`].
//!
//! Input: the tick, whether a signal arrived, the supervisor's [`SafetyVerdict`], the pose
//! sequencer's motion ([`StopMotion`]: pose, velocity per s, the profile's range), the reel's
//! length (m) and readings. Output: the stop (read by the pose sequencer for the motion to
//! neutral), whether the controller is in charge of the reel, the hold's spool command, the mode
//! of the tick's row, and whether the run ends after this tick; events (the stop's reason, the
//! reel's way, mode changes) into the tick's [`TickEvents`].
//!
//! A stop begins at most once: for an unreachable pose (at the IK, before anything else), then
//! in order of precedence a signal, the supervisor's stop reason, the end of the run. The mode
//! goes `run` → `stopping` (from the row after the stop's first tick) → `stopped` at the end of
//! the tick at which the platform is at rest (the reel holds from then on); the run ends at the
//! end of the tick whose end reaches `stopped_hold_s` more. All of these are tick indices
//! computed once ([`crate::experiment::ticks`]). The motion and the reel's rules are
//! [`crate::experiment::stop`]'s.

use super::{TickEvents, TickTime};
use crate::experiment::logger::{EventDetail, EventKind};
use crate::experiment::runner::LoopPlan;
use crate::experiment::sample::Mode;
use crate::experiment::seams::{PlatformTarget, Readings, SpoolCommand};
use crate::experiment::stop::{StopMotion, StopState, begin_stop, hold_length, reel_in_stop};
use crate::experiment::supervisor::{SafetyVerdict, StopReason, StopReel};
use crate::experiment::ticks::ending_tick;
use crate::psr::PsrError;

/// The stop sequencer's state.
pub struct StopSequencer {
    stop: Option<StopState>,
    /// The stop's at-rest tick and its last tick, once it began.
    ticks: Option<(u64, u64)>,
    mode: Mode,
    run_end_tick: u64,
    tick_rate_hz: f64,
    stop_ramp_s: f64,
    stopped_hold_s: f64,
    uses_relative_position: bool,
}

impl StopSequencer {
    /// The sequencer of `plan` (the run ends with the tick that reaches `ramp_in_s + profile_s`).
    pub fn new(plan: &LoopPlan<'_>) -> Self {
        let rate = plan.rates.tick_rate_hz;
        StopSequencer {
            stop: None,
            ticks: None,
            mode: Mode::Run,
            run_end_tick: ending_tick(0, 0.0, plan.ramp_in_s + plan.profile_s, rate),
            tick_rate_hz: rate,
            stop_ramp_s: plan.safety.stop_ramp_s,
            stopped_hold_s: plan.safety.stopped_hold_s,
            uses_relative_position: plan.uses_relative_position,
        }
    }

    /// The stop, once it began.
    pub(crate) fn state(&self) -> Option<&StopState> {
        self.stop.as_ref()
    }

    /// The mode of this tick's row.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether the run's controller keeps the reel (run mode, or a stop that leaves it in charge).
    pub fn controller_in_charge(&self) -> bool {
        self.stop
            .as_ref()
            .is_none_or(|s| s.reel == StopReel::Controller)
    }

    /// The pose at `t_s` is out of reach: the stop begins (once) from the motion at rest (no
    /// deceleration: the motion went out of reach already), the reel at `length_m` (as last read).
    pub(crate) fn unreachable(
        &mut self,
        t_s: f64,
        error: PsrError,
        motion: &StopMotion<'_>,
        length_m: f64,
        events: &mut TickEvents,
    ) {
        if self.stop.is_some() {
            return;
        }
        let motion = StopMotion {
            velocity: PlatformTarget::default(),
            ..*motion
        };
        let reason = StopReason::Unreachable { error };
        self.begin(t_s, reason, &motion, length_m, events);
    }

    /// Begins the stop at tick `at` when it is due: a signal (`interrupted`), the verdict's stop
    /// reason, the end of the run.
    pub(crate) fn check(
        &mut self,
        at: &TickTime,
        interrupted: bool,
        verdict: &SafetyVerdict,
        motion: &StopMotion<'_>,
        length_m: f64,
        events: &mut TickEvents,
    ) {
        if self.stop.is_some() {
            return;
        }
        let reason = if interrupted {
            StopReason::Interrupted
        } else if let Some(r) = &verdict.stop {
            r.clone()
        } else if at.index >= self.run_end_tick {
            StopReason::Completed
        } else {
            return;
        };
        self.begin(at.start_s, reason, motion, length_m, events);
    }

    fn begin(
        &mut self,
        t_s: f64,
        reason: StopReason,
        motion: &StopMotion<'_>,
        length_m: f64,
        events: &mut TickEvents,
    ) {
        let s = begin_stop(events, t_s, reason, motion, length_m, self.stop_ramp_s);
        self.stop = Some(s);
    }

    /// The reel in a stop: switches to the hold when the relative position is lost (the
    /// verdict's, or no feedback: `have_feedback`), and returns the hold's command while it
    /// holds. `None`: the controller's demand stands.
    pub fn reel(
        &mut self,
        t_s: f64,
        verdict: &SafetyVerdict,
        have_feedback: bool,
        readings: &Readings,
        events: &mut TickEvents,
    ) -> Option<SpoolCommand> {
        let s = self.stop.as_mut()?;
        let uses = self.uses_relative_position;
        reel_in_stop(s, verdict, have_feedback, uses, readings, events, t_s);
        match s.reel {
            StopReel::Hold { length_m } => Some(hold_length(length_m, readings)),
            StopReel::Controller => None,
        }
    }

    /// After the tick's row: the mode changes (effective from the next row) and whether the run
    /// ends after tick `at`; `length_m` is the reel's length the hold at rest keeps.
    pub fn end_of_tick(&mut self, at: &TickTime, length_m: f64, events: &mut TickEvents) -> bool {
        let Some(s) = self.stop.as_mut() else {
            return false;
        };
        let (rate, hold_s) = (self.tick_rate_hz, self.stopped_hold_s);
        let (at_rest_tick, end_tick) = *self.ticks.get_or_insert_with(|| {
            let tick = at.index;
            let at_rest = ending_tick(tick, s.start_t_s, s.motion_s(), rate);
            let end = ending_tick(tick, s.start_t_s, s.motion_s() + hold_s, rate);
            (at_rest, end)
        });
        if self.mode == Mode::Run {
            self.mode = Mode::Stopping;
            events.push(at.start_s, EventKind::Mode, EventDetail::Mode(self.mode));
        }
        if self.mode == Mode::Stopping && at.index >= at_rest_tick {
            self.mode = Mode::Stopped;
            events.push(at.end_s, EventKind::Mode, EventDetail::Mode(self.mode));
            // The platform is at rest: the reel holds from the next tick.
            s.hold(length_m);
        }
        self.mode == Mode::Stopped && at.index >= end_tick
    }

    /// Why the run stopped, once a stop began.
    pub fn reason(self) -> Option<StopReason> {
        self.stop.map(|s| s.reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::spec::{FeedbackKind, RatesConfig, SafetyConfig};
    use crate::experiment::stop::PoseRange;
    use crate::profile::Profile;

    fn plan(profile: &Profile) -> LoopPlan<'_> {
        LoopPlan {
            profile,
            ramp_in_s: 0.0,
            profile_s: 1.0,
            rates: RatesConfig::default(),
            safety: SafetyConfig {
                stop_ramp_s: 0.5,
                stopped_hold_s: 0.2,
                ..SafetyConfig::default()
            },
            faults: &[],
            feedback: FeedbackKind::Mocap,
            uses_relative_position: true,
            gravity_mps2: 9.81,
        }
    }

    fn range() -> PoseRange {
        PoseRange {
            min: PlatformTarget::default(),
            max: PlatformTarget {
                heave_m: 1.0,
                ..PlatformTarget::default()
            },
        }
    }

    fn at_heave(range: &PoseRange, heave_m: f64) -> StopMotion<'_> {
        StopMotion {
            pose: PlatformTarget {
                heave_m,
                ..PlatformTarget::default()
            },
            velocity: PlatformTarget::default(),
            range,
        }
    }

    fn kinds(events: &TickEvents) -> Vec<EventKind> {
        events.as_slice().iter().map(|e| e.kind).collect()
    }

    /// Runs ticks from `from` until the sequencer ends the run; the last tick.
    fn run_out(s: &mut StopSequencer, from: u64, events: &mut TickEvents) -> u64 {
        (from..10_000)
            .find(|&k| s.end_of_tick(&TickTime::of(k, 100.0), 4.0, events))
            .expect("the stop ends")
    }

    #[test]
    fn a_completed_run_stops_ramps_holds_and_ends_on_its_ticks() {
        let p = Profile::default();
        let mut s = StopSequencer::new(&plan(&p));
        let r = range();
        let mut events = TickEvents::with_capacity(8);
        let verdict = SafetyVerdict::default();
        // 1 s at 100 Hz: ticks 0..=99 run.
        s.check(
            &TickTime::of(98, 100.0),
            false,
            &verdict,
            &at_heave(&r, 0.5),
            4.0,
            &mut events,
        );
        assert!(s.state().is_none() && !s.end_of_tick(&TickTime::of(98, 100.0), 4.0, &mut events));
        s.check(
            &TickTime::of(99, 100.0),
            false,
            &verdict,
            &at_heave(&r, 0.5),
            4.0,
            &mut events,
        );
        let stop = s.state().expect("the run ends with tick 99");
        assert_eq!(
            (stop.reason.clone(), stop.start_t_s),
            (StopReason::Completed, 0.99)
        );
        assert!(
            s.controller_in_charge(),
            "Δ is valid: the controller keeps the reel"
        );
        assert_eq!(s.mode(), Mode::Run, "the stop's first row is still run");
        assert!(!s.end_of_tick(&TickTime::of(99, 100.0), 4.0, &mut events));
        assert_eq!(s.mode(), Mode::Stopping);
        // 0.5 s of ramp from 0.99 s: at rest at the end of tick 148; 0.2 s more: tick 168.
        assert_eq!(run_out(&mut s, 100, &mut events), 168);
        let modes: Vec<_> = events
            .as_slice()
            .iter()
            .filter_map(|e| match e.detail {
                EventDetail::Mode(m) => Some((e.t_s, m)),
                _ => None,
            })
            .collect();
        assert_eq!(modes, [(0.99, Mode::Stopping), (1.49, Mode::Stopped)]);
        assert_eq!(
            kinds(&events)[0],
            EventKind::Info,
            "the reel's way, no fault"
        );
        assert!(!s.controller_in_charge(), "the reel holds at rest");
        let held = s.reel(1.6, &verdict, true, &Readings::default(), &mut events);
        assert!(matches!(held, Some(SpoolCommand::Voltage { .. })));
        assert_eq!(s.reason(), Some(StopReason::Completed));
    }

    #[test]
    fn a_signal_wins_over_a_limit_and_a_stop_begins_once() {
        let p = Profile::default();
        let mut s = StopSequencer::new(&plan(&p));
        let r = range();
        let mut events = TickEvents::with_capacity(8);
        let verdict = SafetyVerdict {
            stop: Some(StopReason::DriveFault),
            ..SafetyVerdict::default()
        };
        s.check(
            &TickTime::of(10, 100.0),
            true,
            &verdict,
            &at_heave(&r, 0.5),
            4.0,
            &mut events,
        );
        assert_eq!(kinds(&events), [EventKind::Signal, EventKind::Info]);
        s.check(
            &TickTime::of(11, 100.0),
            false,
            &verdict,
            &at_heave(&r, 0.5),
            4.0,
            &mut events,
        );
        s.unreachable(
            0.11,
            PsrError::NonFinite {
                what: "heave",
                value: f64::NAN,
            },
            &at_heave(&r, 0.5),
            4.0,
            &mut events,
        );
        assert_eq!(events.as_slice().len(), 2, "no second stop");
        assert_eq!(s.reason(), Some(StopReason::Interrupted));
    }

    #[test]
    fn a_drive_fault_holds_the_reel_from_the_first_stop_tick() {
        let p = Profile::default();
        let mut s = StopSequencer::new(&plan(&p));
        let r = range();
        let mut events = TickEvents::with_capacity(8);
        let verdict = SafetyVerdict {
            stop: Some(StopReason::DriveFault),
            ..SafetyVerdict::default()
        };
        s.check(
            &TickTime::of(10, 100.0),
            false,
            &verdict,
            &at_heave(&r, 0.5),
            4.0,
            &mut events,
        );
        assert_eq!(kinds(&events), [EventKind::Fault, EventKind::Info]);
        assert!(!s.controller_in_charge());
        let mut readings = Readings::default();
        readings.reel.length_m = 4.0;
        let cmd = s.reel(0.1, &verdict, true, &readings, &mut events);
        assert_eq!(
            cmd,
            Some(SpoolCommand::Voltage { volts: 0.0 }),
            "holds 4 m at 4 m"
        );
    }

    #[test]
    fn losing_the_feedback_in_a_stop_switches_the_reel_to_the_hold() {
        let p = Profile::default();
        let mut s = StopSequencer::new(&plan(&p));
        let r = range();
        let mut events = TickEvents::with_capacity(8);
        let verdict = SafetyVerdict::default();
        s.check(
            &TickTime::of(99, 100.0),
            false,
            &verdict,
            &at_heave(&r, 0.5),
            4.0,
            &mut events,
        );
        assert_eq!(
            s.reel(0.99, &verdict, true, &Readings::default(), &mut events),
            None
        );
        events.clear();
        let cmd = s.reel(1.0, &verdict, false, &Readings::default(), &mut events);
        assert!(cmd.is_some() && !s.controller_in_charge());
        assert!(
            matches!(&events.as_slice()[0].detail, EventDetail::Text(t) if t.starts_with("stop: no relative position"))
        );
    }

    #[test]
    fn an_unreachable_pose_stops_without_deceleration() {
        let p = Profile::default();
        let mut s = StopSequencer::new(&plan(&p));
        let r = range();
        let mut events = TickEvents::with_capacity(8);
        let mut motion = at_heave(&r, 0.5);
        motion.velocity.heave_m = 1.0;
        let error = PsrError::NonFinite {
            what: "heave",
            value: f64::NAN,
        };
        s.unreachable(0.3, error, &motion, 4.0, &mut events);
        let stop = s.state().expect("a stop");
        assert_eq!((stop.decel_s, stop.velocity.heave_m), (0.0, 0.0));
        assert!(matches!(stop.reason, StopReason::Unreachable { .. }));
        assert_eq!(kinds(&events), [EventKind::Fault, EventKind::Info]);
    }
}
