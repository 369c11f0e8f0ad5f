//! SIGTERM and SIGHUP (the terminal closed, a `kill`) turned into the explorer's quit:
//! the handler only records which signal came; the event loop, which wakes at every
//! tick, then quits exactly as the `q` key does — the worker stops, the recording is
//! synced, the terminal restored. Without this the default action kills the process
//! with the terminal left in raw mode and the last frames unsynced.
//!
//! A terminal that hangs up without the signal reaching us (seen by the terminal
//! input thread) quits the same way.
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

/// Records a hang-up of the terminal found by other means than the signal (the
/// terminal input thread sees it), so that the loop quits as on SIGHUP.
pub fn note_hang_up() {
    #[cfg(unix)]
    RECEIVED.store(libc::SIGHUP, Ordering::SeqCst);
}

/// Whether the terminal on standard input has hung up, waiting at most `wait` for
/// something to happen on it (false when nothing did, or input is waiting).
pub fn terminal_hung_up(wait: std::time::Duration) -> bool {
    #[cfg(unix)]
    {
        let mut fd = libc::pollfd {
            fd: libc::STDIN_FILENO,
            events: libc::POLLIN,
            revents: 0,
        };
        let ms = wait.as_millis().min(i32::MAX as u128) as libc::c_int;
        // SAFETY: one valid pollfd, its count 1; poll only writes `revents`.
        let n = unsafe { libc::poll(&mut fd, 1, ms) };
        n > 0 && fd.revents & (libc::POLLHUP | libc::POLLERR | libc::POLLNVAL) != 0
    }
    #[cfg(not(unix))]
    {
        std::thread::sleep(wait);
        false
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
