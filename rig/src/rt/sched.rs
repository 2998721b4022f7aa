//! The `[realtime]` options and applying them to a loop's thread: SCHED_FIFO priority, memory
//! locking (`mlockall`), the thread's timer slack, the spin before each deadline and the phase
//! lock to the surrogate stream.
//!
//! [`RealtimeOptions`] is the one schema for every real-time loop: the experiment file's
//! `[realtime]` table (hw runs) and `rig plant`'s options. SCHED_FIFO and `mlockall` are
//! privileges: where the system does not permit them (EPERM without CAP_SYS_NICE /
//! CAP_IPC_LOCK or an rtprio/memlock limit) a warning says so and the loop carries on with normal
//! scheduling; the outcome is recorded ([`RealtimeOutcome`]). The timer slack (Linux adds 50 µs to
//! every sleep of a normal thread by default, `prctl(PR_SET_TIMERSLACK)`) needs no privilege.
//!
//! [`ThreadRealtime`] applies the options to the calling thread and restores the thread's previous
//! scheduling and timer slack when dropped (a runner that executes a hw run on its own thread
//! then returns to normal work).

use serde::{Deserialize, Serialize};

use crate::config::{InvalidValue, Validate};

/// SCHED_FIFO priority used when `priority` is not given: high enough to preempt ordinary real-time helpers (IRQ threads run at
/// 50), below the kernel's watchdog threads (99).
pub const DEFAULT_FIFO_PRIORITY: u8 = 80;

/// Default timer slack of the loop thread, ns: 1 ns, the minimum Linux allows (0 would reset the
/// thread to the process default of 50 µs).
pub const DEFAULT_TIMER_SLACK_NS: u64 = 1;

/// Default spin before each deadline, µs (see docs/realtime.md "Timing" for the measurements
/// this was chosen from).
pub const DEFAULT_SPIN_US: u32 = 0;

/// Default phase-lock offset: ticks start this long after each surrogate datagram, µs.
pub const DEFAULT_PHASE_OFFSET_US: u32 = 500;

/// Default bound on the phase correction per tick, µs.
pub const DEFAULT_PHASE_STEP_MAX_US: u32 = 50;

/// The `[realtime]` table (experiment file; `rig plant` builds one from its flags).
///
/// ```toml
/// [realtime]
/// sched_fifo = false        # SCHED_FIFO for the tick thread
/// priority = 80             # its priority, 1..=99
/// lock_memory = false       # mlockall(MCL_CURRENT | MCL_FUTURE); `mlockall` is an alias
/// timer_slack_ns = 1        # the tick thread's timer slack (Linux default 50 000)
/// spin_us = 0               # sleep to deadline − spin_us, then spin (CPU: spin/period)
/// phase_lock = true         # hw runs with a surrogate: tick phase locked to its datagrams
/// phase_offset_us = 500     # ticks start this long after each datagram
/// phase_step_max_us = 50    # largest phase correction per tick
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealtimeOptions {
    /// Run the loop thread under SCHED_FIFO.
    pub sched_fifo: bool,
    /// SCHED_FIFO priority, 1..=99 (default [`DEFAULT_FIFO_PRIORITY`]; 0, written by the old
    /// schema, is read only with `sched_fifo = false`).
    pub priority: u8,
    /// Lock all current and future memory of the process (`mlockall`).
    #[serde(alias = "mlockall")]
    pub lock_memory: bool,
    /// Timer slack of the loop thread, ns (≥ 1; the Linux default is 50 000).
    pub timer_slack_ns: u64,
    /// Sleep to `deadline − spin_us`, then spin on the clock to the deadline, µs (0: no spin).
    pub spin_us: u32,
    /// Lock the tick phase to the surrogate's datagrams (hw runs with a surrogate stream).
    pub phase_lock: bool,
    /// Phase lock: ticks start this long after each datagram, µs.
    pub phase_offset_us: u32,
    /// Phase lock: the largest phase correction per tick, µs.
    pub phase_step_max_us: u32,
}

impl Default for RealtimeOptions {
    fn default() -> Self {
        RealtimeOptions {
            sched_fifo: false,
            priority: DEFAULT_FIFO_PRIORITY,
            lock_memory: false,
            timer_slack_ns: DEFAULT_TIMER_SLACK_NS,
            spin_us: DEFAULT_SPIN_US,
            phase_lock: true,
            phase_offset_us: DEFAULT_PHASE_OFFSET_US,
            phase_step_max_us: DEFAULT_PHASE_STEP_MAX_US,
        }
    }
}

impl RealtimeOptions {
    /// The defaults with the two privileges: SCHED_FIFO at `fifo_priority` (None: normal
    /// scheduling) and memory locking.
    pub fn with_privileges(fifo_priority: Option<u8>, lock_memory: bool) -> Self {
        RealtimeOptions {
            sched_fifo: fifo_priority.is_some(),
            priority: fifo_priority.unwrap_or(DEFAULT_FIFO_PRIORITY),
            lock_memory,
            ..RealtimeOptions::default()
        }
    }

    /// The SCHED_FIFO priority asked for, if any.
    pub fn fifo_priority(&self) -> Option<u8> {
        self.sched_fifo.then_some(if self.priority == 0 {
            DEFAULT_FIFO_PRIORITY
        } else {
            self.priority
        })
    }

    /// The spin before each deadline, ns.
    pub fn spin_ns(&self) -> u64 {
        u64::from(self.spin_us) * 1_000
    }
}

/// Longest spin accepted, µs (a tenth of a 100 Hz period: more is a CPU heater, not a fix).
pub const MAX_SPIN_US: u32 = 1_000;

impl Validate for RealtimeOptions {
    fn validate(&self) -> Result<(), InvalidValue> {
        // 0 was the old schema's "default" and is still read where SCHED_FIFO is off.
        if self.priority > 99 || (self.sched_fifo && self.priority == 0) {
            return Err(InvalidValue::new(
                "realtime.priority",
                format!(
                    "must be 1..=99 (omit it for the default {DEFAULT_FIFO_PRIORITY}), got {}",
                    self.priority
                ),
            ));
        }
        if self.timer_slack_ns == 0 {
            return Err(InvalidValue::new(
                "realtime.timer_slack_ns",
                "must be ≥ 1 ns (0 would restore the 50 µs default)",
            ));
        }
        if self.spin_us > MAX_SPIN_US {
            return Err(InvalidValue::new(
                "realtime.spin_us",
                format!("must be 0..={MAX_SPIN_US} µs, got {}", self.spin_us),
            ));
        }
        if self.phase_offset_us > 5_000 {
            return Err(InvalidValue::new(
                "realtime.phase_offset_us",
                format!("must be 0..=5000 µs, got {}", self.phase_offset_us),
            ));
        }
        if !(1..=1_000).contains(&self.phase_step_max_us) {
            return Err(InvalidValue::new(
                "realtime.phase_step_max_us",
                format!("must be 1..=1000 µs, got {}", self.phase_step_max_us),
            ));
        }
        Ok(())
    }
}

/// The outcome of asking for one privilege.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "outcome", content = "message")]
pub enum Privilege {
    /// Not asked for.
    NotRequested,
    /// Granted.
    Granted,
    /// Refused by the system (EPERM): running without it.
    NotPermitted(String),
    /// Failed for another reason: running without it.
    Failed(String),
}

impl Privilege {
    fn from_errno(what: &str, errno: i32) -> Self {
        let error = std::io::Error::from_raw_os_error(errno);
        if errno == libc::EPERM {
            let message = format!(
                "{what} not permitted ({error}); continuing without it (needs root, \
                 CAP_SYS_NICE/CAP_IPC_LOCK, or rtprio/memlock limits in limits.conf)"
            );
            tracing::warn!("{message}");
            Privilege::NotPermitted(message)
        } else {
            let message = format!("{what} failed ({error}); continuing without it");
            tracing::warn!("{message}");
            Privilege::Failed(message)
        }
    }

    /// A short label: `not requested`, `granted`, `NOT PERMITTED`, `FAILED`.
    pub fn label(&self) -> &'static str {
        match self {
            Privilege::NotRequested => "not requested",
            Privilege::Granted => "granted",
            Privilege::NotPermitted(_) => "NOT PERMITTED",
            Privilege::Failed(_) => "FAILED",
        }
    }

    /// The warning, where the privilege was asked for and refused.
    pub fn warning(&self) -> Option<&str> {
        match self {
            Privilege::NotPermitted(m) | Privilege::Failed(m) => Some(m),
            Privilege::NotRequested | Privilege::Granted => None,
        }
    }
}

/// Sets SCHED_FIFO at `priority` for the calling thread.
pub fn set_thread_fifo(priority: u8) -> Privilege {
    let param = libc::sched_param {
        sched_priority: i32::from(priority),
    };
    // SAFETY: the calling thread's own handle and a pointer to a live sched_param.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Privilege::Granted
    } else {
        Privilege::from_errno(&format!("SCHED_FIFO priority {priority}"), rc)
    }
}

/// Locks the process's current and future memory.
pub fn lock_all_memory() -> Privilege {
    // SAFETY: mlockall takes flags only.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Privilege::Granted
    } else {
        let errno = std::io::Error::last_os_error().raw_os_error().unwrap_or(0);
        // ENOMEM from mlockall means the memlock limit is too low: a permission matter too.
        let errno = if errno == libc::ENOMEM {
            libc::EPERM
        } else {
            errno
        };
        Privilege::from_errno("mlockall", errno)
    }
}

/// The calling thread's timer slack, ns.
pub fn timer_slack_ns() -> u64 {
    // SAFETY: PR_GET_TIMERSLACK takes no pointer and returns the slack.
    let rc = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
    u64::try_from(rc).unwrap_or(0)
}

/// Sets the calling thread's timer slack (ns, ≥ 1); returns the slack now in force.
pub fn set_timer_slack_ns(slack_ns: u64) -> u64 {
    let slack = libc::c_ulong::try_from(slack_ns.max(1)).unwrap_or(libc::c_ulong::MAX);
    // SAFETY: PR_SET_TIMERSLACK takes the slack by value; no pointers.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, slack, 0, 0, 0) };
    if rc != 0 {
        tracing::warn!(
            "setting the timer slack to {slack_ns} ns failed ({}); continuing with {} ns",
            std::io::Error::last_os_error(),
            timer_slack_ns()
        );
    }
    timer_slack_ns()
}

/// What [`apply`] obtained.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RealtimeOutcome {
    /// SCHED_FIFO for the calling thread.
    pub sched_fifo: Privilege,
    /// Memory locking.
    pub lock_memory: Privilege,
    /// The thread's timer slack after applying, ns (recent kernels report 0 under SCHED_FIFO:
    /// real-time threads get no slack).
    pub timer_slack_ns: u64,
}

impl RealtimeOutcome {
    /// The warnings for what was asked for and refused.
    pub fn warnings(&self) -> impl Iterator<Item = &str> {
        [self.sched_fifo.warning(), self.lock_memory.warning()]
            .into_iter()
            .flatten()
    }
}

/// Applies `options` to the calling thread (priority, timer slack) and the process (memory);
/// never fails: what was refused is in the outcome and in a warning.
pub fn apply(options: &RealtimeOptions) -> RealtimeOutcome {
    set_timer_slack_ns(options.timer_slack_ns);
    let sched_fifo = options
        .fifo_priority()
        .map_or(Privilege::NotRequested, set_thread_fifo);
    RealtimeOutcome {
        sched_fifo,
        lock_memory: if options.lock_memory {
            lock_all_memory()
        } else {
            Privilege::NotRequested
        },
        timer_slack_ns: timer_slack_ns(),
    }
}

/// [`apply`] for the calling thread, undone on drop: the thread's scheduling policy and priority
/// and its timer slack are restored, and memory is unlocked if this guard locked it.
#[derive(Debug)]
pub struct ThreadRealtime {
    outcome: RealtimeOutcome,
    policy: libc::c_int,
    param: libc::sched_param,
    slack_ns: u64,
}

impl ThreadRealtime {
    /// Applies `options` to the calling thread; the guard must be dropped on the same thread.
    pub fn apply(options: &RealtimeOptions) -> Self {
        let mut policy = libc::SCHED_OTHER;
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: the calling thread's own handle and pointers to live locals.
        let rc =
            unsafe { libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) };
        if rc != 0 {
            policy = libc::SCHED_OTHER;
            param.sched_priority = 0;
        }
        let slack_ns = timer_slack_ns();
        ThreadRealtime {
            outcome: apply(options),
            policy,
            param,
            slack_ns,
        }
    }

    /// What was obtained.
    pub fn outcome(&self) -> &RealtimeOutcome {
        &self.outcome
    }
}

impl Drop for ThreadRealtime {
    fn drop(&mut self) {
        if self.outcome.sched_fifo == Privilege::Granted {
            // SAFETY: the calling thread's own handle and a pointer to a live sched_param.
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), self.policy, &self.param) };
        }
        if self.outcome.lock_memory == Privilege::Granted {
            // SAFETY: munlockall takes no arguments.
            unsafe { libc::munlockall() };
        }
        if self.slack_ns > 0 {
            set_timer_slack_ns(self.slack_ns);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_requested_nothing_done_but_the_slack() {
        let outcome = std::thread::spawn(|| apply(&RealtimeOptions::default()))
            .join()
            .unwrap();
        assert_eq!(outcome.sched_fifo, Privilege::NotRequested);
        assert_eq!(outcome.lock_memory, Privilege::NotRequested);
        assert_eq!(outcome.timer_slack_ns, DEFAULT_TIMER_SLACK_NS);
        assert_eq!(outcome.warnings().count(), 0);
    }

    #[test]
    fn fifo_is_granted_or_refused_with_a_message() {
        // Run on a scratch thread so that a grant does not change the test harness's thread.
        let outcome = std::thread::spawn(|| set_thread_fifo(10)).join().unwrap();
        match outcome {
            Privilege::Granted => {}
            Privilege::NotPermitted(m) | Privilege::Failed(m) => {
                assert!(m.contains("SCHED_FIFO priority 10"), "{m}")
            }
            Privilege::NotRequested => panic!("asked for"),
        }
    }

    #[test]
    fn the_guard_restores_the_thread() {
        std::thread::spawn(|| {
            let before = timer_slack_ns();
            assert_ne!(before, 7, "a fresh thread has the process default");
            {
                let guard = ThreadRealtime::apply(&RealtimeOptions {
                    sched_fifo: true,
                    priority: 12,
                    timer_slack_ns: 7,
                    ..RealtimeOptions::default()
                });
                let granted = guard.outcome().sched_fifo == Privilege::Granted;
                let slack = timer_slack_ns();
                assert!(slack == 7 || (granted && slack == 0), "slack {slack}");
                assert_eq!(guard.outcome().timer_slack_ns, slack);
                assert_ne!(guard.outcome().sched_fifo, Privilege::NotRequested);
            }
            assert_eq!(timer_slack_ns(), before);
            let mut policy = -1;
            let mut param = libc::sched_param { sched_priority: -1 };
            // SAFETY: own thread, live locals.
            unsafe { libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) };
            assert_eq!(policy, libc::SCHED_OTHER);
            assert_eq!(param.sched_priority, 0);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn the_table_parses_old_and_new_keys() {
        let off: RealtimeOptions = toml::from_str("").unwrap();
        assert_eq!(off, RealtimeOptions::default());
        assert_eq!(off.fifo_priority(), None);
        // The experiment file's keys before the schemas were merged (as written into every
        // results/*/config.toml): still read.
        let old: RealtimeOptions =
            toml::from_str("sched_fifo = false\npriority = 0\nmlockall = true").unwrap();
        assert_eq!(old.fifo_priority(), None);
        assert!(old.lock_memory);
        assert!(old.validate().is_ok());
        let zero: RealtimeOptions = toml::from_str("sched_fifo = true\npriority = 0").unwrap();
        assert_eq!(zero.validate().unwrap_err().key, "realtime.priority");
        let new: RealtimeOptions = toml::from_str(
            "sched_fifo = true\npriority = 42\nlock_memory = true\nspin_us = 200\nphase_lock = false",
        )
        .unwrap();
        assert_eq!(new.fifo_priority(), Some(42));
        assert_eq!(new.spin_ns(), 200_000);
        assert!(!new.phase_lock);
        // `rig plant`'s old struct key is refused by name.
        let e = toml::from_str::<RealtimeOptions>("sched_fifo_priority = 80").unwrap_err();
        assert!(e.to_string().contains("sched_fifo_priority"), "{e}");
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        let cases = [
            (
                RealtimeOptions {
                    priority: 100,
                    ..Default::default()
                },
                "realtime.priority",
            ),
            (
                RealtimeOptions {
                    timer_slack_ns: 0,
                    ..Default::default()
                },
                "realtime.timer_slack_ns",
            ),
            (
                RealtimeOptions {
                    spin_us: 5_000,
                    ..Default::default()
                },
                "realtime.spin_us",
            ),
            (
                RealtimeOptions {
                    phase_offset_us: 9_000,
                    ..Default::default()
                },
                "realtime.phase_offset_us",
            ),
            (
                RealtimeOptions {
                    phase_step_max_us: 0,
                    ..Default::default()
                },
                "realtime.phase_step_max_us",
            ),
        ];
        for (bad, key) in cases {
            assert_eq!(bad.validate().unwrap_err().key, key);
        }
        let ok = RealtimeOptions::with_privileges(Some(99), true);
        assert!(ok.validate().is_ok());
        assert_eq!(ok.fifo_priority(), Some(99));
    }
}
