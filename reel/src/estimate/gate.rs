//! The dGPS message gate of sec. 4.4.
//!
//! The paper's RTK dGPS missed 1.35 % of its 4 Hz messages; the message after a miss was often
//! stale (old content delivered late), and some were plainly wrong. The gate checks each message's
//! GNSS time of week (iTOW, ms) against the local clock and its Δz against the last accepted Δz.
//!
//! ## Rules, in order (the first that applies decides)
//!
//! The *anchor* is the last accepted message (its local time, iTOW and Δz). With
//! `Δt_gnss = iTOW − anchor.iTOW` (modulo one GNSS week, 604 800 000 ms, taken in
//! (−½ week, ½ week]) and `Δt_local = local_time_s − anchor.local_time_s`:
//!
//! 1. [`GateDecision::Invalid`]: `dz_m` or `local_time_s` is not finite, or iTOW ≥ one week.
//! 2. The first valid message becomes the anchor: [`GateDecision::Accepted`].
//! 3. [`GateDecision::Duplicate`]: `Δt_gnss = 0` (the GNSS time does not advance at all).
//! 4. [`GateDecision::Stale`]: `Δt_gnss < 0`, or `|Δt_gnss − Δt_local| > time_tolerance_s`
//!    (the GNSS time does not advance with the local clock: old content delivered late).
//! 5. [`GateDecision::Jump`]: `|dz_m − anchor.dz_m| > max_jump_m` (default 1 m, sec. 4.4).
//! 6. Otherwise [`GateDecision::Accepted`]; the message becomes the anchor.
//!
//! **Re-anchoring.** If the anchor itself was bad (say a stale message accepted first, or the
//! relative altitude truly moved more than `max_jump_m` during an outage), every later message
//! would be rejected forever. So after `reanchor_after` consecutive Stale or Jump rejections the
//! latest rejected message becomes the anchor (it is still rejected; the *next* message is judged
//! against it). Counted in [`GateCounters::reanchored`]. `reanchor_after = 0` disables this.
//! Duplicates and invalid messages do not count towards it and never move the anchor.

/// The gate's tolerances.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GateParams {
    /// Largest allowed disagreement between the GNSS and the local time elapsed since the anchor
    /// (s). Default 0.1 s: well under the 0.25 s message period, well over serial/USB jitter.
    pub time_tolerance_s: f64,
    /// Largest allowed change of Δz from the anchor (m). Default 1 m (sec. 4.4).
    pub max_jump_m: f64,
    /// Consecutive Stale/Jump rejections after which the latest becomes the anchor. Default 8
    /// (2 s at 4 Hz: the paper's receiver needed about 1 s to recover after a miss).
    pub reanchor_after: u32,
}

impl Default for GateParams {
    fn default() -> Self {
        GateParams {
            time_tolerance_s: 0.1,
            max_jump_m: 1.0,
            reanchor_after: 8,
        }
    }
}

/// What the gate decided about one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GateDecision {
    /// Use it.
    Accepted,
    /// Its GNSS time does not advance consistently with the local clock (or goes backwards).
    Stale,
    /// Its GNSS time equals the anchor's: the same message again.
    Duplicate,
    /// Δz changed by more than `max_jump_m` from the anchor.
    Jump,
    /// Not finite, or iTOW out of range.
    Invalid,
}

impl GateDecision {
    /// A short lower-case name for logs and CSV (`accepted`, `stale`, `duplicate`, `jump`,
    /// `invalid`).
    pub fn as_str(self) -> &'static str {
        match self {
            GateDecision::Accepted => "accepted",
            GateDecision::Stale => "stale",
            GateDecision::Duplicate => "duplicate",
            GateDecision::Jump => "jump",
            GateDecision::Invalid => "invalid",
        }
    }
}

/// How many messages the gate decided each way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GateCounters {
    /// Accepted messages.
    pub accepted: u64,
    /// Stale messages dropped.
    pub stale: u64,
    /// Duplicate messages dropped.
    pub duplicate: u64,
    /// Jumps dropped.
    pub jump: u64,
    /// Invalid messages dropped.
    pub invalid: u64,
    /// Times the anchor was moved to a rejected message (see the module docs).
    pub reanchored: u64,
}

impl GateCounters {
    /// All dropped messages.
    pub fn dropped(&self) -> u64 {
        self.stale + self.duplicate + self.jump + self.invalid
    }
}

/// GNSS week in milliseconds (iTOW wraps here).
const WEEK_MS: i64 = 604_800_000;

#[derive(Debug, Clone, Copy)]
struct Anchor {
    local_time_s: f64,
    gnss_time_ms: u32,
    dz_m: f64,
}

/// The dGPS message gate; see the module docs for the rules.
#[derive(Debug, Clone)]
pub struct DgpsGate {
    params: GateParams,
    anchor: Option<Anchor>,
    consecutive_rejections: u32,
    counters: GateCounters,
    last_decision: Option<GateDecision>,
}

impl DgpsGate {
    /// A gate with no anchor yet.
    pub fn new(params: GateParams) -> Self {
        DgpsGate {
            params,
            anchor: None,
            consecutive_rejections: 0,
            counters: GateCounters::default(),
            last_decision: None,
        }
    }

    /// Judges one message, updates the counters and returns the decision.
    pub fn check(&mut self, local_time_s: f64, gnss_time_ms: u32, dz_m: f64) -> GateDecision {
        let message = Anchor {
            local_time_s,
            gnss_time_ms,
            dz_m,
        };
        let decision = self.judge(&message);
        self.record(decision, message);
        decision
    }

    /// The counters so far.
    pub fn counters(&self) -> GateCounters {
        self.counters
    }

    /// The decision about the latest message, if any.
    pub fn last_decision(&self) -> Option<GateDecision> {
        self.last_decision
    }

    /// The parameters.
    pub fn params(&self) -> &GateParams {
        &self.params
    }

    fn judge(&self, m: &Anchor) -> GateDecision {
        if !m.dz_m.is_finite()
            || !m.local_time_s.is_finite()
            || i64::from(m.gnss_time_ms) >= WEEK_MS
        {
            return GateDecision::Invalid;
        }
        let Some(anchor) = self.anchor else {
            return GateDecision::Accepted;
        };
        let dt_gnss_ms = wrapped_difference_ms(m.gnss_time_ms, anchor.gnss_time_ms);
        if dt_gnss_ms == 0 {
            return GateDecision::Duplicate;
        }
        let dt_gnss_s = dt_gnss_ms as f64 * 1e-3;
        let dt_local_s = m.local_time_s - anchor.local_time_s;
        // Written so that a NaN tolerance rejects rather than accepts.
        let in_step = (dt_gnss_s - dt_local_s).abs() <= self.params.time_tolerance_s;
        if dt_gnss_ms < 0 || !in_step {
            return GateDecision::Stale;
        }
        let near = (m.dz_m - anchor.dz_m).abs() <= self.params.max_jump_m;
        if !near {
            return GateDecision::Jump;
        }
        GateDecision::Accepted
    }

    fn record(&mut self, decision: GateDecision, message: Anchor) {
        self.last_decision = Some(decision);
        let c = &mut self.counters;
        match decision {
            GateDecision::Accepted => {
                c.accepted += 1;
                self.anchor = Some(message);
                self.consecutive_rejections = 0;
            }
            GateDecision::Duplicate => c.duplicate += 1,
            GateDecision::Invalid => c.invalid += 1,
            GateDecision::Stale | GateDecision::Jump => {
                if decision == GateDecision::Stale {
                    c.stale += 1;
                } else {
                    c.jump += 1;
                }
                self.consecutive_rejections += 1;
                let limit = self.params.reanchor_after;
                if limit > 0 && self.consecutive_rejections >= limit {
                    self.anchor = Some(message);
                    self.consecutive_rejections = 0;
                    c.reanchored += 1;
                }
            }
        }
    }
}

/// `a − b` in ms, modulo one GNSS week, in (−½ week, ½ week].
fn wrapped_difference_ms(a: u32, b: u32) -> i64 {
    let d = (i64::from(a) - i64::from(b)).rem_euclid(WEEK_MS);
    if d > WEEK_MS / 2 { d - WEEK_MS } else { d }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gate() -> DgpsGate {
        DgpsGate::new(GateParams::default())
    }

    #[test]
    fn a_clean_4_hz_stream_is_accepted() {
        let mut g = gate();
        for k in 0..100u32 {
            let t = 10.0 + 0.25 * f64::from(k) + 0.01 * f64::from(k % 3); // jitter
            let d = g.check(t, 1_000_000 + 250 * k, 5.0 + 0.2 * f64::from(k % 2));
            assert_eq!(d, GateDecision::Accepted, "message {k}");
        }
        assert_eq!(g.counters().accepted, 100);
        assert_eq!(g.counters().dropped(), 0);
    }

    #[test]
    fn missed_then_stale_then_good() {
        let mut g = gate();
        assert_eq!(g.check(98.5, 500, 5.0), GateDecision::Accepted);
        // 98.75 missed; at 99.0 the receiver delivers the 98.75 message late.
        assert_eq!(g.check(99.0, 750, 5.1), GateDecision::Stale);
        // Same content again.
        assert_eq!(g.check(99.25, 750, 5.1), GateDecision::Stale);
        assert_eq!(g.check(99.5, 1500, 5.2), GateDecision::Accepted);
        assert_eq!(g.check(99.6, 1500, 5.2), GateDecision::Duplicate);
        assert_eq!(g.last_decision(), Some(GateDecision::Duplicate));
        assert_eq!(g.check(99.75, 1250, 5.2), GateDecision::Stale); // backwards
        assert_eq!(g.check(100.0, 2000, 7.0), GateDecision::Jump);
        assert_eq!(g.check(100.25, 2250, 5.3), GateDecision::Accepted);
        let c = g.counters();
        assert_eq!((c.accepted, c.stale, c.duplicate, c.jump), (3, 3, 1, 1));
    }

    #[test]
    fn invalid_values_are_counted() {
        let mut g = gate();
        assert_eq!(g.check(0.0, 0, f64::NAN), GateDecision::Invalid);
        assert_eq!(g.check(f64::NAN, 0, 1.0), GateDecision::Invalid);
        assert_eq!(g.check(0.0, 604_800_000, 1.0), GateDecision::Invalid);
        assert_eq!(g.counters().invalid, 3);
        assert_eq!(g.check(0.0, 0, 1.0), GateDecision::Accepted);
    }

    #[test]
    fn week_rollover_is_not_stale() {
        let mut g = gate();
        assert_eq!(g.check(0.0, 604_799_900, 1.0), GateDecision::Accepted);
        assert_eq!(g.check(0.25, 150, 1.0), GateDecision::Accepted);
    }

    #[test]
    fn reanchors_after_a_true_move_during_an_outage() {
        let mut g = DgpsGate::new(GateParams {
            reanchor_after: 3,
            ..GateParams::default()
        });
        assert_eq!(g.check(0.0, 0, 1.0), GateDecision::Accepted);
        // Outage of 10 s, altitude moved 3 m.
        for k in 0..3u32 {
            let t = 10.0 + 0.25 * f64::from(k);
            assert_eq!(g.check(t, 10_000 + 250 * k, 4.0), GateDecision::Jump);
        }
        assert_eq!(g.counters().reanchored, 1);
        assert_eq!(g.check(10.75, 10_750, 4.0), GateDecision::Accepted);
    }

    #[test]
    fn reanchoring_can_be_disabled() {
        let mut g = DgpsGate::new(GateParams {
            reanchor_after: 0,
            ..GateParams::default()
        });
        assert_eq!(g.check(0.0, 0, 1.0), GateDecision::Accepted);
        for k in 0..50u32 {
            let t = 10.0 + 0.25 * f64::from(k);
            assert_eq!(g.check(t, 10_000 + 250 * k, 4.0), GateDecision::Jump);
        }
    }
}
