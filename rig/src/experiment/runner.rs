//! The tick loop: lock step on a [`Clock`], one tick per `1/tick_rate_hz` (100 Hz by default).
//!
//! Tick `k` starts at `t_s = k·dt` (the row's `t_s`). In order:
//! 1. wait for the clock (lateness logged), start any injected fault due at `t_s`;
//! 2. the commanded pose: the initial ramp from neutral (cosine, `ramp_in_s`), then the profile at
//!    `t_s − ramp_in_s`; while stopping, from the last commanded pose and velocity, a linear
//!    deceleration to rest ([`STOP_DECEL_S`] at most) then a cosine ramp to neutral;
//! 3. inverse kinematics → slider setpoints; the spool command decided in the previous tick;
//! 4. lock step: `plant.step(dt)` with this tick's setpoints and the last spool command; then
//!    `backend.read`: readings and truth are those at the END of the tick (`t_s + dt`) (a
//!    real-time backend only receives here);
//! 5. feedback (see [`super::feedback`]) → Kalman filter (every tick), first-order hold;
//! 6. the reel controller every `tick_rate_hz / controller_rate_hz` ticks (50 Hz), in run mode;
//! 7. the safety supervisor; the reel in a controlled stop (below); the tension pay-out overrides
//!    every spool command; the tick's final command to `backend.actuate` (a real-time backend
//!    sends it now);
//! 8. theory columns (against the truth, or the latest MoCap Δ where there is none), the row to
//!    the logger, the stop flag (SIGINT/SIGTERM/SIGHUP), progress.
//!
//! A completed profile also ends through the stop sequence (ramp to neutral if the platform is
//! not there already, then `stopped_hold_s` at rest), so every run ends at rest with the reel
//! holding. A plant divergence or a lost device ends the run at once: the plant cannot be
//! stepped, the device cannot be read.
//!
//! The reel in a controlled stop ([`StopReel`], DESIGN.md "Safety"): when the relative position
//! is still valid ([`StopReason::relative_position_valid`]: completed, a signal, a limit, an
//! unreachable pose) the run's own controller stays in charge at its rate while the platform
//! ramps to neutral (the filter and the feedback keep running, so the catenary reference follows
//! the live Δ; the taut controller keeps its torque), and the reel holds its length (a PD on the
//! encoder length → voltage) only from the tick the platform is at rest. Holding length while the
//! platform moves would pull the tether taut (a 0.34 m ramp took a 2 N catenary to 80 N). When
//! the relative position is lost (stale: watchdog) or the drive failed, the reel holds its length
//! from the first stop tick; a loss during the ramp (the watchdog, a drive fault, no feedback)
//! switches to the hold at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use super::feedback::{FeedbackProcessor, FeedbackSetup, TickFeedback};
use super::logger::{EventDetail, EventKind, Logger};
use super::sample::{Mode, SampleRow};
use super::seams::{
    Actuation, AltitudeFilter, Backend, ControlInput, DgpsGateCheck, HoldEstimate, IkGeometry,
    Kinematics, NoteKind, PlatformTarget, Readings, SpoolCommand, SpoolController, TheoryModel,
};
use super::spec::{FaultSpec, FeedbackKind, RatesConfig, SafetyConfig};
use super::supervisor::{LimitKind, SafetyInputs, StopReason, StopReel, Supervisor};
use crate::frame::RelativePosition;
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

/// The parts the tick drives.
pub struct LoopParts<'a> {
    /// The rig (and its clock).
    pub backend: &'a mut dyn Backend,
    /// Inverse kinematics.
    pub kinematics: &'a mut dyn Kinematics,
    /// The reel controller.
    pub controller: &'a mut dyn SpoolController,
    /// The Kalman filter.
    pub filter: &'a mut dyn AltitudeFilter,
    /// The dGPS gate.
    pub gate: &'a mut dyn DgpsGateCheck,
    /// The first-order hold.
    pub hold: &'a mut dyn HoldEstimate,
    /// Theory for the comparison columns.
    pub theory: &'a mut dyn TheoryModel,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct LoopPlan<'a> {
    /// The wave profile.
    pub profile: &'a Profile,
    /// The ramp from neutral to the profile's first pose (s; 0 when it starts at neutral).
    pub ramp_in_s: f64,
    /// How much of the profile to play (s).
    pub profile_s: f64,
    /// Loop rates.
    pub rates: RatesConfig,
    /// Limits.
    pub safety: SafetyConfig,
    /// Injected faults.
    pub faults: &'a [FaultSpec],
    /// The controller's feedback.
    pub feedback: FeedbackKind,
    /// Whether the controller uses the relative position (the watchdog applies).
    pub uses_relative_position: bool,
    /// Gravity used to turn specific force into acceleration (m/s²).
    pub gravity_mps2: f64,
}

/// How the loop ended.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopResult {
    /// Why it stopped.
    pub stop: StopReason,
    /// Ticks run.
    pub ticks: u64,
    /// Run time covered (s).
    pub run_time_s: f64,
    /// Wall time of the loop (s).
    pub wall_time_s: f64,
    /// Ticks that started more than one period late.
    pub deadline_misses: u64,
    /// The largest lateness (s).
    pub max_tick_lateness_s: f64,
    /// dGPS messages dropped by the gate (stale, duplicate, jump, invalid).
    pub dgps_dropped: u64,
}

struct StopState {
    reason: StopReason,
    start_t_s: f64,
    from: PlatformTarget,
    /// The commanded velocity at the stop (per axis, per s).
    velocity: PlatformTarget,
    /// The deceleration before the ramp (s).
    decel_s: f64,
    /// The cosine ramp to neutral after the deceleration (s).
    ramp_s: f64,
    reel: StopReel,
}

impl StopState {
    /// The commanded pose `tau_s` after the stop began: the deceleration from the stop's pose
    /// and velocity, then the cosine ramp to neutral.
    fn pose_at(&self, tau_s: f64) -> PlatformTarget {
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
    fn motion_s(&self) -> f64 {
        self.decel_s + self.ramp_s
    }

    /// The reel holds `length_m` from now on (no-op when it holds already).
    fn hold(&mut self, length_m: f64) {
        if self.reel == StopReel::Controller {
            self.reel = StopReel::Hold { length_m };
        }
    }
}

/// Runs the loop to its end. `progress` gets the fraction done now and then.
pub fn run_loop(
    parts: LoopParts<'_>,
    plan: &LoopPlan<'_>,
    logger: &mut Logger,
    stop_flag: &AtomicBool,
    progress: &mut dyn FnMut(f64),
) -> LoopResult {
    let wall = Instant::now();
    let dt = plan.rates.tick_period_s();
    let divider = plan.rates.controller_divider();
    let run_s = plan.ramp_in_s + plan.profile_s;
    let first = plan.profile.samples.first().copied();
    let profile_t0 = first.map_or(0.0, |s| s.t_s);
    let first_pose = first.map_or(PlatformTarget::default(), |s| PlatformTarget {
        heave_m: s.heave_m,
        pitch_rad: s.pitch_rad,
        roll_rad: s.roll_rad,
    });
    let total_ticks_estimate = ((run_s + plan.safety.stopped_hold_s) / dt).ceil().max(1.0);

    let mut faults: Vec<FaultSpec> = plan.faults.to_vec();
    faults.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let mut next_fault = 0;

    let mut readings = Readings {
        dgps: Vec::with_capacity(16),
        ..Readings::default()
    };
    let mut feedback = FeedbackProcessor::new(&FeedbackSetup {
        kind: plan.feedback,
        derated_rate_hz: plan.rates.derated_mocap_rate_hz,
        gravity_mps2: plan.gravity_mps2,
    });
    let mut supervisor = Supervisor::new(&plan.safety);
    let mut demand = SpoolCommand::Voltage { volts: 0.0 };
    let mut report = None;
    let mut geometry = IkGeometry::default();
    let mut have_geometry = false;
    let mut stop: Option<StopState> = None;
    let mut mode = Mode::Run;
    let mut pose;
    let mut previous_pose: Option<PlatformTarget> = None;
    let range = PoseRange::of(plan.profile);
    let mut max_late = 0.0_f64;
    let mut misses = 0;
    let mut tick: u64 = 0;
    let mut halt: Option<StopReason> = None;
    let mut mocap_reference: Option<RelativePosition> = None;

    // Real time: links open and devices come up before tick 0 (the clock starts at tick 0).
    if let Err(e) = parts.backend.start() {
        halt = Some(device_lost(&e));
    }
    log_notes(parts.backend, logger, 0.0);
    logger.event(0.0, EventKind::Mode, EventDetail::Mode(Mode::Run));
    while halt.is_none() {
        // k / rate rather than k·dt: 2999 / 100 prints as 29.99, not 29.990000000000002.
        let t_s = tick as f64 / plan.rates.tick_rate_hz;
        let t_end = (tick + 1) as f64 / plan.rates.tick_rate_hz;
        let lateness = parts.backend.clock().wait_for_tick(tick, dt);
        max_late = max_late.max(lateness);
        if lateness > dt {
            misses += 1;
        }
        while next_fault < faults.len() && faults[next_fault].at_s <= t_s + 1e-9 {
            let f = faults[next_fault];
            next_fault += 1;
            match parts.backend.fault_injection() {
                Some(plant) => {
                    plant.inject(&f);
                    logger.event(t_s, EventKind::Inject, EventDetail::Fault(f));
                }
                None => logger.event(
                    t_s,
                    EventKind::Info,
                    EventDetail::Text(
                        "fault not injected: faults are injected only into the simulated backend"
                            .into(),
                    ),
                ),
            }
        }

        // The commanded pose.
        pose = match &stop {
            None if t_s < plan.ramp_in_s => blend(
                &PlatformTarget::default(),
                &first_pose,
                cosine(t_s / plan.ramp_in_s),
            ),
            None => profile_pose(plan.profile, profile_t0 + t_s - plan.ramp_in_s),
            Some(s) => s.pose_at(t_s - s.start_t_s),
        };
        let velocity = previous_pose.map_or(PlatformTarget::default(), |p| PlatformTarget {
            heave_m: (pose.heave_m - p.heave_m) / dt,
            pitch_rad: (pose.pitch_rad - p.pitch_rad) / dt,
            roll_rad: (pose.roll_rad - p.roll_rad) / dt,
        });
        previous_pose = Some(pose);
        let motion = StopMotion {
            pose,
            velocity,
            range: &range,
        };
        match parts.kinematics.inverse(&pose) {
            Ok(g) => {
                geometry = g;
                have_geometry = true;
            }
            Err(error) => {
                if stop.is_none() {
                    let reason = StopReason::Unreachable { error };
                    // The reel's length as last read (the previous tick's).
                    let length_m = readings.reel.length_m;
                    // No deceleration: the motion went out of reach already.
                    let motion = StopMotion {
                        velocity: PlatformTarget::default(),
                        ..motion
                    };
                    stop = Some(begin_stop(logger, t_s, reason, &motion, length_m, plan));
                }
            }
        }
        if !have_geometry {
            // Not even the first pose is reachable: nothing moves.
            break;
        }

        // Lock step: the plant moves over the tick under this tick's setpoints and the spool
        // command sent at the end of the last tick.
        if let Some(plant) = parts.backend.stepped()
            && let Err(e) = plant.step(dt, &geometry.sliders_m)
        {
            halt = Some(StopReason::PlantDiverged {
                reason: e.to_string(),
            });
            break;
        }
        readings.clear();
        let read = parts.backend.read(&mut readings);
        log_notes(parts.backend, logger, t_s);
        if let Err(e) = read {
            halt = Some(device_lost(&e));
            break;
        }
        let truth = parts.backend.truth();
        let fb: TickFeedback =
            feedback.process(t_end, &readings, &geometry, &mut *parts.gate, logger);
        if let Some(d) = fb.mocap {
            mocap_reference = Some(d);
        }
        let est = match fb.filter_sample_dz_m {
            Some(dz) if !feedback.filter_started => match parts.filter.start(dz) {
                Ok(()) => {
                    feedback.filter_started = true;
                    Some(parts.filter.step(
                        Some(dz),
                        fb.acc1_mps2.unwrap_or(0.0),
                        fb.acc2_mps2.unwrap_or(0.0),
                    ))
                }
                // Not swallowed: the event says why (the next sample tries again).
                Err(e) => {
                    logger.event(
                        t_s,
                        EventKind::Info,
                        EventDetail::Text(format!("filter not started at Δz = {dz} m: {e}")),
                    );
                    None
                }
            },
            _ if feedback.filter_started => Some(parts.filter.step(
                fb.filter_sample_dz_m,
                fb.acc1_mps2.unwrap_or(0.0),
                fb.acc2_mps2.unwrap_or(0.0),
            )),
            _ => None,
        };
        if let Some(dz) = fb.filter_sample_dz_m {
            parts.hold.update(t_end, dz);
        }
        let foh = parts.hold.estimate(t_end);
        let control_in = feedback.control_inputs(&fb, est.as_ref(), &readings);

        // The controller at its rate, in run mode and while it keeps the reel in a stop.
        let in_charge = stop.as_ref().is_none_or(|s| s.reel == StopReel::Controller);
        if in_charge && tick.is_multiple_of(divider) {
            let input = control_in.unwrap_or(ControlInput {
                length_m: readings.reel.length_m,
                spool_speed_mps: readings.reel.spool_speed_mps,
                ..ControlInput::default()
            });
            if control_in.is_some() || !plan.uses_relative_position {
                let r = parts.controller.step(&input);
                demand = r.demand;
                report = Some(r);
            }
        }

        // Safety.
        let tension_n = fb.tension_n;
        let verdict = supervisor.check(&SafetyInputs {
            tension_n,
            length_m: readings.reel.length_m,
            spool_speed_mps: readings.reel.spool_speed_mps,
            relative_position_age_s: plan
                .uses_relative_position
                .then_some(fb.relative_position_age_s),
            drive_fault: readings.reel.drive_fault,
        });
        if let Some((active, value)) = verdict.pay_out_changed {
            logger.event(
                t_s,
                EventKind::Limit,
                EventDetail::Limit(LimitKind::TensionPayOut, active, value),
            );
        }
        if stop.is_none() {
            let reason = if stop_flag.load(Ordering::Relaxed) {
                Some(StopReason::Interrupted)
            } else if let Some(r) = &verdict.stop {
                Some(r.clone())
            } else if t_end >= run_s - 1e-9 {
                Some(StopReason::Completed)
            } else {
                None
            };
            if let Some(reason) = reason {
                stop = Some(begin_stop(
                    logger,
                    t_s,
                    reason,
                    &motion,
                    readings.reel.length_m,
                    plan,
                ));
            }
        }
        if let Some(s) = stop.as_mut() {
            reel_in_stop(
                s,
                &verdict,
                control_in.is_some(),
                plan,
                &readings,
                logger,
                t_s,
            );
            if let StopReel::Hold { length_m } = s.reel {
                demand = hold_length(length_m, &readings);
                report = None;
            }
        }
        if verdict.pay_out {
            demand = SpoolCommand::Voltage {
                volts: plan.safety.payout_voltage_v,
            };
        }
        // Real time: the final command goes out now, not at the next tick.
        let actuated = parts.backend.actuate(&Actuation {
            slider_setpoints_m: geometry.sliders_m,
            spool: demand,
        });
        log_notes(parts.backend, logger, t_s);
        if let Err(e) = actuated {
            halt = Some(device_lost(&e));
        }

        let row = build_row(RowInputs {
            t_s,
            pose: &pose,
            geometry: &geometry,
            readings: &readings,
            truth: truth.as_ref(),
            mocap_reference,
            fb: &fb,
            est: est.as_ref(),
            foh,
            control_in: control_in.as_ref(),
            report: report.as_ref(),
            theory: &mut *parts.theory,
            mode,
            lateness,
        });
        logger.sample(&row);

        // Mode changes take effect from the next row.
        if let Some(s) = stop.as_mut() {
            let elapsed = t_end - s.start_t_s;
            if mode == Mode::Run {
                mode = Mode::Stopping;
                logger.event(t_s, EventKind::Mode, EventDetail::Mode(mode));
            }
            if mode == Mode::Stopping && elapsed >= s.motion_s() - 1e-9 {
                mode = Mode::Stopped;
                logger.event(t_end, EventKind::Mode, EventDetail::Mode(mode));
                // The platform is at rest: the reel holds from the next tick.
                s.hold(readings.reel.length_m);
            }
            if mode == Mode::Stopped && elapsed >= s.motion_s() + plan.safety.stopped_hold_s - 1e-9
            {
                tick += 1;
                break;
            }
        }
        tick += 1;
        if tick.is_multiple_of(256) {
            progress((tick as f64 / total_ticks_estimate).min(1.0));
        }
    }
    progress(1.0);
    // Every way out of the loop halts or has begun a stop (an unreachable first pose begins one
    // before the loop breaks), so the fallback is not taken.
    let stop_reason = halt
        .or_else(|| stop.map(|s| s.reason))
        .unwrap_or(StopReason::Completed);
    let t_final = tick as f64 / plan.rates.tick_rate_hz;
    if let StopReason::PlantDiverged { .. } | StopReason::DeviceLost { .. } = &stop_reason {
        logger.event(
            t_final,
            EventKind::Fault,
            EventDetail::Stop(stop_reason.clone()),
        );
    }
    logger.event(
        t_final,
        EventKind::Stop,
        EventDetail::Stop(stop_reason.clone()),
    );
    LoopResult {
        stop: stop_reason,
        ticks: tick,
        run_time_s: t_final,
        wall_time_s: wall.elapsed().as_secs_f64(),
        deadline_misses: misses,
        max_tick_lateness_s: max_late,
        dgps_dropped: feedback.dgps_dropped,
    }
}

/// The stop reason of a device error (typed until here; text only in the reason's Display).
fn device_lost(e: &super::seams::DeviceError) -> StopReason {
    StopReason::DeviceLost {
        stream: e.stream().to_owned(),
        reason: e.to_string(),
    }
}

/// Logs the backend's notes at `t_s` (device faults as `fault`, the rest as `info`).
fn log_notes(backend: &mut dyn Backend, logger: &mut Logger, t_s: f64) {
    backend.drain_notes(&mut |kind, text| {
        let (kind, text) = match kind {
            NoteKind::Info => (EventKind::Info, text.to_owned()),
            NoteKind::Warning => (EventKind::Info, format!("warning: {text}")),
            NoteKind::Fault => (EventKind::Fault, text.to_owned()),
        };
        logger.event(t_s, kind, EventDetail::Text(text));
    });
}

/// The platform's commanded motion when a stop begins.
#[derive(Clone, Copy)]
struct StopMotion<'a> {
    pose: PlatformTarget,
    velocity: PlatformTarget,
    range: &'a PoseRange,
}

/// The range each axis of the profile spans, neutral included.
struct PoseRange {
    min: PlatformTarget,
    max: PlatformTarget,
}

impl PoseRange {
    fn of(profile: &Profile) -> Self {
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
    fn decel_s(&self, pose: &PlatformTarget, v: &PlatformTarget) -> f64 {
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

fn begin_stop(
    logger: &mut Logger,
    t_s: f64,
    reason: StopReason,
    motion: &StopMotion<'_>,
    length_m: f64,
    plan: &LoopPlan<'_>,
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
        logger.event(t_s, kind, detail);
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
        (decel_s, plan.safety.stop_ramp_s)
    };
    let reel = stop_reel(&reason, decel_s + ramp_s, length_m);
    let text = match reel {
        StopReel::Controller => {
            "stop: the controller keeps the reel while the platform ramps to neutral".to_owned()
        }
        StopReel::Hold { length_m } => format!("stop: the reel holds its length {length_m:.3} m"),
    };
    logger.event(t_s, EventKind::Info, EventDetail::Text(text));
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
/// the controller. Logs the switch.
fn reel_in_stop(
    s: &mut StopState,
    verdict: &super::supervisor::SafetyVerdict,
    have_feedback: bool,
    plan: &LoopPlan<'_>,
    readings: &Readings,
    logger: &mut Logger,
    t_s: f64,
) {
    if s.reel != StopReel::Controller {
        return;
    }
    let lost = verdict.position_lost.as_ref();
    if lost.is_none() && (have_feedback || !plan.uses_relative_position) {
        return;
    }
    let length_m = readings.reel.length_m;
    s.hold(length_m);
    let why = lost.map_or_else(|| "no relative position".to_owned(), ToString::to_string);
    logger.event(
        t_s,
        EventKind::Info,
        EventDetail::Text(format!(
            "stop: {why}; the reel holds its length {length_m:.3} m"
        )),
    );
}

/// The reel holds its length: PD on the encoder length → voltage.
fn hold_length(hold_m: f64, r: &Readings) -> SpoolCommand {
    let v =
        HOLD_KP_V_PER_M * (hold_m - r.reel.length_m) - HOLD_KD_V_PER_MPS * r.reel.spool_speed_mps;
    SpoolCommand::Voltage {
        volts: v.clamp(-HOLD_MAX_V, HOLD_MAX_V),
    }
}

/// 0 → 1 with zero slope at both ends, for u in [0, 1].
fn cosine(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    0.5 * (1.0 - (std::f64::consts::PI * u).cos())
}

fn blend(a: &PlatformTarget, b: &PlatformTarget, w: f64) -> PlatformTarget {
    PlatformTarget {
        heave_m: a.heave_m + w * (b.heave_m - a.heave_m),
        pitch_rad: a.pitch_rad + w * (b.pitch_rad - a.pitch_rad),
        roll_rad: a.roll_rad + w * (b.roll_rad - a.roll_rad),
    }
}

fn profile_pose(profile: &Profile, t_s: f64) -> PlatformTarget {
    profile
        .at(t_s)
        .map_or(PlatformTarget::default(), |s| PlatformTarget {
            heave_m: s.heave_m,
            pitch_rad: s.pitch_rad,
            roll_rad: s.roll_rad,
        })
}

struct RowInputs<'a> {
    t_s: f64,
    pose: &'a PlatformTarget,
    geometry: &'a IkGeometry,
    readings: &'a Readings,
    truth: Option<&'a super::seams::GroundTruth>,
    /// The latest MoCap Δ, for the theory columns when there is no truth (hw runs).
    mocap_reference: Option<RelativePosition>,
    fb: &'a TickFeedback,
    est: Option<&'a super::seams::AltitudeState>,
    foh: Option<f64>,
    control_in: Option<&'a ControlInput>,
    report: Option<&'a super::seams::ControlReport>,
    theory: &'a mut dyn TheoryModel,
    mode: Mode,
    lateness: f64,
}

fn build_row(i: RowInputs<'_>) -> SampleRow {
    let deg = f64::to_degrees;
    let r = i.readings;
    let nan = f64::NAN;
    let (true_dz, true_dr) = i.truth.map_or((nan, nan), |t| (t.dz_m, t.dr_m));
    // The theory's relative position: the plant's truth, or on hardware the latest MoCap
    // measurement (the paper's reference, sec. 4.1).
    let reference = i
        .truth
        .map(|t| t.relative_position())
        .or(i.mocap_reference)
        .filter(|d| d.is_finite());
    let model_length_m = reference.and_then(|d| i.theory.reference_length_m(d));
    let theory = reference.and_then(|d| i.theory.catenary_at_uav(d, r.reel.length_m));
    let (ref_dr, ref_dz) = reference.map_or((nan, nan), |d| (d.dr_m, d.dz_m));
    let report = i.report;
    SampleRow {
        t_s: i.t_s,
        cmd_heave_m: i.pose.heave_m,
        cmd_pitch_deg: deg(i.pose.pitch_rad),
        cmd_roll_deg: deg(i.pose.roll_rad),
        slider_set_m: i.geometry.sliders_m,
        slider_m: r.sliders_m,
        true_dz_m: true_dz,
        true_dr_m: true_dr,
        true_dz_dot_mps: i.truth.map_or(nan, |t| t.dz_dot_mps),
        length_m: r.reel.length_m,
        spool_speed_mps: r.reel.spool_speed_mps,
        motor_voltage_v: i.truth.map_or(nan, |t| t.motor_voltage_v),
        motor_torque_nm: i.truth.map_or(nan, |t| t.motor_torque_nm),
        motor_current_a: r.reel.motor_current_a,
        load_n: r.surrogate.map(|s| s.load_n),
        arrival_angle_deg: r.surrogate.map(|s| deg(s.arrival_angle_rad)),
        tension_n: i.fb.tension_sample_n,
        true_tension_top_n: i.truth.map_or(nan, |t| t.tension_top_n),
        true_tension_bottom_n: i.truth.map_or(nan, |t| t.tension_bottom_n),
        true_arrival_angle_deg: i.truth.map_or(nan, |t| deg(t.arrival_angle_rad)),
        true_departure_angle_deg: i.truth.map_or(nan, |t| deg(t.departure_angle_rad)),
        mocap_dz_m: i.fb.mocap.map(|d| d.dz_m),
        mocap_dr_m: i.fb.mocap.map(|d| d.dr_m),
        dgps_raw_dz_m: i.fb.dgps_raw_dz_m,
        dgps_gate: i.fb.dgps_gate,
        dgps_dz_m: i.fb.filter_sample_dz_m,
        acc1_mps2: i.fb.acc1_mps2,
        acc2_mps2: i.fb.acc2_mps2,
        est_dz_m: i.est.map(|e| e.dz_m),
        est_dz_dot_mps: i.est.map(|e| e.dz_dot_mps),
        est_dz_ddot_mps2: i.est.map(|e| e.dz_ddot_mps2),
        est_mu1_mps2: i.est.map(|e| e.mu1_mps2),
        est_mu2_mps2: i.est.map(|e| e.mu2_mps2),
        foh_dz_m: i.foh,
        feedback_dz_m: i.control_in.map(|c| c.dz_m),
        feedback_dz_dot_mps: i.control_in.map(|c| c.dz_dot_mps),
        feedback_dr_m: i.control_in.map(|c| c.dr_m),
        ref_length_m: report.and_then(|c| c.reference_length_m),
        cmd_length_m: report.and_then(|c| c.commanded_length_m),
        length_error_m: report.and_then(|c| c.length_error_m),
        alpha: report.and_then(|c| c.alpha),
        low_pass_active: report.and_then(|c| c.low_pass_active),
        kp: report.and_then(|c| c.kp),
        kd: report.and_then(|c| c.kd),
        model_length_m,
        theory_tension_n: theory.map(|t| t.0),
        theory_arrival_angle_deg: theory.map(|t| deg(t.1)),
        geometric_angle_deg: deg(ref_dz.atan2(ref_dr)),
        mode: i.mode,
        tick_lateness_s: i.lateness,
    }
}
