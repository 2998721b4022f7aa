//! The shutdown flag: set by SIGINT, SIGTERM or SIGHUP (signal-hook) or by a request, read every
//! tick.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The signals that request a controlled stop: SIGINT, SIGTERM and SIGHUP.
pub const SHUTDOWN_SIGNALS: [i32; 3] = [
    signal_hook::consts::SIGINT,
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGHUP,
];

/// A shared stop request. Clones share the flag; reading it is one atomic load.
#[derive(Debug, Clone, Default)]
pub struct ShutdownFlag {
    flag: Arc<AtomicBool>,
}

impl ShutdownFlag {
    /// A flag that only [`ShutdownFlag::request`] sets.
    pub fn new() -> Self {
        Self::default()
    }

    /// A flag that SIGINT, SIGTERM and SIGHUP (an ssh disconnect) also set (the handlers stay
    /// installed for the process's life; a second signal does not kill the process, so the
    /// controlled stop can finish).
    pub fn on_signals() -> std::io::Result<Self> {
        let shutdown = Self::new();
        for signal in SHUTDOWN_SIGNALS {
            signal_hook::flag::register(signal, Arc::clone(&shutdown.flag))?;
        }
        Ok(shutdown)
    }

    /// Asks every holder to stop.
    pub fn request(&self) {
        self.flag.store(true, Ordering::SeqCst);
    }

    /// The flag itself (for code that takes an `&AtomicBool`).
    pub fn flag(&self) -> &AtomicBool {
        &self.flag
    }

    /// Whether a stop was requested.
    pub fn is_requested(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_request() {
        let a = ShutdownFlag::new();
        let b = a.clone();
        assert!(!b.is_requested());
        a.request();
        assert!(b.is_requested());
    }

    #[test]
    fn sigterm_and_sighup_set_the_flag() {
        for signal in [libc::SIGTERM, libc::SIGHUP] {
            let flag = ShutdownFlag::on_signals().unwrap();
            // SAFETY: raising a signal whose handler signal-hook has installed in this process.
            let rc = unsafe { libc::raise(signal) };
            assert_eq!(rc, 0);
            assert!(flag.is_requested(), "signal {signal}");
        }
    }
}
