//! CPU time of the calling thread, for benchmarks on a shared machine: `iter_custom` with this
//! clock reports the time the thread actually ran, not the time it waited for a core while other
//! builds held them (criterion's default wall clock counts both).

use std::time::Duration;

/// The calling thread's CPU time since it started (`CLOCK_THREAD_CPUTIME_ID`).
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux supports.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// Runs `routine` `iters` times and returns the thread CPU time spent (for `iter_custom`).
pub fn cpu_time_of(iters: u64, mut routine: impl FnMut()) -> Duration {
    let start = thread_cpu_time();
    for _ in 0..iters {
        routine();
    }
    thread_cpu_time() - start
}
