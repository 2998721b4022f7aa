//! Scheduling on integer ticks: the runner converts every time it waits for (a fault's `at_s`,
//! the end of the run, the end of the stop motion and of the hold at rest) into a tick index
//! once, and compares tick indices in the loop. Tick `k` starts at `k / rate` and ends at
//! `(k + 1) / rate` (the rows' `t_s` stay `k as f64 / rate`).
//!
//! The conversion is the first tick at which the time condition holds, evaluated with the same
//! floating-point expression as the condition itself (so that every run schedules exactly as it
//! did when the loop compared seconds with a 1e-9 s tolerance): [`first_tick`].
//!
//! The MoCap de-rating ([`super::feedback`]) schedules its instants `j / derated_rate` the same
//! way: each is due at the first tick whose end reaches it ([`reaching_tick`]), so a rate that
//! does not divide the tick rate keeps its average rate exactly (3 Hz at 100 Hz: ticks 0, 33, 66,
//! 99, 133, …), without the drift of a rounded tick divider or of summed periods.

/// Tolerance of the time conditions (s): a time within it counts as reached.
pub const TIME_TOLERANCE_S: f64 = 1e-9;

/// The first tick `k ≥ from` at which `reached(k)` holds, for a condition that stays true once
/// it holds; `estimate` (a tick index, need not be exact) is where the search starts.
pub fn first_tick(from: u64, estimate: f64, reached: impl Fn(u64) -> bool) -> u64 {
    let guess = if estimate.is_finite() && estimate > 0.0 {
        (estimate.floor() as u64).max(from)
    } else {
        from
    };
    let mut k = guess;
    while k > from && reached(k - 1) {
        k -= 1;
    }
    while !reached(k) {
        k += 1;
    }
    k
}

/// The tick at whose start a time `at_s` is due: the first `k` with `at_s ≤ k / rate` (within
/// the tolerance). A fault at `at_s` is injected at the start of that tick.
pub fn due_tick(at_s: f64, rate_hz: f64) -> u64 {
    first_tick(0, at_s * rate_hz, |k| {
        at_s <= k as f64 / rate_hz + TIME_TOLERANCE_S
    })
}

/// The first tick `k ≥ from` whose end `(k + 1) / rate` is at least `start_s + span_s` (within the
/// tolerance), measured as the loop measures it: `(k + 1) / rate − start_s`.
pub fn ending_tick(from: u64, start_s: f64, span_s: f64, rate_hz: f64) -> u64 {
    first_tick(from, (start_s + span_s) * rate_hz - 1.0, |k| {
        (k + 1) as f64 / rate_hz - start_s >= span_s - TIME_TOLERANCE_S
    })
}

/// The first tick `k ≥ from` whose end `(k + 1) / rate` reaches `at_s` (within the tolerance),
/// as the de-rating compares it: `(k + 1) / rate + tolerance ≥ at_s`.
pub fn reaching_tick(from: u64, at_s: f64, rate_hz: f64) -> u64 {
    first_tick(from, at_s * rate_hz - 1.0, |k| {
        (k + 1) as f64 / rate_hz + TIME_TOLERANCE_S >= at_s
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_due_time_is_the_tick_that_starts_at_or_after_it() {
        assert_eq!(due_tick(0.0, 100.0), 0);
        assert_eq!(due_tick(20.0, 100.0), 2000);
        assert_eq!(due_tick(20.001, 100.0), 2001);
        // Within the tolerance: due now.
        assert_eq!(due_tick(20.0 + 5e-10, 100.0), 2000);
        assert_eq!(due_tick(0.29, 100.0), 29);
    }

    #[test]
    fn an_end_is_the_tick_whose_end_reaches_it() {
        // The run of 10 s at 100 Hz: ticks 0..=999, the last one ends at 10 s.
        assert_eq!(ending_tick(0, 0.0, 10.0, 100.0), 999);
        // A stop begun at tick 500 (t = 5 s) with 4.5 s of motion: rest at the end of tick 949.
        assert_eq!(ending_tick(500, 5.0, 4.5, 100.0), 949);
        // A motion of 0 s: at rest at the end of the stop's own tick.
        assert_eq!(ending_tick(500, 5.0, 0.0, 100.0), 500);
        assert_eq!(ending_tick(0, 0.0, 2.345, 100.0), 234);
    }

    #[test]
    fn a_reached_time_is_the_tick_whose_end_reaches_it() {
        // 0.25 s at 100 Hz: tick 24 ends at exactly 0.25 s.
        assert_eq!(reaching_tick(0, 0.25, 100.0), 24);
        assert_eq!(reaching_tick(0, 0.0, 100.0), 0);
        // 1/3 s: tick 33 ends at 0.34 s, tick 32 at 0.33 s.
        assert_eq!(reaching_tick(0, 1.0 / 3.0, 100.0), 33);
        assert_eq!(reaching_tick(50, 0.25, 100.0), 50, "never before `from`");
    }

    #[test]
    fn the_search_finds_the_first_tick_from_any_estimate() {
        let at = |k: u64| k >= 37;
        for estimate in [f64::NAN, -5.0, 0.0, 10.0, 36.9, 37.0, 80.0, 1e9] {
            assert_eq!(first_tick(0, estimate.min(100.0), at), 37, "{estimate}");
        }
        assert_eq!(first_tick(50, 10.0, at), 50, "never before `from`");
    }
}
