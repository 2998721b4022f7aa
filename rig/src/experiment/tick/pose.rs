//! Pose sequencer: the platform's commanded pose each tick and its inverse kinematics.
//!
//! Input: the tick's start `t_s` (s) and the stop, if one has begun. Output: a [`PoseStep`]: the
//! commanded pose (heave m, pitch and roll rad, platform frame), its velocity (per axis, per s:
//! the difference to the previous tick's pose over the tick period; zero on the first tick), the
//! slider geometry, and the kinematics' error when the pose is out of reach.
//!
//! The pose: the initial cosine ramp from neutral to the profile's first pose (`ramp_in_s`),
//! then the profile at `t_s − ramp_in_s`; in a stop, the stop's motion
//! ([`StopState::pose_at`]). An unreachable pose keeps the last good geometry (the sliders hold
//! where they were); before any pose was reachable there is none (nothing moves).

use crate::experiment::runner::LoopPlan;
use crate::experiment::seams::{IkGeometry, Kinematics, PlatformTarget};
use crate::experiment::stop::{PoseRange, StopMotion, StopState, blend, cosine, profile_pose};
use crate::profile::Profile;
use crate::psr::PsrError;

/// One tick's commanded pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseStep {
    /// The commanded pose.
    pub pose: PlatformTarget,
    /// Its velocity (per axis, per s).
    pub velocity: PlatformTarget,
    /// The last good geometry (this pose's when it is reachable); `None` before any pose was.
    pub geometry: Option<IkGeometry>,
    /// Why this pose is out of reach.
    pub unreachable: Option<PsrError>,
}

/// The pose sequencer's state.
pub struct PoseSequencer<'a> {
    kinematics: &'a mut dyn Kinematics,
    profile: &'a Profile,
    profile_t0_s: f64,
    ramp_in_s: f64,
    first_pose: PlatformTarget,
    dt_s: f64,
    range: PoseRange,
    previous: Option<PlatformTarget>,
    geometry: Option<IkGeometry>,
}

impl<'a> PoseSequencer<'a> {
    /// The sequencer of `plan`'s profile and ramp-in, through `kinematics`.
    pub fn new(kinematics: &'a mut dyn Kinematics, plan: &LoopPlan<'a>) -> Self {
        let first = plan.profile.samples.first().copied();
        PoseSequencer {
            kinematics,
            profile: plan.profile,
            profile_t0_s: first.map_or(0.0, |s| s.t_s),
            ramp_in_s: plan.ramp_in_s,
            first_pose: first.map_or(PlatformTarget::default(), |s| PlatformTarget {
                heave_m: s.heave_m,
                pitch_rad: s.pitch_rad,
                roll_rad: s.roll_rad,
            }),
            dt_s: plan.rates.tick_period_s(),
            range: PoseRange::of(plan.profile),
            previous: None,
            geometry: None,
        }
    }

    /// The commanded pose at `t_s` (no state changes).
    pub(crate) fn pose_at(&self, t_s: f64, stop: Option<&StopState>) -> PlatformTarget {
        match stop {
            None if t_s < self.ramp_in_s => blend(
                &PlatformTarget::default(),
                &self.first_pose,
                cosine(t_s / self.ramp_in_s),
            ),
            None => profile_pose(self.profile, self.profile_t0_s + t_s - self.ramp_in_s),
            Some(s) => s.pose_at(t_s - s.start_t_s),
        }
    }

    /// The tick at `t_s`: its pose, velocity and geometry.
    pub(crate) fn next(&mut self, t_s: f64, stop: Option<&StopState>) -> PoseStep {
        let pose = self.pose_at(t_s, stop);
        let dt = self.dt_s;
        let velocity = self
            .previous
            .map_or(PlatformTarget::default(), |p| PlatformTarget {
                heave_m: (pose.heave_m - p.heave_m) / dt,
                pitch_rad: (pose.pitch_rad - p.pitch_rad) / dt,
                roll_rad: (pose.roll_rad - p.roll_rad) / dt,
            });
        self.previous = Some(pose);
        let unreachable = match self.kinematics.inverse(&pose) {
            Ok(g) => {
                self.geometry = Some(g);
                None
            }
            Err(error) => Some(error),
        };
        PoseStep {
            pose,
            velocity,
            geometry: self.geometry,
            unreachable,
        }
    }

    /// The motion a stop begins from at `step` (its pose and velocity, inside the profile's
    /// range).
    pub(crate) fn motion(&self, step: &PoseStep) -> StopMotion<'_> {
        StopMotion {
            pose: step.pose,
            velocity: step.velocity,
            range: &self.range,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::spec::{FeedbackKind, RatesConfig, SafetyConfig};
    use crate::experiment::supervisor::{StopReason, StopReel};
    use crate::profile::ProfileSample;

    /// Reaches heave up to 1 m; the sliders are the heave.
    struct Heave;
    impl Kinematics for Heave {
        fn inverse(&mut self, p: &PlatformTarget) -> Result<IkGeometry, PsrError> {
            if p.heave_m > 1.0 {
                return Err(PsrError::Limit(crate::psr::Violation {
                    leg: 1,
                    kind: crate::psr::LimitKind::TravelMax,
                    value: p.heave_m,
                    bound: 1.0,
                }));
            }
            Ok(IkGeometry {
                sliders_m: [p.heave_m; 3],
                ..IkGeometry::default()
            })
        }
    }

    /// Heave from `h0` rising 0.5 m/s, samples every 0.1 s over 10 s.
    fn profile(h0: f64) -> Profile {
        let samples = (0..=100)
            .map(|i| {
                let t = i as f64 * 0.1;
                ProfileSample {
                    t_s: t,
                    heave_m: h0 + 0.5 * t,
                    pitch_rad: 0.0,
                    roll_rad: 0.0,
                }
            })
            .collect();
        Profile {
            metadata: vec![],
            samples,
        }
    }

    fn plan(profile: &Profile, ramp_in_s: f64) -> LoopPlan<'_> {
        LoopPlan {
            profile,
            ramp_in_s,
            profile_s: 10.0,
            rates: RatesConfig::default(),
            safety: SafetyConfig::default(),
            faults: &[],
            feedback: FeedbackKind::Mocap,
            uses_relative_position: true,
            gravity_mps2: 9.81,
        }
    }

    #[test]
    fn the_ramp_in_leads_to_the_profile_and_the_velocity_is_the_difference() {
        let p = profile(0.2);
        let mut k = Heave;
        let mut s = PoseSequencer::new(&mut k, &plan(&p, 2.0));
        let first = s.next(0.0, None);
        assert_eq!(first.pose, PlatformTarget::default());
        assert_eq!(
            first.velocity,
            PlatformTarget::default(),
            "no previous pose"
        );
        // Half way through the cosine ramp: half of the first pose.
        assert!((s.pose_at(1.0, None).heave_m - 0.1).abs() < 1e-12);
        // After the ramp: the profile from its start (0.2 + 0.5 · 1 s at t = 3 s).
        assert!((s.pose_at(3.0, None).heave_m - 0.7).abs() < 1e-12);
        let a = s.next(3.0, None);
        let b = s.next(3.01, None);
        assert_eq!(b.geometry.map(|g| g.sliders_m[0]), Some(b.pose.heave_m));
        let v = (b.pose.heave_m - a.pose.heave_m) / 0.01;
        assert!((b.velocity.heave_m - v).abs() < 1e-12 && (v - 0.5).abs() < 1e-6);
    }

    #[test]
    fn an_unreachable_pose_keeps_the_last_good_geometry() {
        let p = profile(0.0);
        let mut k = Heave;
        let mut s = PoseSequencer::new(&mut k, &plan(&p, 0.0));
        let good = s.next(1.0, None);
        assert!(good.unreachable.is_none());
        // 0.5 m/s · 2.5 s = 1.25 m: out of reach.
        let bad = s.next(2.5, None);
        assert!(matches!(bad.unreachable, Some(PsrError::Limit(_))));
        assert_eq!(bad.geometry, good.geometry);
        assert!((bad.pose.heave_m - 1.25).abs() < 1e-12);
    }

    #[test]
    fn an_unreachable_first_pose_has_no_geometry() {
        let p = profile(1.5);
        let mut k = Heave;
        let mut s = PoseSequencer::new(&mut k, &plan(&p, 0.0));
        let step = s.next(0.0, None);
        assert!(step.geometry.is_none() && step.unreachable.is_some());
    }

    #[test]
    fn in_a_stop_the_pose_is_the_stops_motion() {
        let p = profile(0.0);
        let mut k = Heave;
        let mut s = PoseSequencer::new(&mut k, &plan(&p, 0.0));
        let stop = StopState {
            reason: StopReason::Completed,
            start_t_s: 4.0,
            from: PlatformTarget {
                heave_m: 0.8,
                ..PlatformTarget::default()
            },
            velocity: PlatformTarget::default(),
            decel_s: 0.0,
            ramp_s: 2.0,
            reel: StopReel::Controller,
        };
        assert!((s.pose_at(5.0, Some(&stop)).heave_m - 0.4).abs() < 1e-12);
        let step = s.next(6.0, Some(&stop));
        assert_eq!(step.pose, PlatformTarget::default());
        let motion = s.motion(&step);
        assert_eq!(motion.pose, step.pose);
        assert_eq!(motion.range.max.heave_m, 5.0);
    }
}
