//! The safety supervisor: checks every tick's measurements against the `[safety]` limits.
//!
//! - Measured tension above `tension_limit_n` → the reel pays out at `payout_voltage_v`
//!   (overriding the controller, also while stopping) until the tension falls below 90 % of the
//!   limit; each activation and clearance is an event.
//! - Measured tension above `tension_stop_n`, paid-out length outside
//!   [`min_length_m`, `max_length_m`], spool line speed above `max_spool_speed_mps`, relative
//!   position older than `relative_position_max_age_s` (only when the controller uses it), a spool
//!   drive fault → a controlled stop with that [`StopReason`]. The runner adds plant divergence,
//!   a lost device, an unreachable pose and signals.
//!
//! Units: N, m, m/s, s. The supervisor only decides; the runner ramps to neutral and, by
//! [`StopReason::relative_position_valid`], keeps the controller in charge of the reel
//! ([`StopReel::Controller`]) or holds its length ([`StopReel::Hold`]).

use serde::Serialize;

use super::spec::SafetyConfig;
use crate::psr::PsrError;

/// A value serialised as its Display text.
fn as_text<S: serde::Serializer>(v: &impl std::fmt::Display, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(v)
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "code", rename_all = "kebab-case")]
pub enum StopReason {
    /// The profile (or the requested duration) ran to its end.
    Completed,
    /// The measured tension exceeded the stop limit.
    TensionLimit {
        /// Measured tension (N).
        tension_n: f64,
        /// The limit (N).
        limit_n: f64,
    },
    /// The paid-out length left its allowed range.
    LengthOutOfRange {
        /// Measured length (m).
        length_m: f64,
        /// Minimum (m).
        min_m: f64,
        /// Maximum (m).
        max_m: f64,
    },
    /// The spool turned faster than allowed.
    SpoolOverSpeed {
        /// Measured line speed (m/s).
        speed_mps: f64,
        /// The limit (m/s).
        limit_mps: f64,
    },
    /// The relative position was older than its allowed age.
    StaleRelativePosition {
        /// Its age (s).
        age_s: f64,
        /// The allowed age (s).
        max_age_s: f64,
    },
    /// A drive reported a fault (CiA 402 Fault) or was lost (heartbeat, garbage, reboot).
    DriveFault,
    /// The simulated plant diverged (it cannot be stepped on).
    PlantDiverged {
        /// What the plant said.
        reason: String,
    },
    /// A device was lost during the run (its watchdog expired) or did not come up before tick 0
    /// (hardware backend): the run ends at once.
    DeviceLost {
        /// The stream (`surrogate`, `imu1`, `imu2`, `can`, `receivers`).
        stream: String,
        /// Why.
        reason: String,
    },
    /// The platform could not be driven (a pose became unreachable mid-run, or not even the
    /// first pose was reachable: nothing moved).
    Unreachable {
        /// What the kinematics said (typed; text only in the Display).
        #[serde(serialize_with = "as_text")]
        error: PsrError,
    },
    /// SIGINT, SIGTERM or SIGHUP.
    Interrupted,
}

/// What the reel does in a controlled stop (DESIGN.md, Safety).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReel {
    /// The relative position is still valid: the run's own controller stays in charge while the
    /// platform ramps to neutral (catenary: the reference length of the live Δ; taut: its torque);
    /// the reel holds only once the platform is at rest.
    Controller,
    /// The relative position is lost (or the drive failed): the reel holds this paid-out length
    /// (m), paying out above the pay-out tension, while the platform ramps to neutral.
    Hold {
        /// The length held (m).
        length_m: f64,
    },
}

impl StopReason {
    /// A short label for summaries: `completed`, `fault`, `interrupted`.
    pub fn outcome(&self) -> &'static str {
        match self {
            StopReason::Completed => "completed",
            StopReason::Interrupted => "interrupted",
            _ => "fault",
        }
    }

    /// Whether the relative position Δ is still valid when the run stops for this reason, so
    /// that the run's controller can stay in charge of the reel during the ramp to neutral:
    /// false for a stale relative position (watchdog), a drive fault and a plant divergence,
    /// true for the rest (completed, a signal, a limit, an unreachable pose).
    pub fn relative_position_valid(&self) -> bool {
        !matches!(
            self,
            StopReason::StaleRelativePosition { .. }
                | StopReason::DriveFault
                | StopReason::PlantDiverged { .. }
                | StopReason::DeviceLost { .. }
        )
    }

    /// A stable machine-readable code of the reason.
    pub fn code(&self) -> &'static str {
        match self {
            StopReason::Completed => "completed",
            StopReason::TensionLimit { .. } => "tension-limit",
            StopReason::LengthOutOfRange { .. } => "length-out-of-range",
            StopReason::SpoolOverSpeed { .. } => "spool-over-speed",
            StopReason::StaleRelativePosition { .. } => "stale-relative-position",
            StopReason::DriveFault => "drive-fault",
            StopReason::PlantDiverged { .. } => "plant-diverged",
            StopReason::DeviceLost { .. } => "device-lost",
            StopReason::Unreachable { .. } => "unreachable",
            StopReason::Interrupted => "interrupted",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Completed => write!(f, "completed"),
            StopReason::TensionLimit { tension_n, limit_n } => write!(
                f,
                "tension-limit: measured tension {tension_n:.2} N above the stop limit {limit_n} N"
            ),
            StopReason::LengthOutOfRange {
                length_m,
                min_m,
                max_m,
            } => write!(
                f,
                "length-out-of-range: paid-out length {length_m:.3} m outside [{min_m} m; {max_m} m]"
            ),
            StopReason::SpoolOverSpeed {
                speed_mps,
                limit_mps,
            } => write!(
                f,
                "spool-over-speed: line speed {speed_mps:.3} m/s above {limit_mps} m/s"
            ),
            StopReason::StaleRelativePosition { age_s, max_age_s } => write!(
                f,
                "stale-relative-position: relative position {age_s:.3} s old (allowed {max_age_s} s)"
            ),
            StopReason::DriveFault => write!(
                f,
                "drive-fault: a drive reported a fault or was lost (see the fault event before)"
            ),
            StopReason::PlantDiverged { reason } => write!(f, "plant-diverged: {reason}"),
            StopReason::DeviceLost { reason, .. } => write!(f, "device-lost: {reason}"),
            StopReason::Unreachable { error } => write!(f, "unreachable: {error}"),
            StopReason::Interrupted => write!(f, "interrupted: SIGINT, SIGTERM or SIGHUP"),
        }
    }
}

/// The limits that can become active without stopping the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum LimitKind {
    /// Tension above `tension_limit_n`: paying out.
    TensionPayOut,
}

impl LimitKind {
    /// The label in events.
    pub fn as_str(self) -> &'static str {
        match self {
            LimitKind::TensionPayOut => "tension-pay-out",
        }
    }
}

/// One tick's measurements the supervisor looks at.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SafetyInputs {
    /// Measured tension at the UAV (N), if a sample arrived (else the last one is kept).
    pub tension_n: Option<f64>,
    /// Paid-out length (m).
    pub length_m: f64,
    /// Spool line speed (m/s, > 0 paying out).
    pub spool_speed_mps: f64,
    /// Age of the relative position the controller uses (s); `None` when it uses none.
    pub relative_position_age_s: Option<f64>,
    /// The spool drive's fault flag.
    pub drive_fault: bool,
}

/// The supervisor's answer for one tick.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SafetyVerdict {
    /// Stop the run for this reason (the most severe one this tick).
    pub stop: Option<StopReason>,
    /// The relative position is lost or the drive failed this tick (a reason whose
    /// [`StopReason::relative_position_valid`] is false), whatever more severe reason `stop`
    /// names: a stop in progress must hand the reel to the hold on it.
    pub position_lost: Option<StopReason>,
    /// Override the spool command: pay out.
    pub pay_out: bool,
    /// The pay-out limit changed this tick: (active, measured tension).
    pub pay_out_changed: Option<(bool, f64)>,
}

/// The supervisor's state.
#[derive(Debug, Clone)]
pub struct Supervisor {
    limits: SafetyConfig,
    last_tension_n: Option<f64>,
    paying_out: bool,
}

impl Supervisor {
    /// A supervisor with these limits.
    pub fn new(limits: &SafetyConfig) -> Self {
        Supervisor {
            limits: *limits,
            last_tension_n: None,
            paying_out: false,
        }
    }

    /// The limits.
    pub fn limits(&self) -> &SafetyConfig {
        &self.limits
    }

    /// Checks one tick. Stop reasons are checked in order of severity: drive fault, tension,
    /// length, speed, stale relative position.
    pub fn check(&mut self, input: &SafetyInputs) -> SafetyVerdict {
        let l = &self.limits;
        if let Some(t) = input.tension_n.filter(|t| t.is_finite()) {
            self.last_tension_n = Some(t);
        }
        let mut verdict = SafetyVerdict::default();
        if let Some(t) = self.last_tension_n {
            let now = if self.paying_out {
                t > 0.9 * l.tension_limit_n
            } else {
                t > l.tension_limit_n
            };
            if now != self.paying_out {
                verdict.pay_out_changed = Some((now, t));
                self.paying_out = now;
            }
        }
        verdict.pay_out = self.paying_out;
        verdict.stop = self.stop_reason(input);
        verdict.position_lost = self.position_lost(input);
        verdict
    }

    /// A drive fault or a stale relative position this tick, whatever else is wrong.
    fn position_lost(&self, input: &SafetyInputs) -> Option<StopReason> {
        if input.drive_fault {
            return Some(StopReason::DriveFault);
        }
        self.stale(input)
    }

    /// A relative position older than the limit (only when the controller uses it).
    fn stale(&self, input: &SafetyInputs) -> Option<StopReason> {
        let max_age_s = self.limits.relative_position_max_age_s;
        match input.relative_position_age_s {
            Some(age) if age.is_nan() || age > max_age_s => {
                Some(StopReason::StaleRelativePosition {
                    age_s: age,
                    max_age_s,
                })
            }
            _ => None,
        }
    }

    fn stop_reason(&self, input: &SafetyInputs) -> Option<StopReason> {
        let l = &self.limits;
        if input.drive_fault {
            return Some(StopReason::DriveFault);
        }
        if let Some(t) = self.last_tension_n.filter(|&t| t > l.tension_stop_n) {
            return Some(StopReason::TensionLimit {
                tension_n: t,
                limit_n: l.tension_stop_n,
            });
        }
        let length = input.length_m;
        if !(length >= l.min_length_m && length <= l.max_length_m) {
            return Some(StopReason::LengthOutOfRange {
                length_m: length,
                min_m: l.min_length_m,
                max_m: l.max_length_m,
            });
        }
        let speed = input.spool_speed_mps.abs();
        if speed.is_nan() || speed > l.max_spool_speed_mps {
            return Some(StopReason::SpoolOverSpeed {
                speed_mps: speed,
                limit_mps: l.max_spool_speed_mps,
            });
        }
        self.stale(input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok_inputs() -> SafetyInputs {
        SafetyInputs {
            tension_n: Some(2.4),
            length_m: 6.0,
            spool_speed_mps: 0.3,
            relative_position_age_s: Some(0.01),
            drive_fault: false,
        }
    }

    /// Regression (review of issue #8): a stop for a limit that is still exceeded hid a stale
    /// relative position (only the most severe reason was reported), so a stop in progress kept
    /// the controller on a frozen Δ. The loss is now reported on its own.
    #[test]
    fn a_lost_position_is_reported_beside_a_more_severe_limit() {
        let limits = SafetyConfig::default();
        let mut sup = Supervisor::new(&limits);
        let input = SafetyInputs {
            length_m: limits.max_length_m + 1.0,
            relative_position_age_s: Some(limits.relative_position_max_age_s + 1.0),
            ..ok_inputs()
        };
        let v = sup.check(&input);
        assert!(
            matches!(v.stop, Some(StopReason::LengthOutOfRange { .. })),
            "{v:?}"
        );
        assert!(
            matches!(
                v.position_lost,
                Some(StopReason::StaleRelativePosition { .. })
            ),
            "{v:?}"
        );
        assert_eq!(sup.check(&ok_inputs()).position_lost, None);
    }

    #[test]
    fn nominal_inputs_pass() {
        let mut s = Supervisor::new(&SafetyConfig::default());
        let v = s.check(&ok_inputs());
        assert_eq!(v, SafetyVerdict::default());
    }

    #[test]
    fn tension_pays_out_with_hysteresis_then_stops() {
        let cfg = SafetyConfig {
            tension_limit_n: 10.0,
            tension_stop_n: 20.0,
            ..SafetyConfig::default()
        };
        let mut s = Supervisor::new(&cfg);
        let at = |s: &mut Supervisor, t: f64| {
            s.check(&SafetyInputs {
                tension_n: Some(t),
                ..ok_inputs()
            })
        };
        let v = at(&mut s, 11.0);
        assert!(v.pay_out && v.pay_out_changed == Some((true, 11.0)) && v.stop.is_none());
        let v = at(&mut s, 9.5);
        assert!(
            v.pay_out && v.pay_out_changed.is_none(),
            "hysteresis holds at 95 %"
        );
        // A tick without a tension sample keeps the last one.
        let v = s.check(&SafetyInputs {
            tension_n: None,
            ..ok_inputs()
        });
        assert!(v.pay_out);
        let v = at(&mut s, 8.0);
        assert!(!v.pay_out && v.pay_out_changed == Some((false, 8.0)));
        let v = at(&mut s, 25.0);
        assert_eq!(v.stop.as_ref().map(StopReason::code), Some("tension-limit"));
    }

    #[test]
    fn each_limit_names_its_reason() {
        let mut s = Supervisor::new(&SafetyConfig::default());
        let cases = [
            (
                SafetyInputs {
                    length_m: 0.1,
                    ..ok_inputs()
                },
                "length-out-of-range",
            ),
            (
                SafetyInputs {
                    length_m: f64::NAN,
                    ..ok_inputs()
                },
                "length-out-of-range",
            ),
            (
                SafetyInputs {
                    spool_speed_mps: -2.0,
                    ..ok_inputs()
                },
                "spool-over-speed",
            ),
            (
                SafetyInputs {
                    relative_position_age_s: Some(5.0),
                    ..ok_inputs()
                },
                "stale-relative-position",
            ),
            (
                SafetyInputs {
                    drive_fault: true,
                    ..ok_inputs()
                },
                "drive-fault",
            ),
        ];
        for (input, code) in cases {
            let v = s.check(&input);
            assert_eq!(
                v.stop.as_ref().map(StopReason::code),
                Some(code),
                "{input:?}"
            );
            assert_eq!(v.stop.unwrap().outcome(), "fault");
        }
        let v = s.check(&SafetyInputs {
            relative_position_age_s: None,
            ..ok_inputs()
        });
        assert!(v.stop.is_none());
    }

    #[test]
    fn reasons_print_without_commas() {
        let r = StopReason::LengthOutOfRange {
            length_m: 0.1,
            min_m: 0.5,
            max_m: 95.0,
        };
        assert!(!r.to_string().contains(','), "{r}");
        assert_eq!(StopReason::Completed.outcome(), "completed");
        assert_eq!(StopReason::Interrupted.outcome(), "interrupted");
    }
}
