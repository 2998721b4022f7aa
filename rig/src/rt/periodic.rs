//! The periodic loop: ticks at absolute deadlines `start + k·period`, measures each tick's
//! lateness, counts deadline misses and reports.
//!
//! ## Definitions
//!
//! - **Deadline** of tick k: `start + k·period`, `start` being the clock's time when the loop
//!   begins (tick 0 is due at once). Deadlines are absolute, so sleeping never drifts.
//! - **Lateness** of a tick: wake-up time − its deadline (≥ 0; scheduling latency plus any backlog).
//! - **Work** of a tick: time from wake-up to the return of the tick function.
//! - **Miss** ([`Lateness::is_miss`], the one definition for every loop: these, the experiment
//!   runner's [`super::RunClock`] and so `rig plant` and the pollers): a tick that returns after the
//!   *next* tick's deadline (its lateness plus its work exceed one period). Every miss is counted.
//! - **Overrun handling** ([`Overrun`]): with [`Overrun::Skip`] (the default) the deadlines that
//!   passed while the late tick ran are skipped — not run as a burst — and counted as skipped
//!   periods; the next tick is the first deadline still in the future, and its [`Tick::index`]
//!   jumps accordingly (so code that integrates time uses [`Tick::periods`], the number of periods
//!   since the previous tick). With [`Overrun::CatchUp`] every deadline is run, the late ones
//!   back to back without sleeping, until the loop is on time again (for code that must see every
//!   period, e.g. a fixed-step simulation that cannot take a longer step).
//!
//! Inside the loop nothing allocates: the histograms are allocated before the first tick, and
//! the shutdown flag is an atomic load. The tick function must keep to the same rule (no
//! allocation, locks or formatting; hand logs to a bounded channel).

use serde::Serialize;

use super::clock::{Clock, NANOS_PER_S, Nanos};
use super::histogram::LatenessHistogram;
use super::shutdown::ShutdownFlag;

/// How long after a deadline something happened, ns (0 when on time or early).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub struct Lateness(pub Nanos);

impl Lateness {
    /// The lateness of time `at` against `deadline`.
    pub fn of(at: Nanos, deadline: Nanos) -> Self {
        Lateness(at.saturating_sub(deadline))
    }

    /// **The definition of a deadline miss**, for every periodic loop of the rig: a tick misses
    /// when it *finishes* more than one period after its deadline, i.e. after the next tick's
    /// deadline (lateness + work > period). `self` is the lateness of the tick's finish; a tick
    /// that finishes exactly at the next deadline is on time.
    pub fn is_miss(self, period: Nanos) -> bool {
        self.0 > period
    }
}

/// What to do when a tick overruns its period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Overrun {
    /// Skip the deadlines that passed; resume at the first future deadline.
    #[default]
    Skip,
    /// Run every deadline, the late ones back to back.
    CatchUp,
}

/// How a loop runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// The period, ns (> 0).
    pub period_ns: Nanos,
    /// Overrun handling.
    pub overrun: Overrun,
    /// Stop after this many ticks (None: until the tick function or the shutdown flag stops it).
    pub max_ticks: Option<u64>,
}

impl LoopConfig {
    /// A loop at `rate_hz` (> 0, finite) that skips on overrun and runs until stopped.
    pub fn at_rate_hz(rate_hz: f64) -> Self {
        let period_ns = (NANOS_PER_S as f64 / rate_hz).round().max(1.0) as Nanos;
        Self {
            period_ns,
            overrun: Overrun::Skip,
            max_ticks: None,
        }
    }

    /// The rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        NANOS_PER_S as f64 / self.period_ns as f64
    }
}

/// What the tick function is told about its tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// The deadline's index k (deadline = start + k·period); jumps over skipped deadlines.
    pub index: u64,
    /// Periods since the previous tick (1 on time, more after skipped deadlines; 1 for tick 0).
    pub periods: u64,
    /// The deadline, clock time.
    pub deadline_ns: Nanos,
    /// Time since the loop started to the deadline, ns (= index · period).
    pub since_start_ns: Nanos,
    /// Wake-up time − deadline.
    pub lateness_ns: Nanos,
}

/// The tick function's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickControl {
    /// Keep going.
    Continue,
    /// Stop after this tick.
    Stop,
}

/// Why a loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoopEnd {
    /// The tick function returned [`TickControl::Stop`].
    Finished,
    /// `max_ticks` ticks ran.
    TickLimit,
    /// The shutdown flag was set (SIGINT, SIGTERM or a request).
    Shutdown,
}

/// What a loop measured.
#[derive(Debug, Clone)]
pub struct LoopReport {
    /// The loop's configuration.
    pub config: LoopConfig,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that returned after the next deadline ([`Lateness::is_miss`]).
    pub misses: u64,
    /// Deadlines skipped after overruns ([`Overrun::Skip`]).
    pub skipped_periods: u64,
    /// Lateness of every tick.
    pub lateness: LatenessHistogram,
    /// Work time of every tick.
    pub work: LatenessHistogram,
    /// Why the loop ended.
    pub end: LoopEnd,
    /// Clock time from the first deadline to the end, ns.
    pub elapsed_ns: Nanos,
}

/// A loop report's figures, for summaries (`summary.json`) and people.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopSummary {
    /// The loop rate, Hz.
    pub rate_hz: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Deadline misses.
    pub misses: u64,
    /// Skipped deadlines.
    pub skipped_periods: u64,
    /// Lateness median, s.
    pub lateness_p50_s: f64,
    /// Lateness 99th percentile, s.
    pub lateness_p99_s: f64,
    /// Largest lateness, s.
    pub lateness_max_s: f64,
    /// Work time 99th percentile, s.
    pub work_p99_s: f64,
    /// Largest work time, s.
    pub work_max_s: f64,
    /// Why the loop ended.
    pub end: LoopEnd,
}

fn seconds(ns: Nanos) -> f64 {
    ns as f64 / NANOS_PER_S as f64
}

impl LoopReport {
    /// The figures.
    pub fn summary(&self) -> LoopSummary {
        LoopSummary {
            rate_hz: self.config.rate_hz(),
            ticks: self.ticks,
            misses: self.misses,
            skipped_periods: self.skipped_periods,
            lateness_p50_s: seconds(self.lateness.quantile_ns(0.5)),
            lateness_p99_s: seconds(self.lateness.quantile_ns(0.99)),
            lateness_max_s: seconds(self.lateness.max_ns()),
            work_p99_s: seconds(self.work.quantile_ns(0.99)),
            work_max_s: seconds(self.work.max_ns()),
            end: self.end,
        }
    }
}

impl std::fmt::Display for LoopSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let us = |s: f64| s * 1e6;
        write!(
            f,
            "{:.1} Hz: {} ticks, {} missed, {} skipped; lateness p50 {:.0} µs, p99 {:.0} µs, \
             max {:.0} µs; work p99 {:.0} µs, max {:.0} µs",
            self.rate_hz,
            self.ticks,
            self.misses,
            self.skipped_periods,
            us(self.lateness_p50_s),
            us(self.lateness_p99_s),
            us(self.lateness_max_s),
            us(self.work_p99_s),
            us(self.work_max_s),
        )
    }
}

/// Runs `tick` on the calling thread at the deadlines of `config`, on `clock`, until the tick
/// function stops, `max_ticks` have run or `shutdown` is set (checked before every sleep and
/// after every wake-up).
pub fn run_loop<C: Clock>(
    clock: &C,
    config: LoopConfig,
    shutdown: &ShutdownFlag,
    mut tick: impl FnMut(&Tick) -> TickControl,
) -> LoopReport {
    let period = config.period_ns.max(1);
    let mut report = LoopReport {
        config,
        ticks: 0,
        misses: 0,
        skipped_periods: 0,
        lateness: LatenessHistogram::new(),
        work: LatenessHistogram::new(),
        end: LoopEnd::Finished,
        elapsed_ns: 0,
    };
    let start = clock.now();
    let mut index = 0u64;
    let mut previous: Option<u64> = None;
    loop {
        if config.max_ticks.is_some_and(|m| report.ticks >= m) {
            report.end = LoopEnd::TickLimit;
            break;
        }
        if shutdown.is_requested() {
            report.end = LoopEnd::Shutdown;
            break;
        }
        let deadline = start + index * period;
        let woke = clock.sleep_until(deadline);
        if shutdown.is_requested() {
            report.end = LoopEnd::Shutdown;
            break;
        }
        let lateness_ns = woke.saturating_sub(deadline);
        report.lateness.record(lateness_ns);
        let info = Tick {
            index,
            periods: previous.map_or(1, |p| index - p),
            deadline_ns: deadline,
            since_start_ns: index * period,
            lateness_ns,
        };
        let control = tick(&info);
        let end = clock.now();
        report.work.record(end.saturating_sub(woke));
        report.ticks += 1;
        previous = Some(index);
        index += 1;
        let next = start + index * period;
        if Lateness::of(end, deadline).is_miss(period) {
            report.misses += 1;
            if config.overrun == Overrun::Skip {
                let passed = (end - next) / period + 1;
                index += passed;
                report.skipped_periods += passed;
            }
        }
        if control == TickControl::Stop {
            report.end = LoopEnd::Finished;
            break;
        }
    }
    report.elapsed_ns = clock.now().saturating_sub(start);
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::clock::SimClock;

    const MS: Nanos = 1_000_000;

    fn config(overrun: Overrun, max_ticks: u64) -> LoopConfig {
        LoopConfig {
            period_ns: 10 * MS,
            overrun,
            max_ticks: Some(max_ticks),
        }
    }

    #[test]
    fn a_miss_is_a_finish_after_the_next_deadline() {
        assert_eq!(Lateness::of(5, 9), Lateness(0));
        assert!(
            !Lateness::of(20 * MS, 10 * MS).is_miss(10 * MS),
            "at the next deadline: on time"
        );
        assert!(Lateness::of(20 * MS + 1, 10 * MS).is_miss(10 * MS));
    }

    #[test]
    fn on_time_ticks_follow_absolute_deadlines() {
        let clock = SimClock::new();
        clock.advance(123);
        let work = clock.clone();
        let mut deadlines = Vec::new();
        let report = run_loop(
            &clock,
            config(Overrun::Skip, 5),
            &ShutdownFlag::new(),
            |t| {
                deadlines.push(t.deadline_ns);
                assert_eq!(t.periods, 1);
                work.advance(3 * MS); // work shorter than the period
                TickControl::Continue
            },
        );
        assert_eq!(
            deadlines,
            (0..5).map(|k| 123 + k * 10 * MS).collect::<Vec<_>>()
        );
        assert_eq!(report.ticks, 5);
        assert_eq!(report.misses, 0);
        assert_eq!(report.lateness.max_ns(), 0);
        assert_eq!(report.work.max_ns(), 3 * MS);
        assert_eq!(report.end, LoopEnd::TickLimit);
    }

    #[test]
    fn skip_policy_drops_the_passed_deadlines() {
        let clock = SimClock::new();
        let work = clock.clone();
        let mut seen = Vec::new();
        let report = run_loop(
            &clock,
            config(Overrun::Skip, 4),
            &ShutdownFlag::new(),
            |t| {
                seen.push((t.index, t.periods));
                if t.index == 1 {
                    work.advance(25 * MS); // overruns: ends at 35 ms, past deadlines 20 and 30
                }
                TickControl::Continue
            },
        );
        assert_eq!(seen, vec![(0, 1), (1, 1), (4, 3), (5, 1)]);
        assert_eq!(report.misses, 1);
        assert_eq!(report.skipped_periods, 2);
        assert_eq!(
            report.lateness.max_ns(),
            0,
            "the tick after a skip is on time"
        );
    }

    #[test]
    fn catch_up_policy_runs_every_deadline_late() {
        let clock = SimClock::new();
        let work = clock.clone();
        let mut seen = Vec::new();
        let report = run_loop(
            &clock,
            config(Overrun::CatchUp, 5),
            &ShutdownFlag::new(),
            |t| {
                seen.push((t.index, t.lateness_ns));
                if t.index == 1 {
                    work.advance(25 * MS);
                }
                TickControl::Continue
            },
        );
        assert_eq!(
            seen,
            vec![(0, 0), (1, 0), (2, 15 * MS), (3, 5 * MS), (4, 0)]
        );
        // Tick 1 ends at 35 ms (past 20 ms) and tick 2, run at once, ends past 30 ms: two misses.
        assert_eq!(report.misses, 2);
        assert_eq!(report.skipped_periods, 0);
        assert_eq!(report.lateness.max_ns(), 15 * MS);
    }

    #[test]
    fn late_wake_ups_are_measured_and_a_late_finish_is_a_miss() {
        let clock = SimClock::new();
        clock.set_wake_delay(400_000); // 0.4 ms scheduling latency
        let work = clock.clone();
        let report = run_loop(
            &clock,
            config(Overrun::Skip, 10),
            &ShutdownFlag::new(),
            |t| {
                // 9.7 ms of work: with 0.4 ms lateness it ends 0.1 ms past the next deadline.
                work.advance(if t.index == 3 { 9_700_000 } else { MS });
                TickControl::Continue
            },
        );
        assert_eq!(report.lateness.quantile_ns(0.5), 400_000);
        assert_eq!(report.misses, 1);
        assert_eq!(report.skipped_periods, 1);
        let s = report.summary();
        assert!((s.lateness_max_s - 4e-4).abs() < 1e-12);
        assert_eq!(s.misses, 1);
    }

    #[test]
    fn shutdown_flag_stops_the_loop_within_a_tick() {
        let clock = SimClock::new();
        let flag = ShutdownFlag::new();
        let setter = flag.clone();
        let report = run_loop(&clock, config(Overrun::Skip, 1_000), &flag, |t| {
            if t.index == 6 {
                setter.request();
            }
            TickControl::Continue
        });
        assert_eq!(report.ticks, 7);
        assert_eq!(report.end, LoopEnd::Shutdown);
    }

    #[test]
    fn the_tick_function_can_finish_the_loop() {
        let clock = SimClock::new();
        let report = run_loop(
            &clock,
            LoopConfig::at_rate_hz(1000.0),
            &ShutdownFlag::new(),
            |t| {
                if t.index == 2 {
                    TickControl::Stop
                } else {
                    TickControl::Continue
                }
            },
        );
        assert_eq!(report.ticks, 3);
        assert_eq!(report.end, LoopEnd::Finished);
        assert_eq!(report.config.period_ns, MS);
        assert_eq!(report.elapsed_ns, 2 * MS);
    }
}
