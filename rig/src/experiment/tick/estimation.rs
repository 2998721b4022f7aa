//! Estimation stage: the tick's readings → the feedback, the Kalman filter's estimate, the
//! first-order hold and the controller's inputs.
//!
//! Input: the tick ([`TickTime`]: the readings are those at its end), the [`Readings`], the
//! tick's [`IkGeometry`] (mast position and the platform's attitude for the dGPS and IMU
//! feedback, [`crate::experiment::feedback`]). Output: an [`Estimate`]; events into the tick's
//! [`TickEvents`]: the gate's `dgps_drop`s (at the message's arrival time) and, when the filter
//! refuses to start on a Δz sample, an `info` event at the tick's start (the next sample tries
//! again).
//!
//! Owns the [`FeedbackProcessor`], the filter, the gate and the hold, whether the filter has
//! started and the count of dropped dGPS messages. Units: Δ in m (world z up, Δ = UAV − reel
//! exit), Δż in m/s, times in s of run time.

use super::{TickEvents, TickTime};
use crate::experiment::feedback::{FeedbackProcessor, FeedbackSetup, TickFeedback};
use crate::experiment::logger::{EventDetail, EventKind};
use crate::experiment::seams::{
    AltitudeFilter, AltitudeState, ControlInput, DgpsGateCheck, HoldEstimate, IkGeometry, Readings,
};
use crate::frame::RelativePosition;

/// One tick's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The processed feedback (tension, MoCap Δ, dGPS and its gate, IMU, relative-position age).
    pub fb: TickFeedback,
    /// The filter's state, once it runs.
    pub est: Option<AltitudeState>,
    /// The first-order hold's Δz (m), once it has a sample.
    pub foh: Option<f64>,
    /// The controller's inputs, once the feedback has a relative position.
    pub control_in: Option<ControlInput>,
    /// The latest MoCap Δ so far (the theory's reference on hardware).
    pub mocap_reference: Option<RelativePosition>,
}

/// The estimation stage's state.
pub struct Estimation<'a> {
    feedback: FeedbackProcessor,
    filter: &'a mut dyn AltitudeFilter,
    gate: &'a mut dyn DgpsGateCheck,
    hold: &'a mut dyn HoldEstimate,
    filter_started: bool,
    mocap_reference: Option<RelativePosition>,
}

impl<'a> Estimation<'a> {
    /// The stage for `setup` over these models.
    pub fn new(
        setup: &FeedbackSetup,
        filter: &'a mut dyn AltitudeFilter,
        gate: &'a mut dyn DgpsGateCheck,
        hold: &'a mut dyn HoldEstimate,
    ) -> Self {
        Estimation {
            feedback: FeedbackProcessor::new(setup),
            filter,
            gate,
            hold,
            filter_started: false,
            mocap_reference: None,
        }
    }

    /// Whether the filter has started (at the first Δz sample it accepted).
    pub fn filter_started(&self) -> bool {
        self.filter_started
    }

    /// dGPS messages the gate dropped so far.
    pub fn dgps_dropped(&self) -> u64 {
        self.feedback.dgps_dropped()
    }

    /// One tick.
    pub fn step(
        &mut self,
        at: &TickTime,
        readings: &Readings,
        geometry: &IkGeometry,
        events: &mut TickEvents,
    ) -> Estimate {
        let fb = self
            .feedback
            .process(at, readings, geometry, &mut *self.gate, events);
        if let Some(d) = fb.mocap {
            self.mocap_reference = Some(d);
        }
        let est = self.filter_step(at.start_s, &fb, events);
        if let Some(dz) = fb.filter_sample_dz_m {
            self.hold.update(at.end_s, dz);
        }
        Estimate {
            fb,
            est,
            foh: self.hold.estimate(at.end_s),
            control_in: self.feedback.control_inputs(&fb, est.as_ref(), readings),
            mocap_reference: self.mocap_reference,
        }
    }

    /// The filter: started at its first Δz sample, then stepped every tick.
    fn filter_step(
        &mut self,
        t_s: f64,
        fb: &TickFeedback,
        events: &mut TickEvents,
    ) -> Option<AltitudeState> {
        let (acc1, acc2) = (fb.acc1_mps2, fb.acc2_mps2);
        if self.filter_started {
            return Some(self.filter.step(fb.filter_sample_dz_m, acc1, acc2));
        }
        let dz = fb.filter_sample_dz_m?;
        match self.filter.start(dz) {
            Ok(()) => {
                self.filter_started = true;
                Some(self.filter.step(Some(dz), acc1, acc2))
            }
            // Not swallowed: the event says why (the next sample tries again).
            Err(e) => {
                events.push(
                    t_s,
                    EventKind::Info,
                    EventDetail::Text(format!("filter not started at Δz = {dz} m: {e}")),
                );
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::spec::FeedbackKind;
    use crate::frame::Vector;
    use crate::msg::{DgpsSample, GateDecision, MocapSample};

    /// Refuses to start below Δz = 1 m; its estimate is the last sample and the step count.
    #[derive(Default)]
    struct Filter {
        last: f64,
        steps: u32,
    }
    impl AltitudeFilter for Filter {
        fn start(&mut self, dz: f64) -> Result<(), reel::estimate::EstimateError> {
            if dz < 1.0 {
                return Err(reel::estimate::EstimateError::InvalidParameter {
                    name: "dz",
                    value: dz,
                    reason: "below 1 m",
                });
            }
            self.last = dz;
            Ok(())
        }
        fn step(&mut self, dz: Option<f64>, _: Option<f64>, _: Option<f64>) -> AltitudeState {
            self.steps += 1;
            self.last = dz.unwrap_or(self.last);
            AltitudeState {
                dz_m: self.last,
                dz_dot_mps: f64::from(self.steps),
                ..AltitudeState::default()
            }
        }
    }

    /// Drops every message as stale.
    struct Stale;
    impl DgpsGateCheck for Stale {
        fn check(&mut self, _: f64, _: u32, _: f64) -> GateDecision {
            GateDecision::Stale
        }
    }

    /// Holds the last sample.
    #[derive(Default)]
    struct Hold(Option<f64>);
    impl HoldEstimate for Hold {
        fn update(&mut self, _: f64, dz: f64) {
            self.0 = Some(dz);
        }
        fn estimate(&self, _: f64) -> Option<f64> {
            self.0
        }
    }

    fn setup(kind: FeedbackKind) -> FeedbackSetup {
        FeedbackSetup {
            kind,
            derated_rate_hz: 4.0,
            tick_rate_hz: 100.0,
            gravity_mps2: 9.81,
        }
    }

    /// A MoCap frame captured at `t_s` with Δ = (Δr 2 m, Δz `dz_m`).
    fn mocap(dz_m: f64, t_s: f64) -> Readings {
        Readings {
            mocap: Some(MocapSample {
                capture_time_s: t_s,
                arrival_time_s: t_s,
                uav_m: Vector::new([2.0, 0.0, dz_m]),
                reel_exit_m: Vector::new([0.0, 0.0, 0.0]),
            }),
            ..Readings::default()
        }
    }

    #[test]
    fn the_filter_starts_at_the_first_sample_it_accepts_and_says_why_not() {
        let (mut f, mut g, mut h) = (Filter::default(), Stale, Hold::default());
        let mut e = Estimation::new(&setup(FeedbackKind::MocapDeratedKf), &mut f, &mut g, &mut h);
        let mut events = TickEvents::with_capacity(4);
        let geometry = IkGeometry::default();
        // Tick 0 (a de-rated sample at 0.5 m): refused, an info event at the tick's start.
        let at = TickTime::of(0, 100.0);
        let out = e.step(&at, &mocap(0.5, 0.01), &geometry, &mut events);
        assert_eq!(out.est, None);
        assert!(!e.filter_started());
        let [ev] = events.as_slice() else {
            panic!("one event")
        };
        assert_eq!((ev.t_s, ev.kind), (0.0, EventKind::Info));
        assert!(
            matches!(&ev.detail, EventDetail::Text(t) if t.starts_with("filter not started at Δz = 0.5 m"))
        );
        assert_eq!(out.foh, Some(0.5), "the hold takes the sample anyway");
        // Tick 1: no de-rated sample (next at tick 24): the filter waits.
        events.clear();
        let out = e.step(
            &TickTime::of(1, 100.0),
            &mocap(1.5, 0.02),
            &geometry,
            &mut events,
        );
        assert!(out.est.is_none() && events.as_slice().is_empty());
        // Tick 24: the sample at 1.5 m starts it; from then on it steps every tick.
        let out = e.step(
            &TickTime::of(24, 100.0),
            &mocap(1.5, 0.25),
            &geometry,
            &mut events,
        );
        assert_eq!(out.est.map(|s| s.dz_m), Some(1.5));
        assert!(e.filter_started());
        let out = e.step(
            &TickTime::of(25, 100.0),
            &Readings::default(),
            &geometry,
            &mut events,
        );
        assert_eq!(
            out.est.map(|s| s.dz_dot_mps),
            Some(2.0),
            "stepped without a sample"
        );
        assert_eq!(
            out.mocap_reference.map(|d| d.dz_m),
            Some(1.5),
            "the latest MoCap Δ stays"
        );
        let c = out.control_in.expect("the controller has its inputs");
        assert_eq!((c.dz_m, c.dr_m), (1.5, 2.0));
    }

    #[test]
    fn dropped_dgps_messages_are_counted_and_returned_as_events() {
        let (mut f, mut g, mut h) = (Filter::default(), Stale, Hold::default());
        let mut e = Estimation::new(&setup(FeedbackKind::DgpsKf), &mut f, &mut g, &mut h);
        let mut events = TickEvents::with_capacity(4);
        let mut r = Readings::default();
        for (i, t) in [0.004, 0.008].into_iter().enumerate() {
            r.dgps.push(DgpsSample {
                arrival_time_s: t,
                itow_ms: 1000 + i as u32,
                rel_ned_m: Vector::new([0.0, 0.0, -3.0]),
                valid: true,
            });
        }
        let out = e.step(
            &TickTime::of(0, 100.0),
            &r,
            &IkGeometry::default(),
            &mut events,
        );
        assert_eq!(e.dgps_dropped(), 2);
        assert_eq!(out.fb.dgps_gate, Some(GateDecision::Stale));
        let times: Vec<_> = events.as_slice().iter().map(|e| (e.t_s, e.kind)).collect();
        assert_eq!(
            times,
            [(0.004, EventKind::DgpsDrop), (0.008, EventKind::DgpsDrop)]
        );
        assert!(out.control_in.is_none() && out.est.is_none());
    }
}
