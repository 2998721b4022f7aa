//! Optional real-time privileges: SCHED_FIFO priority for a loop's thread and locking the
//! process's memory (`mlockall`). Both are options; where the system does not permit them (EPERM
//! without CAP_SYS_NICE / CAP_IPC_LOCK or an rtprio/memlock limit) the loop says so and carries
//! on with normal scheduling.

use serde::{Deserialize, Serialize};

use crate::config::{InvalidValue, Validate};

/// The `[realtime]` options (experiment file, `rig plant`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeOptions {
    /// SCHED_FIFO priority (1–99) for the loop threads; absent: normal scheduling.
    #[serde(default)]
    pub sched_fifo_priority: Option<u8>,
    /// Lock all current and future memory of the process (`mlockall`).
    #[serde(default)]
    pub lock_memory: bool,
}

impl Validate for RealtimeOptions {
    fn validate(&self) -> Result<(), InvalidValue> {
        match self.sched_fifo_priority {
            Some(p) if !(1..=99).contains(&p) => Err(InvalidValue::new(
                "realtime.sched_fifo_priority",
                format!("must be 1..=99, got {p}"),
            )),
            _ => Ok(()),
        }
    }
}

/// SCHED_FIFO priority used when an experiment asks for SCHED_FIFO without a priority: high
/// enough to preempt ordinary real-time helpers (IRQ threads run at 50), below the kernel's
/// watchdog threads (99).
pub const DEFAULT_FIFO_PRIORITY: u8 = 80;

impl From<&crate::experiment::spec::RealtimeConfig> for RealtimeOptions {
    /// The experiment file's `[realtime]` table (`sched_fifo`, `priority` with 0 = default,
    /// `mlockall`) as loop options.
    fn from(c: &crate::experiment::spec::RealtimeConfig) -> Self {
        RealtimeOptions {
            sched_fifo_priority: c.sched_fifo.then_some(if c.priority == 0 {
                DEFAULT_FIFO_PRIORITY
            } else {
                c.priority
            }),
            lock_memory: c.mlockall,
        }
    }
}

/// The outcome of asking for one privilege.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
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

/// What [`apply`] obtained.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RealtimeOutcome {
    /// SCHED_FIFO for the calling thread.
    pub sched_fifo: Privilege,
    /// Memory locking.
    pub lock_memory: Privilege,
}

/// Applies `options` to the calling thread (priority) and the process (memory); never fails:
/// what was refused is in the outcome and in a warning.
pub fn apply(options: &RealtimeOptions) -> RealtimeOutcome {
    RealtimeOutcome {
        sched_fifo: options
            .sched_fifo_priority
            .map_or(Privilege::NotRequested, set_thread_fifo),
        lock_memory: if options.lock_memory {
            lock_all_memory()
        } else {
            Privilege::NotRequested
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_requested_nothing_done() {
        let outcome = apply(&RealtimeOptions::default());
        assert_eq!(outcome.sched_fifo, Privilege::NotRequested);
        assert_eq!(outcome.lock_memory, Privilege::NotRequested);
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
    fn the_experiment_files_realtime_table_maps_to_options() {
        use crate::experiment::spec::RealtimeConfig;
        let off = RealtimeOptions::from(&RealtimeConfig::default());
        assert_eq!(off, RealtimeOptions::default());
        let on = RealtimeOptions::from(&RealtimeConfig {
            sched_fifo: true,
            priority: 0,
            mlockall: true,
        });
        assert_eq!(on.sched_fifo_priority, Some(DEFAULT_FIFO_PRIORITY));
        assert!(on.lock_memory);
        let chosen = RealtimeOptions::from(&RealtimeConfig {
            sched_fifo: true,
            priority: 42,
            mlockall: false,
        });
        assert_eq!(chosen.sched_fifo_priority, Some(42));
    }

    #[test]
    fn priority_out_of_range_names_the_key() {
        let bad = RealtimeOptions {
            sched_fifo_priority: Some(0),
            lock_memory: false,
        };
        let e = bad.validate().unwrap_err();
        assert_eq!(e.key, "realtime.sched_fifo_priority");
        let ok = RealtimeOptions {
            sched_fifo_priority: Some(99),
            lock_memory: true,
        };
        assert!(ok.validate().is_ok());
    }
}
