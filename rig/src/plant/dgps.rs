//! The RTK dGPS message fault process of sec. 4.4.
//!
//! Every scheduled epoch is independently missed with probability `miss_probability` (the paper
//! measured 1.35 %). A miss opens a recovery of `recovery_s` during which each message is, with the
//! configured probabilities, *stale* (the last good message before the miss is repeated: same iTOW,
//! same value, so its time does not advance with the local clock), *erroneous* (the current iTOW
//! with the position displaced by a jump of `error_min_m..error_max_m` in a random direction), or
//! good. An injected burst forces stale or erroneous messages (in the same proportion) for its
//! duration. The process owns its random stream, so changing the dGPS noise does not change it.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::config::DgpsConfig;

/// One GPS week [ms]; iTOW wraps here.
pub const WEEK_MS: u32 = 604_800_000;

/// What happens to one scheduled dGPS epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DgpsOutcome {
    /// The message is sent with this epoch's iTOW and value.
    Good,
    /// No message.
    Missed,
    /// The last good message (iTOW and value) is sent again.
    Stale,
    /// The message has this epoch's iTOW and the value displaced by this jump (NED) [m].
    Erroneous([f64; 3]),
}

/// The fault process's state.
#[derive(Debug, Clone)]
pub struct DgpsFaults {
    config: DgpsConfig,
    rng: ChaCha8Rng,
    recovery_until_s: f64,
    burst_until_s: f64,
}

impl DgpsFaults {
    /// A process with its own random stream.
    pub fn new(config: &DgpsConfig, rng: ChaCha8Rng) -> DgpsFaults {
        DgpsFaults {
            config: config.clone(),
            rng,
            recovery_until_s: f64::NEG_INFINITY,
            burst_until_s: f64::NEG_INFINITY,
        }
    }

    /// Forces stale or erroneous messages until `until_s`.
    pub fn burst(&mut self, until_s: f64) {
        self.burst_until_s = self.burst_until_s.max(until_s);
    }

    /// The outcome of the epoch at `t_s` (call once per epoch, in order). Draws a fixed number of
    /// random numbers per epoch, so the stream stays aligned whatever the outcomes.
    pub fn next(&mut self, t_s: f64) -> DgpsOutcome {
        let miss: f64 = self.rng.random();
        let kind: f64 = self.rng.random();
        let jump = self.jump();
        let c = &self.config;
        if miss < c.miss_probability {
            self.recovery_until_s = self.recovery_until_s.max(t_s + c.recovery_s);
            return DgpsOutcome::Missed;
        }
        let bursting = t_s < self.burst_until_s;
        if !(bursting || t_s < self.recovery_until_s) {
            return DgpsOutcome::Good;
        }
        let faulty = c.stale_probability + c.erroneous_probability;
        let kind = if bursting && faulty > 0.0 {
            kind * faulty
        } else {
            kind
        };
        if kind < c.stale_probability || (bursting && faulty == 0.0) {
            DgpsOutcome::Stale
        } else if kind < faulty {
            DgpsOutcome::Erroneous(jump)
        } else {
            DgpsOutcome::Good
        }
    }

    fn jump(&mut self) -> [f64; 3] {
        let c = &self.config;
        let size = c.error_min_m + (c.error_max_m - c.error_min_m) * self.rng.random::<f64>();
        let cos_polar = 2.0 * self.rng.random::<f64>() - 1.0;
        let azimuth = std::f64::consts::TAU * self.rng.random::<f64>();
        let sin_polar = (1.0 - cos_polar * cos_polar).sqrt();
        [
            size * sin_polar * azimuth.cos(),
            size * sin_polar * azimuth.sin(),
            size * cos_polar,
        ]
    }
}

/// The GPS time of week [ms] at plant time `t_s`.
pub fn itow_ms(start_itow_ms: u32, t_s: f64) -> u32 {
    let ms = (t_s * 1000.0).round().max(0.0) as u64;
    ((start_itow_ms as u64 + ms) % WEEK_MS as u64) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn process(seed: u64) -> DgpsFaults {
        DgpsFaults::new(&DgpsConfig::default(), ChaCha8Rng::seed_from_u64(seed))
    }

    #[test]
    fn miss_rate_over_a_long_run_is_1_35_percent() {
        let mut p = process(7);
        let n = 200_000;
        let missed = (0..n)
            .filter(|&k| p.next(k as f64 * 0.25) == DgpsOutcome::Missed)
            .count();
        // Binomial: σ = √(n·p·(1−p)) ≈ 51.6 messages; allow 4σ.
        let expected = n as f64 * 0.0135;
        assert!(
            (missed as f64 - expected).abs() < 4.0 * 51.6,
            "{missed} vs {expected}"
        );
    }

    #[test]
    fn faults_only_follow_a_miss_within_the_recovery() {
        let mut p = process(3);
        let mut last_miss = f64::NEG_INFINITY;
        let (mut stale, mut erroneous) = (0, 0);
        for k in 0..100_000 {
            let t = k as f64 * 0.25;
            match p.next(t) {
                DgpsOutcome::Missed => last_miss = t,
                DgpsOutcome::Good => {}
                DgpsOutcome::Stale => {
                    stale += 1;
                    assert!(t - last_miss < 1.0 + 1e-9);
                }
                DgpsOutcome::Erroneous(j) => {
                    erroneous += 1;
                    assert!(t - last_miss < 1.0 + 1e-9);
                    let size = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt();
                    assert!((1.5 - 1e-9..=5.0 + 1e-9).contains(&size), "{size}");
                }
            }
        }
        // ≈ 1350 misses × 4 epochs × (0.5 stale, 0.15 erroneous).
        assert!((2000..4500).contains(&stale), "{stale}");
        assert!((500..1400).contains(&erroneous), "{erroneous}");
    }

    #[test]
    fn a_burst_is_never_good() {
        let c = DgpsConfig {
            miss_probability: 0.0,
            ..DgpsConfig::default()
        };
        let mut p = DgpsFaults::new(&c, ChaCha8Rng::seed_from_u64(1));
        assert_eq!(p.next(0.0), DgpsOutcome::Good);
        p.burst(10.0);
        for k in 1..40 {
            assert!(!matches!(
                p.next(k as f64 * 0.25),
                DgpsOutcome::Good | DgpsOutcome::Missed
            ));
        }
        assert_eq!(p.next(10.0), DgpsOutcome::Good);
    }

    #[test]
    fn itow_advances_in_milliseconds_and_wraps_weekly() {
        assert_eq!(itow_ms(1000, 0.25), 1250);
        assert_eq!(itow_ms(WEEK_MS - 100, 0.25), 150);
    }
}
