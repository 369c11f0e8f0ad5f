//! SIGTERM and SIGHUP (the terminal closed, a `kill`) turned into the explorer's quit:
//! the handler only records which signal came; the event loop, which wakes at every
//! tick, then quits exactly as the `q` key does — the worker stops, the recording is
//! synced, the terminal restored. Without this the default action kills the process
//! with the terminal left in raw mode and the last frames unsynced.
//!
//! Ctrl-C is not a signal here: the terminal is in raw mode, so it arrives as a key.

use std::sync::atomic::{AtomicI32, Ordering};

/// The last quit signal received, 0 if none.
static RECEIVED: AtomicI32 = AtomicI32::new(0);

extern "C" fn record(signal: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    RECEIVED.store(signal, Ordering::SeqCst);
}

/// Installs the handler for SIGTERM and SIGHUP (once is enough; again is harmless).
pub fn catch_quit_signals() {
    #[cfg(unix)]
    // SAFETY: `record` is an `extern "C"` function that only stores to an atomic, which
    // is async-signal-safe; SIGTERM and SIGHUP are valid signals to handle.
    unsafe {
        let handler = record as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGTERM, handler);
        libc::signal(libc::SIGHUP, handler);
    }
}

/// Gives SIGTERM and SIGHUP their default action back (the process ends), once the
/// explorer has quit.
pub fn restore_default_signals() {
    #[cfg(unix)]
    // SAFETY: SIG_DFL is a valid disposition for both signals.
    unsafe {
        libc::signal(libc::SIGTERM, libc::SIG_DFL);
        libc::signal(libc::SIGHUP, libc::SIG_DFL);
    }
}

/// The quit signal received since the last call, if any (and forgets it).
pub fn take_quit_signal() -> Option<i32> {
    match RECEIVED.swap(0, Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The signal's name for the status line.
pub fn name(signal: i32) -> &'static str {
    match signal {
        libc::SIGTERM => "SIGTERM",
        libc::SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}
