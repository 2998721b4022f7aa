//! The tick loop: lock step or real time on a [`crate::rt::RunClock`], one tick per `1/tick_rate_hz` (100 Hz
//! by default).
//!
//! Tick `k` starts at `t_s = k·dt` (the row's `t_s`). The loop body is a list of calls to the
//! stages of [`super::tick`], each owning its state; in order:
//! 1. wait for the clock (lateness logged), start any injected fault due at `t_s`
//!    ([`super::tick::faults`]);
//! 2. the commanded pose ([`super::tick::pose`]): the initial ramp from neutral (cosine, `ramp_in_s`), then the profile at
//!    `t_s − ramp_in_s`; while stopping, from the last commanded pose and velocity, a linear
//!    deceleration to rest ([`STOP_DECEL_S`] at most) then a cosine ramp to neutral;
//! 3. inverse kinematics → slider setpoints; the spool command decided in the previous tick;
//! 4. lock step: `plant.step(dt)` with this tick's setpoints and the last spool command; then
//!    `backend.read`: readings and truth are those at the END of the tick (`t_s + dt`) (a
//!    real-time backend only receives here);
//! 5. estimation ([`super::tick::estimation`]): feedback (see [`super::feedback`]) → Kalman
//!    filter (every tick), first-order hold;
//! 6. the reel controller every `tick_rate_hz / controller_rate_hz` ticks (50 Hz), in run mode
//!    ([`super::tick::control`]);
//! 7. the safety supervisor; the stop sequencer ([`super::tick::stopping`]: the stop flag
//!    (SIGINT/SIGTERM/SIGHUP), a limit, the run's end; the reel in a controlled stop, below);
//!    the tension pay-out overrides every spool command; the tick's final command to
//!    `backend.actuate` (a real-time backend sends it now);
//! 8. the row to the logger (its theory columns, against the truth or the latest MoCap Δ where
//!    there is none, are solved on the logger thread: [`super::row`]), the mode changes, the
//!    tick's events ([`super::tick::sink`]), progress.
//!
//! The early exits are explicit in the loop: a lost device at start-up, not even the first pose
//! reachable, a plant divergence, a lost device while reading (and, after the tick's row, while
//! actuating).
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

use super::feedback::FeedbackSetup;
use super::logger::{EventDetail, EventKind, Logger};
use super::row::RowInputs;
use super::sample::Mode;
use super::seams::{
    Actuation, AltitudeFilter, Backend, DgpsGateCheck, HoldEstimate, Kinematics, Readings,
    SpoolController,
};
use super::spec::{FaultSpec, FeedbackKind, RatesConfig, SafetyConfig};
use super::supervisor::{LimitKind, SafetyInputs, StopReason, Supervisor};
use super::tick::control::Control;
use super::tick::estimation::{Estimate, Estimation};
use super::tick::faults::{FaultSchedule, inject};
use super::tick::pose::PoseSequencer;
use super::tick::sink::{Sink, notes};
use super::tick::stopping::StopSequencer;
use super::tick::{TickEvents, TickTime};
use crate::profile::Profile;

pub use super::stop::{HOLD_KD_V_PER_MPS, HOLD_KP_V_PER_M, HOLD_MAX_V, STOP_DECEL_S, stop_reel};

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
    let rate = plan.rates.tick_rate_hz;
    let dt = plan.rates.tick_period_s();
    let total_ticks = ((plan.ramp_in_s + plan.profile_s + plan.safety.stopped_hold_s) / dt)
        .ceil()
        .max(1.0);
    let backend = parts.backend;
    let mut faults = FaultSchedule::new(plan.faults, rate);
    let mut poses = PoseSequencer::new(parts.kinematics, plan);
    let setup = feedback_setup(plan);
    let mut estimation = Estimation::new(&setup, parts.filter, parts.gate, parts.hold);
    let divider = plan.rates.controller_divider();
    let mut control = Control::new(parts.controller, divider, plan.uses_relative_position);
    let mut supervisor = Supervisor::new(&plan.safety);
    let mut stopper = StopSequencer::new(plan);
    let mut sink = Sink::new(logger);
    let mut events = TickEvents::with_capacity(64);
    let mut readings = Readings {
        dgps: Vec::with_capacity(16),
        ..Readings::default()
    };
    let mut max_late = 0.0_f64;
    let mut tick: u64 = 0;

    // Real time: links open and devices come up before tick 0 (the clock starts at tick 0).
    let mut halt = backend.start().err().map(|e| device_lost(&e));
    notes(backend, 0.0, &mut events);
    sink.flush(&mut events);
    sink.event(0.0, EventKind::Mode, EventDetail::Mode(Mode::Run));
    while halt.is_none() {
        let at = TickTime::of(tick, rate);
        let lateness = backend.clock().wait_for_tick(tick, dt);
        max_late = max_late.max(lateness);
        for f in faults.due(tick) {
            inject(f, at.start_s, backend.fault_injection(), &mut events);
        }
        let mut step = poses.next(at.start_s, stopper.state());
        if let Some(error) = step.unreachable.take() {
            // The reel's length as last read (the previous tick's).
            let length_m = readings.reel.length_m;
            let motion = poses.motion(&step);
            stopper.unreachable(at.start_s, error, &motion, length_m, &mut events);
        }
        // Not even the first pose is reachable: nothing moves.
        let Some(geometry) = step.geometry else { break };
        // Lock step: the plant moves over the tick under this tick's setpoints and the spool
        // command sent at the end of the last tick.
        if let Some(plant) = backend.stepped()
            && let Err(e) = plant.step(dt, &geometry.sliders_m)
        {
            halt = Some(StopReason::PlantDiverged {
                reason: e.to_string(),
            });
            break;
        }
        readings.clear();
        let read = backend.read(&mut readings);
        notes(backend, at.start_s, &mut events);
        if let Err(e) = read {
            halt = Some(device_lost(&e));
            break;
        }
        let truth = backend.truth();
        let e: Estimate = estimation.step(&at, &readings, &geometry, &mut events);
        let in_charge = stopper.controller_in_charge();
        control.step(tick, in_charge, e.control_in.as_ref(), &readings);
        let verdict = supervisor.check(&safety_inputs(plan, &e, &readings));
        if let Some((active, value)) = verdict.pay_out_changed {
            let detail = EventDetail::Limit(LimitKind::TensionPayOut, active, value);
            events.push(at.start_s, EventKind::Limit, detail);
        }
        let interrupted = stop_flag.load(Ordering::Relaxed);
        let motion = poses.motion(&step);
        let length_m = readings.reel.length_m;
        stopper.check(&at, interrupted, &verdict, &motion, length_m, &mut events);
        let have_feedback = e.control_in.is_some();
        if let Some(hold) =
            stopper.reel(at.start_s, &verdict, have_feedback, &readings, &mut events)
        {
            control.hold(hold);
        }
        if verdict.pay_out {
            control.pay_out(plan.safety.payout_voltage_v);
        }
        // Real time: the final command goes out now, not at the next tick.
        let actuated = backend.actuate(&Actuation {
            slider_setpoints_m: geometry.sliders_m,
            spool: control.demand(),
        });
        notes(backend, at.start_s, &mut events);
        if let Err(e) = actuated {
            halt = Some(device_lost(&e));
        }
        sink.row(RowInputs {
            t_s: at.start_s,
            pose: &step.pose,
            geometry: &geometry,
            readings: &readings,
            truth: truth.as_ref(),
            mocap_reference: e.mocap_reference,
            fb: &e.fb,
            est: e.est.as_ref(),
            foh: e.foh,
            control_in: e.control_in.as_ref(),
            report: control.report(),
            mode: stopper.mode(),
            lateness,
        });
        // Mode changes take effect from the next row.
        let ended = stopper.end_of_tick(&at, readings.reel.length_m, &mut events);
        sink.flush(&mut events);
        tick += 1;
        if ended {
            break;
        }
        if tick.is_multiple_of(256) {
            progress((tick as f64 / total_ticks).min(1.0));
        }
    }
    // An early exit leaves its tick's events in the buffer.
    sink.flush(&mut events);
    progress(1.0);
    // Every way out of the loop halts or has begun a stop (an unreachable first pose begins one
    // before the loop breaks), so the fallback is not taken.
    let stop_reason = halt
        .or_else(|| stopper.reason())
        .unwrap_or(StopReason::Completed);
    let t_final = tick as f64 / rate;
    if let StopReason::PlantDiverged { .. } | StopReason::DeviceLost { .. } = &stop_reason {
        let detail = EventDetail::Stop(stop_reason.clone());
        sink.event(t_final, EventKind::Fault, detail);
    }
    sink.event(
        t_final,
        EventKind::Stop,
        EventDetail::Stop(stop_reason.clone()),
    );
    LoopResult {
        stop: stop_reason,
        ticks: tick,
        run_time_s: t_final,
        wall_time_s: wall.elapsed().as_secs_f64(),
        deadline_misses: backend.clock().misses(),
        max_tick_lateness_s: max_late,
        dgps_dropped: estimation.dgps_dropped(),
    }
}

/// The feedback processor's setup for `plan`.
fn feedback_setup(plan: &LoopPlan<'_>) -> FeedbackSetup {
    FeedbackSetup {
        kind: plan.feedback,
        derated_rate_hz: plan.rates.derated_mocap_rate_hz,
        tick_rate_hz: plan.rates.tick_rate_hz,
        gravity_mps2: plan.gravity_mps2,
    }
}

/// What the supervisor checks this tick (the relative position's age only when the controller
/// uses it).
fn safety_inputs(plan: &LoopPlan<'_>, e: &Estimate, readings: &Readings) -> SafetyInputs {
    SafetyInputs {
        tension_n: e.fb.tension_n,
        length_m: readings.reel.length_m,
        spool_speed_mps: readings.reel.spool_speed_mps,
        relative_position_age_s: plan
            .uses_relative_position
            .then_some(e.fb.relative_position_age_s),
        drive_fault: readings.reel.drive_fault,
    }
}

/// The stop reason of a device error (typed until here; text only in the reason's Display).
fn device_lost(e: &super::seams::DeviceError) -> StopReason {
    StopReason::DeviceLost {
        stream: e.stream().to_owned(),
        reason: e.to_string(),
    }
}
