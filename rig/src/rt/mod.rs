//! # Real-time infrastructure
//!
//! Periodic loops on dedicated threads that sleep to absolute deadlines
//! (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`), measure every tick's lateness into a
//! fixed-size histogram and count deadline misses; optional SCHED_FIFO and `mlockall`; a shutdown
//! flag set by SIGINT/SIGTERM/SIGHUP; per-stream watchdogs.
//!
//! | module | what |
//! |---|---|
//! | [`clock`] | [`Clock`], the one clock abstraction: the machine's monotonic clock (plain or spinning) and a simulated clock (lock step, tests) |
//! | [`periodic`] | [`run_loop`]: deadlines, lateness, misses ([`Lateness::is_miss`]), overrun handling, the report |
//! | [`run_clock`] | [`RunClock`]: an experiment run's tick pacing on a [`Clock`], lock step or real time with spin and phase lock |
//! | [`histogram`] | [`LatenessHistogram`]: 1 µs bins to 10 ms, no allocation when recording |
//! | [`sched`] | [`RealtimeOptions`] (`[realtime]`): SCHED_FIFO, mlockall (EPERM tolerated), timer slack, spin |
//! | [`phase`] | [`PhaseLock`]: tick phase locked to a stream's arrivals ([`ArrivalStamp`]) |
//! | [`shutdown`] | [`ShutdownFlag`]: SIGINT/SIGTERM/SIGHUP or a request, one atomic load per tick |
//! | [`watchdog`] | [`StreamWatchdog`]: stale or babbling input streams → lost |
//!
//! Units: clock times and durations are `u64` nanoseconds ([`Nanos`]) on the clock's monotonic
//! time line; summaries are in seconds. See `docs/realtime.md` for the measured lateness on the
//! development machine and how overruns are handled.

pub mod clock;
pub mod histogram;
pub mod periodic;
pub mod phase;
pub mod run_clock;
pub mod sched;
pub mod shutdown;
pub mod watchdog;

pub use clock::{Clock, MonotonicClock, NANOS_PER_S, Nanos, SimClock, SpinningClock};
pub use histogram::{LatencySummary, LatenessHistogram};
pub use periodic::{
    Lateness, LoopConfig, LoopEnd, LoopReport, LoopSummary, Overrun, Tick, TickControl, run_loop,
};
pub use phase::{
    ArrivalStamp, Arrivals, PhaseLock, PhaseLockConfig, PhaseLockState, PhaseLockSummary,
};
pub use run_clock::{PhaseLockSettings, RealTimeSetup, RunClock};
pub use sched::{Privilege, RealtimeOptions, RealtimeOutcome, ThreadRealtime};
pub use shutdown::ShutdownFlag;
pub use watchdog::{LostReason, StreamHealth, StreamWatchdog, WatchdogLimits};

/// What a loop thread hands back when it ends.
#[derive(Debug, Clone)]
pub struct ThreadReport {
    /// The loop's measurements.
    pub report: LoopReport,
    /// The real-time privileges the thread obtained.
    pub realtime: RealtimeOutcome,
}

/// Starts a periodic loop on a new thread named `name`, on the machine's monotonic clock: the
/// thread applies `realtime` (priority and timer slack for itself, memory locking for the
/// process), then runs [`run_loop`] with `tick` until it stops, spinning `realtime.spin_us`
/// before each deadline, and returns its [`ThreadReport`].
pub fn spawn_periodic<F>(
    name: &str,
    config: LoopConfig,
    realtime: RealtimeOptions,
    shutdown: ShutdownFlag,
    tick: F,
) -> std::io::Result<std::thread::JoinHandle<ThreadReport>>
where
    F: FnMut(&Tick) -> TickControl + Send + 'static,
{
    std::thread::Builder::new()
        .name(name.to_owned())
        .spawn(move || {
            let clock = SpinningClock {
                spin_ns: realtime.spin_ns(),
            };
            let realtime = sched::apply(&realtime);
            let report = run_loop(&clock, config, &shutdown, tick);
            ThreadReport { report, realtime }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spawned_loop_runs_on_the_monotonic_clock() {
        let config = LoopConfig {
            max_ticks: Some(20),
            ..LoopConfig::at_rate_hz(1000.0)
        };
        let handle = spawn_periodic(
            "rt-test",
            config,
            RealtimeOptions::default(),
            ShutdownFlag::new(),
            |_| TickControl::Continue,
        )
        .unwrap();
        let done = handle.join().unwrap();
        assert_eq!(done.report.ticks, 20);
        assert_eq!(done.report.end, LoopEnd::TickLimit);
        // 20 ticks at 1 kHz: the last deadline is 19 ms after the first.
        assert!(done.report.elapsed_ns >= 19_000_000);
        assert_eq!(done.realtime.sched_fifo, Privilege::NotRequested);
    }
}
