//! Twiddle tuning of the filter's standard deviations (sec. 3.2, Algorithm 1, as printed).
//!
//! The parameter vector P is the first seven sigmas, `[σz, σż, σz̈, σμ1, σμ2, σAcc1, σAcc2]`
//! ([`TUNED_SIGMAS`] of them): σdGPS stays as given (the paper fixes it at 0.01 m), since only the
//! ratios of the noise levels set the steady-state gains, so tuning all eight would leave an
//! almost free scale. The cost Q is the RMSE of the filter's Δz against the trace's ground truth
//! over every step.
//!
//! Speed: each cost is a full filter run. The covariance recursion does not depend on the data,
//! and with a regular dGPS it settles into a periodic steady state; Twiddle's cost runs therefore
//! cache the gains of each dGPS-to-dGPS segment and reuse them when a later segment of the same
//! length starts from the same covariance (to 1e-12, scaled per entry), propagating only the
//! state. The costs agree with [`run_rmse`] to ~1e-12 relative (tested). How often the cache hits
//! depends on the sigmas (the paper's set converges slowly) and is reported in
//! [`TwiddleResult::cached_fraction`].
//!
//! ```text
//! dP = initial_step_fraction · P;  Q_best = cost(P)
//! while mean(dP/P) > tolerance (and iterations < max_iterations):
//!   for each i:
//!     P[i] += dP[i];  if cost < Q_best: accept, grow(i)
//!     else P[i] −= 2 dP[i];  if cost < Q_best: accept, grow(i)
//!          else P[i] += dP[i]; dP[i] *= 0.9
//! grow(i): if dP[i]/P[i] ≤ 0.5 then dP[i] *= 1.1 else dP[i] = 0.5 P[i]
//! ```
//!
//! Positivity: after every accepted change dP ≤ 0.55 P, so `P − dP > 0` for the "−2dP" trial as
//! long as `initial_step_fraction ≤ 0.5` (enforced). As a guard, a trial value that is not
//! positive is treated as a failed trial without running the filter. A trial whose estimate is not
//! finite costs +∞.

use super::kalman::{Matrix5, StepGains};
use super::{AltitudeEstimate, EstimateError, KalmanSigmas, RelativeAltitudeFilter};

/// How many of the eight sigmas Twiddle tunes (the first seven; σdGPS is fixed).
pub const TUNED_SIGMAS: usize = 7;

/// A logged run with ground truth, one entry per filter step.
#[derive(Debug, Clone, Default)]
pub struct TwiddleTrace {
    /// dGPS (or de-rated MoCap) Δz where a sample exists (m).
    pub dgps_dz_m: Vec<Option<f64>>,
    /// Accelerometer 1's relative vertical acceleration (m/s²).
    pub acc1_mps2: Vec<f64>,
    /// Accelerometer 2's relative vertical acceleration (m/s²).
    pub acc2_mps2: Vec<f64>,
    /// Ground-truth Δz (m), e.g. full-rate MoCap.
    pub true_dz_m: Vec<f64>,
    /// Filter period (s).
    pub dt_s: f64,
}

impl TwiddleTrace {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.true_dz_m.len()
    }

    /// True when the trace has no steps.
    pub fn is_empty(&self) -> bool {
        self.true_dz_m.is_empty()
    }

    /// The initial Δz used for the filter: the first finite dGPS sample (0 when there is none).
    pub fn initial_dz_m(&self) -> f64 {
        self.dgps_dz_m
            .iter()
            .flatten()
            .copied()
            .find(|v| v.is_finite())
            .unwrap_or(0.0)
    }

    /// Checks lengths, `dt_s` and that the ground truth is finite.
    pub fn validate(&self) -> Result<(), EstimateError> {
        let n = self.true_dz_m.len();
        if n == 0 {
            return Err(EstimateError::InvalidTrace("no samples".into()));
        }
        let lengths = [
            self.dgps_dz_m.len(),
            self.acc1_mps2.len(),
            self.acc2_mps2.len(),
        ];
        if lengths.iter().any(|&l| l != n) {
            return Err(EstimateError::InvalidTrace(format!(
                "channel lengths differ: dgps {}, acc1 {}, acc2 {}, truth {n}",
                lengths[0], lengths[1], lengths[2]
            )));
        }
        super::require_positive("dt_s", self.dt_s)?;
        if let Some(i) = self.true_dz_m.iter().position(|v| !v.is_finite()) {
            return Err(EstimateError::InvalidTrace(format!(
                "true_dz_m is not finite at step {i}"
            )));
        }
        Ok(())
    }
}

/// Twiddle's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwiddleParams {
    /// Initial dP as a fraction of P, in (0, 0.5]. Default 0.5.
    pub initial_step_fraction: f64,
    /// Stop when mean(dP/P) ≤ this. Default 0.1 (Algorithm 1).
    pub tolerance: f64,
    /// Stop after this many passes over P even if not converged. Default 1000.
    pub max_iterations: usize,
}

impl Default for TwiddleParams {
    fn default() -> Self {
        TwiddleParams {
            initial_step_fraction: 0.5,
            tolerance: 0.1,
            max_iterations: 1000,
        }
    }
}

/// What Twiddle found.
#[derive(Debug, Clone, PartialEq)]
pub struct TwiddleResult {
    /// The best sigmas (σdGPS as given).
    pub sigmas: KalmanSigmas,
    /// Q_best before the first pass and after each pass (m); non-increasing.
    pub cost_history: Vec<f64>,
    /// Passes over P (the `l` of Algorithm 1, minus one).
    pub iterations: usize,
    /// Filter runs over the whole trace.
    pub filter_runs: usize,
    /// True when mean(dP/P) ≤ tolerance was reached (false: stopped at `max_iterations`).
    pub converged: bool,
    /// Fraction of dGPS-to-dGPS segments, over all filter runs, whose gains came from the cache
    /// (see the module docs); a speed diagnostic.
    pub cached_fraction: f64,
}

/// Runs the filter over the trace and returns every step's estimate.
pub fn run_filter(
    trace: &TwiddleTrace,
    sigmas: &KalmanSigmas,
) -> Result<Vec<AltitudeEstimate>, EstimateError> {
    trace.validate()?;
    let mut filter = RelativeAltitudeFilter::new(sigmas, trace.dt_s, trace.initial_dz_m())?;
    Ok((0..trace.len())
        .map(|k| filter.step(trace.dgps_dz_m[k], trace.acc1_mps2[k], trace.acc2_mps2[k]))
        .collect())
}

/// The first-order-hold baseline over the trace: at step k (time k·dt) the hold is first updated
/// with that step's sample, if any, then evaluated. None before the first sample.
pub fn run_first_order_hold(trace: &TwiddleTrace) -> Vec<Option<f64>> {
    let mut hold = super::FirstOrderHold::new();
    trace
        .dgps_dz_m
        .iter()
        .enumerate()
        .map(|(k, sample)| {
            let t = k as f64 * trace.dt_s;
            if let Some(z) = sample {
                hold.update(t, *z);
            }
            hold.estimate(t)
        })
        .collect()
}

/// The RMSE of an estimate series against the trace's ground truth (m), over the steps where the
/// estimate exists; None when it never does.
pub fn rmse_against_truth(trace: &TwiddleTrace, estimate: &[Option<f64>]) -> Option<f64> {
    let (sum, n) = estimate
        .iter()
        .zip(&trace.true_dz_m)
        .filter_map(|(e, t)| e.map(|e| (e - t) * (e - t)))
        .fold((0.0, 0usize), |(s, n), d| (s + d, n + 1));
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// The RMSE of the filter's Δz against the ground truth (m); +∞ if an estimate is not finite.
pub fn run_rmse(trace: &TwiddleTrace, sigmas: &KalmanSigmas) -> Result<f64, EstimateError> {
    trace.validate()?;
    let mut filter = RelativeAltitudeFilter::new(sigmas, trace.dt_s, trace.initial_dz_m())?;
    Ok(rmse_unchecked(trace, &mut filter))
}

fn rmse_unchecked(trace: &TwiddleTrace, filter: &mut RelativeAltitudeFilter) -> f64 {
    let mut sum = 0.0;
    for k in 0..trace.len() {
        let e = filter.step(trace.dgps_dz_m[k], trace.acc1_mps2[k], trace.acc2_mps2[k]);
        let d = e.dz_m - trace.true_dz_m[k];
        sum += d * d;
    }
    cost_from_sum(sum, trace.len())
}

/// Twiddle's cost from the sum of squared errors over `n` steps: the RMSE, or +∞ when it is not
/// finite (a diverged filter), so that a diverged candidate always compares as worse.
fn cost_from_sum(sum_sq: f64, n: usize) -> f64 {
    let rmse = (sum_sq / n as f64).sqrt();
    if rmse.is_finite() {
        rmse
    } else {
        f64::INFINITY
    }
}

/// Cost of one parameter vector; +∞ for a set the filter rejects (cannot happen for positive P).
struct Cost<'a> {
    trace: &'a TwiddleTrace,
    segments: Vec<Segment>,
    dgps: f64,
    runs: usize,
    segments_run: usize,
    segments_cached: usize,
}

impl Cost<'_> {
    fn of(&mut self, p: &[f64; TUNED_SIGMAS]) -> f64 {
        if p.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return f64::INFINITY;
        }
        self.runs += 1;
        let sigmas = to_sigmas(p, self.dgps);
        match RelativeAltitudeFilter::new(&sigmas, self.trace.dt_s, self.trace.initial_dz_m()) {
            Ok(mut f) => {
                let (rmse, hits) = rmse_cached(self.trace, &self.segments, &mut f);
                self.segments_run += self.segments.len();
                self.segments_cached += hits;
                rmse
            }
            Err(_) => f64::INFINITY,
        }
    }
}

/// A run of steps from one dGPS sample (or the trace start) up to the next sample.
#[derive(Debug, Clone, Copy)]
struct Segment {
    start: usize,
    end: usize,
    /// Every input in the segment is finite (so the set of rows applied is fixed).
    cacheable: bool,
    /// The first step has a dGPS sample.
    starts_with_dgps: bool,
}

fn segments(trace: &TwiddleTrace) -> Vec<Segment> {
    let n = trace.len();
    let is_sample = |k: usize| trace.dgps_dz_m[k].is_some_and(f64::is_finite);
    let mut out = Vec::new();
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n && !is_sample(end) {
            end += 1;
        }
        let cacheable = (start..end).all(|k| {
            trace.acc1_mps2[k].is_finite()
                && trace.acc2_mps2[k].is_finite()
                && trace.dgps_dz_m[k].is_none_or(f64::is_finite)
        });
        out.push(Segment {
            start,
            end,
            cacheable,
            starts_with_dgps: is_sample(start),
        });
        start = end;
    }
    out
}

/// The gains of one segment, valid for a given covariance at its start.
struct CacheEntry {
    p_start: Matrix5,
    len: usize,
    starts_with_dgps: bool,
    gains: Vec<StepGains>,
    p_end: Matrix5,
}

/// Two covariances agree to [`CACHE_RELATIVE_TOLERANCE`], each entry scaled by its row and column
/// standard deviations: `|a_ij − b_ij| ≤ tol · √(a_ii a_jj)`.
fn close(a: &Matrix5, b: &Matrix5) -> bool {
    (0..5).all(|i| {
        (0..5).all(|j| {
            let scale = (a[(i, i)] * a[(j, j)]).sqrt();
            (a[(i, j)] - b[(i, j)]).abs() <= CACHE_RELATIVE_TOLERANCE * scale
        })
    })
}

/// How close (relative, scaled per entry) a segment's starting covariance must be to a cached one for
/// its gains to be reused. The covariance's periodic steady state is only reached to rounding
/// (a limit cycle at ~1e-16), so bitwise equality would never hit; at 1e-12 the reused gains
/// differ from the exact ones by ~1e-12 relative, far below anything Twiddle compares.
const CACHE_RELATIVE_TOLERANCE: f64 = 1e-12;

/// Segment gain cache entries kept per run (the periodic steady state can be a short cycle).
const CACHE_ENTRIES: usize = 4;

/// [`rmse_unchecked`] with a segment gain cache (Twiddle's cost). The covariance recursion
/// depends only on the sigmas and on which rows each step applies, not on the data: when a
/// segment starts from a covariance equal (to [`CACHE_RELATIVE_TOLERANCE`]) to one already seen,
/// with the same length and rows, its gains and end covariance are reused and only the state is
/// propagated. With a regular
/// 4 Hz dGPS the covariance settles into a periodic steady state after a few seconds, so most
/// steps skip the covariance work. Returns the RMSE and the number of cached segments.
fn rmse_cached(
    trace: &TwiddleTrace,
    segments: &[Segment],
    filter: &mut RelativeAltitudeFilter,
) -> (f64, usize) {
    let mut cache: Vec<CacheEntry> = Vec::with_capacity(CACHE_ENTRIES);
    let mut next_slot = 0;
    let (mut sum, mut hits) = (0.0, 0);
    let mut add = |k: usize, f: &RelativeAltitudeFilter| {
        let d = f.dz_m() - trace.true_dz_m[k];
        sum += d * d;
    };
    for seg in segments {
        let inputs = |k: usize| (trace.dgps_dz_m[k], trace.acc1_mps2[k], trace.acc2_mps2[k]);
        let len = seg.end - seg.start;
        if !seg.cacheable {
            for k in seg.start..seg.end {
                let (g, a1, a2) = inputs(k);
                filter.step(g, a1, a2);
                add(k, filter);
            }
            continue;
        }
        let p_now = filter.covariance_matrix();
        let hit = cache.iter().find(|e| {
            e.len == len && e.starts_with_dgps == seg.starts_with_dgps && close(&e.p_start, &p_now)
        });
        if let Some(entry) = hit {
            for (k, gains) in (seg.start..seg.end).zip(&entry.gains) {
                let (g, a1, a2) = inputs(k);
                filter.step_with_gains(g, a1, a2, gains);
                add(k, filter);
            }
            filter.set_covariance_matrix(entry.p_end);
            hits += 1;
            continue;
        }
        let mut gains = if cache.len() == CACHE_ENTRIES {
            std::mem::take(&mut cache[next_slot].gains)
        } else {
            Vec::new()
        };
        gains.clear();
        gains.resize(len, StepGains::default());
        for (k, g_out) in (seg.start..seg.end).zip(gains.iter_mut()) {
            let (g, a1, a2) = inputs(k);
            filter.step_recording(g, a1, a2, g_out);
            add(k, filter);
        }
        let entry = CacheEntry {
            p_start: p_now,
            len,
            starts_with_dgps: seg.starts_with_dgps,
            gains,
            p_end: filter.covariance_matrix(),
        };
        if cache.len() < CACHE_ENTRIES {
            cache.push(entry);
        } else {
            cache[next_slot] = entry;
            next_slot = (next_slot + 1) % CACHE_ENTRIES;
        }
    }
    (cost_from_sum(sum, trace.len()), hits)
}

fn to_sigmas(p: &[f64; TUNED_SIGMAS], dgps: f64) -> KalmanSigmas {
    let mut a = [0.0; 8];
    a[..TUNED_SIGMAS].copy_from_slice(p);
    a[7] = dgps;
    KalmanSigmas::from_array(a)
}

/// Algorithm 1 (see the module docs) from `start` over `trace`.
pub fn twiddle(
    trace: &TwiddleTrace,
    start: &KalmanSigmas,
    params: &TwiddleParams,
) -> Result<TwiddleResult, EstimateError> {
    trace.validate()?;
    start.validate()?;
    let f = params.initial_step_fraction;
    if !(f > 0.0 && f <= 0.5) {
        return Err(EstimateError::InvalidParameter {
            name: "initial_step_fraction",
            value: f,
            reason: "must be in (0, 0.5]",
        });
    }
    super::require_positive("tolerance", params.tolerance)?;
    let all = start.to_array();
    let mut p = [0.0; TUNED_SIGMAS];
    p.copy_from_slice(&all[..TUNED_SIGMAS]);
    let mut dp = p.map(|v| v * f);
    let mut cost = Cost {
        trace,
        segments: segments(trace),
        dgps: start.dgps,
        runs: 0,
        segments_run: 0,
        segments_cached: 0,
    };
    let mut best = cost.of(&p);
    let mut history = vec![best];
    let mut iterations = 0;
    let mean_ratio = |p: &[f64; TUNED_SIGMAS], dp: &[f64; TUNED_SIGMAS]| {
        p.iter().zip(dp).map(|(v, d)| d / v).sum::<f64>() / TUNED_SIGMAS as f64
    };
    while mean_ratio(&p, &dp) > params.tolerance && iterations < params.max_iterations {
        for i in 0..TUNED_SIGMAS {
            twiddle_one(i, &mut p, &mut dp, &mut best, &mut cost);
        }
        iterations += 1;
        history.push(best);
    }
    Ok(TwiddleResult {
        sigmas: to_sigmas(&p, start.dgps),
        cost_history: history,
        iterations,
        filter_runs: cost.runs,
        converged: mean_ratio(&p, &dp) <= params.tolerance,
        cached_fraction: cost.segments_cached as f64 / cost.segments_run.max(1) as f64,
    })
}

/// Lines 10–35 of Algorithm 1 for parameter `i`.
fn twiddle_one(
    i: usize,
    p: &mut [f64; TUNED_SIGMAS],
    dp: &mut [f64; TUNED_SIGMAS],
    best: &mut f64,
    cost: &mut Cost<'_>,
) {
    let grow = |p: &[f64; TUNED_SIGMAS], dp: &mut [f64; TUNED_SIGMAS]| {
        if dp[i] / p[i] <= 0.5 {
            dp[i] *= 1.1;
        } else {
            dp[i] = p[i] * 0.5;
        }
    };
    p[i] += dp[i];
    let q = cost.of(p);
    if q < *best {
        *best = q;
        grow(p, dp);
        return;
    }
    p[i] -= 2.0 * dp[i];
    let q = cost.of(p);
    if q < *best {
        *best = q;
        grow(p, dp);
    } else {
        p[i] += dp[i];
        dp[i] *= 0.9;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sinusoidal heave, accelerometers with bias and noise-free, 4 Hz position samples with a
    /// deterministic pseudo-noise.
    fn trace(n: usize) -> TwiddleTrace {
        let dt = 0.01;
        let w = 2.0 * std::f64::consts::PI / 8.0;
        let mut t = TwiddleTrace {
            dt_s: dt,
            ..TwiddleTrace::default()
        };
        let mut lcg: u64 = 12345;
        let mut noise = move || {
            lcg = lcg
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((lcg >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0
        };
        for k in 0..n {
            let time = k as f64 * dt;
            let z = 5.0 + 0.8 * (w * time).sin();
            let a = -0.8 * w * w * (w * time).sin();
            t.true_dz_m.push(z);
            t.dgps_dz_m.push((k % 25 == 0).then(|| z + 0.01 * noise()));
            t.acc1_mps2.push(a + 0.2 + 0.05 * noise());
            t.acc2_mps2.push(a - 0.1 + 0.03 * noise());
        }
        t
    }

    #[test]
    fn cost_never_increases_and_sigmas_stay_positive() {
        let tr = trace(3000);
        let start = KalmanSigmas::default();
        let r = twiddle(&tr, &start, &TwiddleParams::default()).unwrap();
        assert!(r.converged);
        assert!(r.cost_history.windows(2).all(|w| w[1] <= w[0]));
        assert!(r.cost_history.last().unwrap() < &r.cost_history[0]);
        assert!(r.sigmas.validate().is_ok());
        assert_eq!(r.sigmas.dgps, start.dgps);
        let final_cost = run_rmse(&tr, &r.sigmas).unwrap();
        let last = *r.cost_history.last().unwrap();
        assert!(
            (final_cost - last).abs() <= 1e-10 * last,
            "{final_cost} vs {last}"
        );
        assert_eq!(r.cost_history.len(), r.iterations + 1);
    }

    #[test]
    fn cached_cost_agrees_with_the_plain_filter_and_hits() {
        let tr = trace(60_000);
        for sigmas in [
            KalmanSigmas::default(),
            KalmanSigmas {
                acc1: 0.05,
                acc2: 0.03,
                mu1: 0.001,
                ..KalmanSigmas::default()
            },
        ] {
            let plain = run_rmse(&tr, &sigmas).unwrap();
            let mut f = RelativeAltitudeFilter::new(&sigmas, tr.dt_s, tr.initial_dz_m()).unwrap();
            let (cached, hits) = rmse_cached(&tr, &segments(&tr), &mut f);
            assert!(
                (plain - cached).abs() <= 1e-10 * plain,
                "{plain} vs {cached}"
            );
            let n = segments(&tr).len();
            eprintln!("acc1 = {}: {hits} of {n} segments cached", sigmas.acc1);
            if sigmas.acc1 < 1.0 {
                assert!(hits > n / 2, "hits {hits} of {n}");
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn cached_cost_matches_on_irregular_traces(
            pattern in proptest::collection::vec(0u8..40, 200..1500),
            acc_scale in 0.01f64..200.0,
        ) {
            let mut tr = trace(pattern.len());
            for (k, p) in pattern.iter().enumerate() {
                match p {
                    0 => tr.dgps_dz_m[k] = None,          // a missed sample
                    1 => tr.dgps_dz_m[k] = Some(tr.true_dz_m[k]), // an extra one
                    2 => tr.acc1_mps2[k] = f64::NAN,      // a bad reading
                    3 => tr.dgps_dz_m[k] = Some(f64::INFINITY),
                    _ => {}
                }
            }
            let sigmas = KalmanSigmas { acc1: acc_scale, acc2: acc_scale * 0.7, ..KalmanSigmas::default() };
            let plain = run_rmse(&tr, &sigmas).unwrap();
            let mut f = RelativeAltitudeFilter::new(&sigmas, tr.dt_s, tr.initial_dz_m()).unwrap();
            let (cached, _) = rmse_cached(&tr, &segments(&tr), &mut f);
            proptest::prop_assert!((plain - cached).abs() <= 1e-10 * plain, "{} vs {}", plain, cached);
        }
    }

    #[test]
    fn rejects_bad_traces_and_params() {
        let mut tr = trace(10);
        tr.acc1_mps2.pop();
        assert!(twiddle(&tr, &KalmanSigmas::default(), &TwiddleParams::default()).is_err());
        let tr = trace(10);
        let bad = TwiddleParams {
            initial_step_fraction: 0.6,
            ..TwiddleParams::default()
        };
        assert!(twiddle(&tr, &KalmanSigmas::default(), &bad).is_err());
        assert!(twiddle(&TwiddleTrace::default(), &KalmanSigmas::default(), &bad).is_err());
    }

    #[test]
    fn stops_at_max_iterations() {
        let tr = trace(500);
        let p = TwiddleParams {
            max_iterations: 2,
            tolerance: 1e-9,
            ..TwiddleParams::default()
        };
        let r = twiddle(&tr, &KalmanSigmas::default(), &p).unwrap();
        assert_eq!(r.iterations, 2);
        assert!(!r.converged);
    }
}
