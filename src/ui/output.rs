//! The terminal's output on a thread of its own: the bytes of a frame are gathered in
//! memory and handed over whole when ratatui flushes, and a writer thread writes them
//! to the terminal. The explorer's loop so never waits while a slow terminal reads a
//! large frame (a sixel picture of a big packing is most of a megabyte), and it draws
//! the next frame only once the last one has been written ([`OutputStatus::busy`]), so
//! no queue of stale frames builds up. The time the terminal took to accept each frame
//! is kept ([`OutputStatus::last_write`]) and shown beside the drawing time.
//!
//! Only writing moves to the thread: the terminal's modes (raw mode, the alternate
//! screen, mouse capture), its size and its input stay with the caller, which must
//! [`Output::finish`] (or drop) the output before it restores the terminal.

use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

/// What the writer thread tells the loop.
#[derive(Debug, Default)]
struct Shared {
    /// Frames handed over and not yet written.
    pending: AtomicUsize,
    /// Frames written.
    written: AtomicU64,
    /// The last frame's writing time (µs).
    last_write_us: AtomicU64,
    /// A write failed (the terminal is gone); the error, for the next flush.
    failed: AtomicBool,
    error: Mutex<Option<io::Error>>,
}

/// The loop's view of the writer: whether it is still writing, and how long frames take.
#[derive(Clone, Debug)]
pub struct OutputStatus(Arc<Shared>);

impl OutputStatus {
    /// True while a frame handed over has not been written yet.
    pub fn busy(&self) -> bool {
        self.0.pending.load(Ordering::Acquire) > 0
    }

    /// The number of frames written so far and the time the terminal took to accept
    /// the last of them (ms); `None` before the first.
    pub fn last_write(&self) -> Option<(u64, f64)> {
        // The time is stored before the count is raised.
        let n = self.0.written.load(Ordering::Acquire);
        (n > 0).then(|| (n, self.0.last_write_us.load(Ordering::Relaxed) as f64 / 1e3))
    }
}

/// A writer for ratatui's backend that hands each flushed frame to the writer thread.
pub struct Output {
    buf: Vec<u8>,
    tx: Option<Sender<Vec<u8>>>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl Output {
    /// An output writing to `sink` (the terminal's stdout) on a new thread.
    pub fn spawn<W: Write + Send + 'static>(sink: W) -> Output {
        let shared = Arc::new(Shared::default());
        let (tx, rx) = channel();
        let s = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("grains-terminal".into())
            .spawn(move || write_frames(sink, &rx, &s))
            .ok();
        Output {
            buf: Vec::with_capacity(1 << 16),
            tx: thread.is_some().then_some(tx),
            shared,
            thread,
        }
    }

    /// The loop's view of this output.
    pub fn status(&self) -> OutputStatus {
        OutputStatus(Arc::clone(&self.shared))
    }

    /// Writes what is left and waits for the writer thread to end.
    pub fn finish(&mut self) {
        let _ = self.flush();
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        self.finish();
    }
}

impl Write for Output {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(bytes);
        Ok(bytes.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.shared.failed.load(Ordering::Acquire) {
            let e = self.shared.error.lock().ok().and_then(|mut e| e.take());
            return Err(e.unwrap_or_else(|| io::Error::other("the terminal's output failed")));
        }
        if self.buf.is_empty() {
            return Ok(());
        }
        let Some(tx) = &self.tx else {
            return Err(io::Error::other("the terminal's writer has stopped"));
        };
        let frame = std::mem::replace(&mut self.buf, Vec::with_capacity(1 << 16));
        self.shared.pending.fetch_add(1, Ordering::AcqRel);
        tx.send(frame).map_err(|_| {
            self.shared.pending.fetch_sub(1, Ordering::AcqRel);
            io::Error::other("the terminal's writer has stopped")
        })
    }
}

/// The writer thread: each frame written and flushed whole, its time kept; after a
/// failure the frames are dropped (the loop learns of it at its next flush).
fn write_frames<W: Write>(mut sink: W, rx: &Receiver<Vec<u8>>, s: &Shared) {
    for frame in rx {
        if !s.failed.load(Ordering::Acquire) {
            let t = Instant::now();
            let done = sink.write_all(&frame).and_then(|()| sink.flush());
            let us = t.elapsed().as_micros() as u64;
            s.last_write_us.store(us, Ordering::Relaxed);
            s.written.fetch_add(1, Ordering::Release);
            if let Err(e) = done {
                if let Ok(mut slot) = s.error.lock() {
                    *slot = Some(e);
                }
                s.failed.store(true, Ordering::Release);
            }
        }
        s.pending.fetch_sub(1, Ordering::AcqRel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc::sync_channel;

    /// A sink that blocks each write until the test lets it go, and records the bytes.
    struct Gate {
        go: Receiver<()>,
        seen: Arc<Mutex<Vec<u8>>>,
    }

    impl Write for Gate {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            self.go.recv().map_err(|_| io::Error::other("closed"))?;
            self.seen.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_frame_is_handed_over_at_flush_and_the_output_is_busy_until_it_is_written() {
        let (go, rx) = sync_channel(0);
        let seen = Arc::new(Mutex::new(Vec::new()));
        let mut out = Output::spawn(Gate {
            go: rx,
            seen: Arc::clone(&seen),
        });
        let status = out.status();
        out.write_all(b"frame one").unwrap();
        assert!(!status.busy(), "nothing is handed over before the flush");
        out.flush().unwrap();
        assert!(
            status.busy(),
            "the writer holds the frame until the terminal takes it"
        );
        go.send(()).unwrap();
        out.finish();
        assert!(!status.busy());
        assert_eq!(status.last_write().map(|w| w.0), Some(1));
        assert_eq!(seen.lock().unwrap().as_slice(), b"frame one");
    }

    struct Broken;

    impl Write for Broken {
        fn write(&mut self, _: &[u8]) -> io::Result<usize> {
            Err(io::Error::new(io::ErrorKind::BrokenPipe, "hung up"))
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_failed_write_is_reported_at_the_next_flush() {
        let mut out = Output::spawn(Broken);
        let status = out.status();
        out.write_all(b"x").unwrap();
        out.flush().unwrap();
        while status.busy() {
            std::thread::yield_now();
        }
        out.write_all(b"y").unwrap();
        let e = out.flush().unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::BrokenPipe);
    }
}
