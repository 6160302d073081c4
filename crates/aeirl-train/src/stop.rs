//! Stopping a run when asked: once [`catch_signals`] is called, SIGTERM or SIGINT (Ctrl-C, a sweep
//! stopping its workers, a Slurm time limit) makes the training loop finish the iteration under way,
//! save a resumable checkpoint and end with [`Stopped`], so that `--resume` loses nothing. A second
//! signal ends the process at once (the default action).

// Unsafe code here: installing the SIGTERM/SIGINT handler is a libc call.
#![allow(unsafe_code)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicI32, Ordering};

static REQUESTED: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(signal: libc::c_int) {
    REQUESTED.store(signal, Ordering::SeqCst);
    // A second one ends the process at once (a Ctrl-C that did not wait for the save).
    // SAFETY: signal() is async-signal-safe.
    unsafe {
        libc::signal(signal, libc::SIG_DFL);
    }
}

/// Makes SIGTERM and SIGINT ask the training loop to stop (for the process's whole life).
pub fn catch_signals() {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGTERM, handler);
        libc::signal(libc::SIGINT, handler);
    }
}

/// The signal that asked the run to stop, if one has.
pub fn requested() -> Option<i32> {
    match REQUESTED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Asks the loop to stop as a signal would (for tests and embedding programs).
pub fn request(signal: i32) {
    REQUESTED.store(signal, Ordering::SeqCst);
}

/// The end of a run that was asked to stop, its state saved.
#[derive(Debug)]
pub struct Stopped {
    pub signal: i32,
    pub env_steps: u64,
    pub iteration: u64,
    /// Where the state was saved.
    pub checkpoint: PathBuf,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "stopped by signal {} at env step {} (iteration {}); the state is saved in {} and --resume continues from it",
            self.signal,
            self.env_steps,
            self.iteration,
            self.checkpoint.display()
        )
    }
}

impl std::error::Error for Stopped {}
