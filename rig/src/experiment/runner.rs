//! The tick loop: lock step or real time on a [`crate::rt::RunClock`], one tick per `1/tick_rate_hz` (100 Hz
//! by default).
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
//! 8. the row to the logger (its theory columns, against the truth or the latest MoCap Δ where
//!    there is none, are solved on the logger thread: [`super::row`]), the stop flag (SIGINT/SIGTERM/SIGHUP), progress.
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
use super::row::{RowInputs, build_row};
use super::sample::Mode;
use super::seams::{
    Actuation, AltitudeFilter, Backend, ControlInput, DgpsGateCheck, HoldEstimate, IkGeometry,
    Kinematics, NoteKind, PlatformTarget, Readings, SpoolCommand, SpoolController,
};
use super::spec::{FaultSpec, FeedbackKind, RatesConfig, SafetyConfig};
use super::supervisor::{LimitKind, SafetyInputs, StopReason, StopReel, Supervisor};
use super::ticks::{due_tick, ending_tick};
use crate::frame::RelativePosition;
use crate::profile::Profile;

pub use super::stop::{HOLD_KD_V_PER_MPS, HOLD_KP_V_PER_M, HOLD_MAX_V, STOP_DECEL_S, stop_reel};
use super::stop::{
    PoseRange, StopMotion, StopState, begin_stop, blend, cosine, hold_length, profile_pose,
    reel_in_stop,
};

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
    /// Ticks that finished after the next tick's deadline ([`crate::rt::Lateness::is_miss`]).
    pub deadline_misses: u64,
    /// The largest lateness (s).
    pub max_tick_lateness_s: f64,
    /// dGPS messages dropped by the gate (stale, duplicate, jump, invalid).
    pub dgps_dropped: u64,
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
    // Every time the loop waits for, as a tick index (see super::ticks).
    let rate = plan.rates.tick_rate_hz;
    let fault_ticks: Vec<u64> = faults.iter().map(|f| due_tick(f.at_s, rate)).collect();
    let run_end_tick = ending_tick(0, 0.0, run_s, rate);
    // The stop's: the platform at rest (end of the motion) and the end of the hold at rest.
    let mut stop_ticks: Option<(u64, u64)> = None;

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
        while next_fault < faults.len() && fault_ticks[next_fault] <= tick {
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
                    Some(parts.filter.step(Some(dz), fb.acc1_mps2, fb.acc2_mps2))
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
                fb.acc1_mps2,
                fb.acc2_mps2,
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
            } else if tick >= run_end_tick {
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
            mode,
            lateness,
        });
        logger.sample(&row);

        // Mode changes take effect from the next row.
        if let Some(s) = stop.as_mut() {
            let (at_rest_tick, end_tick) = *stop_ticks.get_or_insert_with(|| {
                let at_rest = ending_tick(tick, s.start_t_s, s.motion_s(), rate);
                let hold_s = s.motion_s() + plan.safety.stopped_hold_s;
                (at_rest, ending_tick(tick, s.start_t_s, hold_s, rate))
            });
            if mode == Mode::Run {
                mode = Mode::Stopping;
                logger.event(t_s, EventKind::Mode, EventDetail::Mode(mode));
            }
            if mode == Mode::Stopping && tick >= at_rest_tick {
                mode = Mode::Stopped;
                logger.event(t_end, EventKind::Mode, EventDetail::Mode(mode));
                // The platform is at rest: the reel holds from the next tick.
                s.hold(readings.reel.length_m);
            }
            if mode == Mode::Stopped && tick >= end_tick {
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
        deadline_misses: parts.backend.clock().misses(),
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
