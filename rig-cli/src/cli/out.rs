//! Standard output and standard error that never panic.
//!
//! `println!` and `eprintln!` panic when their stream is a closed pipe (EPIPE: `rig … | head -1`)
//! or a full device (ENOSPC: `rig … > /dev/full`). Every command writes its standard output
//! through [`Out`], whose writes return a [`StdoutError`], and its messages to standard error
//! through [`note!`](crate::cli::out::note), which drops what cannot be written.
//!
//! One behaviour for every command (README, "Exit codes"): a failed write to standard output ends
//! the command with exit 5. A closed pipe is the reader's choice, so it ends quietly (no message);
//! any other write error (a full disk) is printed as an error. Where standard output is only
//! informational (`rig run`, `rig summarize`), the work goes on to the end — every run folder and
//! the campaign's comparison are written — and the command then exits 5.

use std::fmt;
use std::io::{self, Write};

/// A write to standard output failed.
#[derive(Debug, thiserror::Error)]
#[error("writing to standard output")]
pub struct StdoutError(#[source] io::Error);

impl StdoutError {
    /// Whether the reader closed its end of the pipe (EPIPE): a quiet end, not an error to show.
    pub fn is_closed_pipe(&self) -> bool {
        self.0.kind() == io::ErrorKind::BrokenPipe
    }
}

/// Whether an error chain holds a [`StdoutError`] for a closed pipe.
pub fn is_closed_pipe(error: &anyhow::Error) -> bool {
    error
        .chain()
        .filter_map(|e| e.downcast_ref::<StdoutError>())
        .any(StdoutError::is_closed_pipe)
}

/// Standard output, locked, with fallible writes: use `write!`/`writeln!` and `?`.
///
/// After the first failed write every later write fails at once with the same error (nothing
/// more is written), and [`Out::finish`] returns it.
pub struct Out {
    lock: io::StdoutLock<'static>,
    failed: Option<io::Error>,
}

impl Default for Out {
    fn default() -> Self {
        Self::new()
    }
}

impl Out {
    /// Locks standard output.
    pub fn new() -> Self {
        Self {
            lock: io::stdout().lock(),
            failed: None,
        }
    }

    /// Writes formatted text (what `write!` and `writeln!` call).
    pub fn write_fmt(&mut self, args: fmt::Arguments<'_>) -> Result<(), StdoutError> {
        self.check()?;
        let result = self.lock.write_fmt(args);
        self.record(result)
    }

    /// Informational output that must not stop the work: runs `print`; a failure is remembered
    /// (later writes are skipped and [`Out::finish`] returns it) and the caller carries on.
    pub fn inform(&mut self, print: impl FnOnce(&mut Self) -> Result<(), StdoutError>) {
        // Only `Out` makes a `StdoutError`, and it keeps the error in `self.failed`.
        let _ = print(self);
    }

    /// Whether a write has failed (every later write is skipped).
    pub fn has_failed(&self) -> bool {
        self.failed.is_some()
    }

    /// Flushes and returns the first write error, if any.
    pub fn finish(mut self) -> Result<(), StdoutError> {
        match self.failed.take() {
            Some(e) => Err(StdoutError(e)),
            None => {
                let result = self.lock.flush();
                self.record(result)
            }
        }
    }

    fn check(&self) -> Result<(), StdoutError> {
        match &self.failed {
            Some(e) => Err(StdoutError(same_error(e))),
            None => Ok(()),
        }
    }

    fn record(&mut self, result: io::Result<()>) -> Result<(), StdoutError> {
        result.map_err(|e| {
            let copy = same_error(&e);
            self.failed = Some(e);
            StdoutError(copy)
        })
    }
}

/// An error like `e` (its OS error code, else its kind): `io::Error` is not `Clone`.
fn same_error(e: &io::Error) -> io::Error {
    e.raw_os_error()
        .map_or_else(|| e.kind().into(), io::Error::from_raw_os_error)
}

/// Writes a line to standard error, like `eprintln!`, but never panics: a line that cannot be
/// written (standard error closed or full) is dropped.
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}
pub(crate) use note;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closed_pipe_is_quiet_and_other_errors_are_not() {
        let closed = StdoutError(io::ErrorKind::BrokenPipe.into());
        assert!(closed.is_closed_pipe());
        assert!(is_closed_pipe(
            &anyhow::Error::new(closed).context("printing")
        ));
        let full = StdoutError(io::Error::from_raw_os_error(libc::ENOSPC));
        assert!(!full.is_closed_pipe());
        let plain = anyhow::Error::new(io::Error::from(io::ErrorKind::BrokenPipe));
        assert!(!is_closed_pipe(&plain), "only standard output's own errors");
    }
}
