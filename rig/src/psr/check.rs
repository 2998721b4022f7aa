//! Workspace and rate checks of whole profiles.
//!
//! [`check_profile`] interpolates a profile linearly to the mechanism's setpoint rate (100 Hz by
//! default) from its first to its last sample, solves the inverse kinematics of every setpoint
//! (warm-started from the previous one), and checks each against the workspace limits; slider
//! speed is the backward difference (hₖ − hₖ₋₁)/Δt reported at tₖ, acceleration the central second
//! difference (hₖ₊₁ − 2hₖ + hₖ₋₁)/Δt² reported at tₖ. Consecutive setpoints that violate the same
//! limit on the same leg form one [`ViolationRun`] (first time, last time, first and worst value);
//! runs are listed in the order of their first setpoint.

use std::fmt;

use super::{Mechanism, PlatformTarget, Pose, PsrError};
use crate::profile::Profile;

/// Which limit a value violates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LimitKind {
    /// Slider below its lowest travel (m).
    TravelMin,
    /// Slider above its highest travel (m).
    TravelMax,
    /// S joint angle beyond its maximum (rad).
    SJointMax,
    /// R joint angle below its minimum (rad).
    RJointMin,
    /// R joint angle above its maximum (rad).
    RJointMax,
    /// Slider speed beyond the maximum (m/s).
    SpeedMax,
    /// Slider acceleration beyond the maximum (m/s²).
    AccelMax,
    /// The link cannot reach its rail: value the joint-to-rail distance, bound the link length (m).
    LinkReach,
    /// The inverse kinematics found no solution: value the residual (m), bound 0.
    NoSolution,
}

impl LimitKind {
    const ALL: [LimitKind; 9] = [
        LimitKind::TravelMin,
        LimitKind::TravelMax,
        LimitKind::SJointMax,
        LimitKind::RJointMin,
        LimitKind::RJointMax,
        LimitKind::SpeedMax,
        LimitKind::AccelMax,
        LimitKind::LinkReach,
        LimitKind::NoSolution,
    ];

    fn index(self) -> usize {
        LimitKind::ALL.iter().position(|k| *k == self).unwrap_or(0)
    }

    /// A short description: `slider travel min`, `S joint angle max`, ….
    pub fn name(self) -> &'static str {
        match self {
            LimitKind::TravelMin => "slider travel min",
            LimitKind::TravelMax => "slider travel max",
            LimitKind::SJointMax => "S joint angle max",
            LimitKind::RJointMin => "R joint angle min",
            LimitKind::RJointMax => "R joint angle max",
            LimitKind::SpeedMax => "slider speed max",
            LimitKind::AccelMax => "slider acceleration max",
            LimitKind::LinkReach => "link reach",
            LimitKind::NoSolution => "no IK solution",
        }
    }

    /// Whether values of this kind are angles (radians inside, shown in degrees).
    fn is_angle(self) -> bool {
        matches!(
            self,
            LimitKind::SJointMax | LimitKind::RJointMin | LimitKind::RJointMax
        )
    }

    fn unit(self) -> &'static str {
        match self {
            LimitKind::SpeedMax => "m/s",
            LimitKind::AccelMax => "m/s²",
            k if k.is_angle() => "°",
            _ => "m",
        }
    }
}

/// One value beyond one limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// Leg (rail, slider) number 1..=3.
    pub leg: usize,
    /// Which limit.
    pub kind: LimitKind,
    /// The value (m, rad, m/s or m/s²; for speed and acceleration the magnitude).
    pub value: f64,
    /// The limit it passes (same unit).
    pub bound: f64,
}

impl Violation {
    /// How far past the limit (≥ 0, same unit as the value).
    pub fn excess(&self) -> f64 {
        (self.value - self.bound).abs()
    }

    fn shown(&self, x: f64) -> f64 {
        if self.kind.is_angle() {
            x.to_degrees()
        } else {
            x
        }
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = self.kind.unit();
        let sep = if unit == "°" { "" } else { " " };
        match self.kind {
            LimitKind::NoSolution => write!(f, "no IK solution (residual {:.3e} m)", self.value),
            _ => write!(
                f,
                "leg {}: {}: {:.4}{sep}{unit}, {:.4}{sep}{unit} beyond the limit {:.4}{sep}{unit}",
                self.leg,
                self.kind.name(),
                self.shown(self.value),
                self.shown(self.excess()),
                self.shown(self.bound),
            ),
        }
    }
}

/// Consecutive setpoints violating the same limit on the same leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViolationRun {
    /// Time of the first setpoint of the run (s, profile time).
    pub first_t_s: f64,
    /// Time of the last setpoint of the run (s).
    pub last_t_s: f64,
    /// Setpoints in the run.
    pub count: usize,
    /// The violation at the first setpoint.
    pub first: Violation,
    /// The violation with the largest excess in the run.
    pub worst: Violation,
    /// Time of the worst violation (s).
    pub worst_t_s: f64,
}

/// The extremes over the whole checked trajectory (only setpoints with an IK solution).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    /// Lowest position per slider (m).
    pub slider_min_m: [f64; 3],
    /// Highest position per slider (m).
    pub slider_max_m: [f64; 3],
    /// Largest |speed| per slider (m/s).
    pub speed_max_mps: [f64; 3],
    /// Largest |acceleration| per slider (m/s²).
    pub accel_max_mps2: [f64; 3],
    /// Largest |parasitic x|, |y| (m) and |yaw| (rad).
    pub parasitic_max: [f64; 3],
}

impl Default for Extremes {
    fn default() -> Self {
        Extremes {
            slider_min_m: [f64::INFINITY; 3],
            slider_max_m: [f64::NEG_INFINITY; 3],
            speed_max_mps: [0.0; 3],
            accel_max_mps2: [0.0; 3],
            parasitic_max: [0.0; 3],
        }
    }
}

/// The result of [`check_profile`].
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileCheck {
    /// Setpoints checked.
    pub setpoints: usize,
    /// The setpoint rate (Hz).
    pub rate_hz: f64,
    /// Every run of violations, ordered by first time.
    pub runs: Vec<ViolationRun>,
    /// Extremes over the trajectory.
    pub extremes: Extremes,
}

impl ProfileCheck {
    /// True when no limit is violated anywhere.
    pub fn is_feasible(&self) -> bool {
        self.runs.is_empty()
    }
}

/// Collects violations into runs.
struct RunBuilder {
    runs: Vec<ViolationRun>,
    /// Per (kind, leg): index into `runs` of the open run and the setpoint index it last saw.
    open: [Option<(usize, usize)>; 27],
}

impl RunBuilder {
    fn new() -> Self {
        RunBuilder {
            runs: Vec::new(),
            open: [None; 27],
        }
    }

    fn add(&mut self, k: usize, t_s: f64, v: Violation) {
        let slot = v.kind.index() * 3 + (v.leg.clamp(1, 3) - 1);
        if let Some((run, last)) = self.open[slot]
            && last + 1 == k
        {
            let r = &mut self.runs[run];
            r.last_t_s = t_s;
            r.count += 1;
            if v.excess() > r.worst.excess() {
                r.worst = v;
                r.worst_t_s = t_s;
            }
            self.open[slot] = Some((run, k));
            return;
        }
        self.runs.push(ViolationRun {
            first_t_s: t_s,
            last_t_s: t_s,
            count: 1,
            first: v,
            worst: v,
            worst_t_s: t_s,
        });
        self.open[slot] = Some((self.runs.len() - 1, k));
    }

    /// The runs ordered by first time (stable: within a setpoint, in the order found).
    fn finish(mut self) -> Vec<ViolationRun> {
        self.runs
            .sort_by(|a, b| a.first_t_s.total_cmp(&b.first_t_s));
        self.runs
    }
}

/// Checks a whole profile against the workspace and rate limits; see the module docs.
pub fn check_profile(mech: &Mechanism, profile: &Profile) -> ProfileCheck {
    let rate_hz = mech.setpoint_rate_hz();
    let dt = 1.0 / rate_hz;
    let (Some(first), Some(_)) = (profile.samples.first(), profile.samples.last()) else {
        return ProfileCheck {
            setpoints: 0,
            rate_hz,
            runs: Vec::new(),
            extremes: Extremes::default(),
        };
    };
    let t0 = first.t_s;
    // `as usize` saturates on a huge or infinite duration; `saturating_add` keeps that from
    // overflowing (callers bound the duration first, as `rig profile check` does).
    let n = ((profile.duration_s() * rate_hz + 1e-9).floor() as usize).saturating_add(1);
    let mut runs = RunBuilder::new();
    let mut ext = Extremes::default();
    let mut sliders: Vec<Option<[f64; 3]>> = Vec::with_capacity(n.min(1 << 22));
    let mut previous: Option<Pose> = None;
    for k in 0..n {
        let t_s = t0 + k as f64 * dt;
        let Some(sample) = profile.at(t_s) else { break };
        match mech.inverse_unchecked(&PlatformTarget::from(&sample), previous.as_ref()) {
            Ok(sol) => {
                mech.for_each_workspace_violation(&sol, |v| runs.add(k, t_s, v));
                for i in 0..3 {
                    ext.slider_min_m[i] = ext.slider_min_m[i].min(sol.sliders_m[i]);
                    ext.slider_max_m[i] = ext.slider_max_m[i].max(sol.sliders_m[i]);
                }
                let p = &sol.pose;
                let par = [p.x_m.abs(), p.y_m.abs(), p.yaw_rad.abs()];
                for (worst, value) in ext.parasitic_max.iter_mut().zip(par) {
                    *worst = worst.max(value);
                }
                previous = Some(sol.pose);
                sliders.push(Some(sol.sliders_m));
            }
            Err(e) => {
                runs.add(k, t_s, failure_violation(&e));
                previous = None;
                sliders.push(None);
            }
        }
    }
    rate_violations(mech, &sliders, t0, dt, &mut runs, &mut ext);
    ProfileCheck {
        setpoints: sliders.len(),
        rate_hz,
        runs: runs.finish(),
        extremes: ext,
    }
}

/// The violation recorded for a setpoint without an IK solution.
fn failure_violation(e: &PsrError) -> Violation {
    match *e {
        PsrError::LinkCannotReach {
            leg,
            distance_m,
            link_length_m,
        } => Violation {
            leg,
            kind: LimitKind::LinkReach,
            value: distance_m,
            bound: link_length_m,
        },
        PsrError::NoConvergence { residual, .. } => Violation {
            leg: 1,
            kind: LimitKind::NoSolution,
            value: residual,
            bound: 0.0,
        },
        _ => Violation {
            leg: 1,
            kind: LimitKind::NoSolution,
            value: f64::NAN,
            bound: 0.0,
        },
    }
}

/// Speed and acceleration by finite differences, skipping setpoints without a solution.
fn rate_violations(
    mech: &Mechanism,
    sliders: &[Option<[f64; 3]>],
    t0: f64,
    dt: f64,
    runs: &mut RunBuilder,
    ext: &mut Extremes,
) {
    let lim = mech.limits();
    for k in 1..sliders.len() {
        let t_s = t0 + k as f64 * dt;
        let (Some(prev), Some(cur)) = (sliders[k - 1], sliders[k]) else {
            continue;
        };
        let next = sliders.get(k + 1).copied().flatten();
        for i in 0..3 {
            let speed = ((cur[i] - prev[i]) / dt).abs();
            ext.speed_max_mps[i] = ext.speed_max_mps[i].max(speed);
            if speed > lim.max_speed_mps {
                runs.add(
                    k,
                    t_s,
                    Violation {
                        leg: i + 1,
                        kind: LimitKind::SpeedMax,
                        value: speed,
                        bound: lim.max_speed_mps,
                    },
                );
            }
            let Some(next) = next else { continue };
            let accel = ((next[i] - 2.0 * cur[i] + prev[i]) / (dt * dt)).abs();
            ext.accel_max_mps2[i] = ext.accel_max_mps2[i].max(accel);
            if accel > lim.max_accel_mps2 {
                runs.add(
                    k,
                    t_s,
                    Violation {
                        leg: i + 1,
                        kind: LimitKind::AccelMax,
                        value: accel,
                        bound: lim.max_accel_mps2,
                    },
                );
            }
        }
    }
}
