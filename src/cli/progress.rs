//! Progress of the headless commands on stderr: an indicatif bar or spinner when stderr
//! is a terminal, plain lines at most every 5 s otherwise (where the command wants
//! them), nothing when asked to be quiet (`--json`).
//!
//! Each command's observer of the run loop decides what to say and how often; this
//! file only shows it. Progress is read-only: it never changes what is computed.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Plain lines come at most this often.
const PLAIN_EVERY: Duration = Duration::from_secs(5);

/// A bar, plain lines, or nothing.
#[derive(Debug)]
pub struct Progress {
    bar: Option<ProgressBar>,
    plain: Option<String>,
    last: Instant,
}

impl Progress {
    /// Progress for a command that shows it when `show`: `bar()` (styled with
    /// `template`, or `fallback` if the template does not parse) when stderr is a
    /// terminal; otherwise lines `"{label}: …"` if `plain` is given.
    pub fn new(
        show: bool,
        bar: impl FnOnce() -> ProgressBar,
        template: &str,
        fallback: ProgressStyle,
        plain: Option<String>,
    ) -> Progress {
        let terminal = show && std::io::stderr().is_terminal();
        let bar = terminal.then(|| {
            let b = bar();
            b.set_style(ProgressStyle::with_template(template).unwrap_or(fallback));
            b
        });
        Progress {
            bar,
            plain: plain.filter(|_| show && !terminal),
            last: Instant::now(),
        }
    }

    /// A spinner prefixed with `label` on a terminal, plain lines `"{label}: …"`
    /// otherwise (a phase of `snapshot` or `export`).
    pub fn spinner(label: &str) -> Progress {
        let p = Progress::new(
            true,
            ProgressBar::new_spinner,
            "{spinner} {prefix} [{elapsed_precise}] {msg}",
            ProgressStyle::default_spinner(),
            Some(label.to_string()),
        );
        p.set_prefix(label.to_string());
        p
    }

    /// True when shown as a bar or spinner.
    pub fn is_bar(&self) -> bool {
        self.bar.is_some()
    }

    /// Time since something was last shown (or since the start).
    pub fn since_last(&self) -> Duration {
        self.last.elapsed()
    }

    /// The bar's prefix.
    pub fn set_prefix(&self, prefix: String) {
        if let Some(b) = &self.bar {
            b.set_prefix(prefix);
        }
    }

    /// Shows `msg`: on the bar (at `position`, or ticking the spinner) at once, as a
    /// plain line only if none was printed in the last 5 s.
    pub fn show(&mut self, msg: String, position: Option<u64>) {
        if let Some(b) = &self.bar {
            match position {
                Some(p) => b.set_position(p),
                None => b.tick(),
            }
            b.set_message(msg);
            self.last = Instant::now();
        } else if let Some(label) = &self.plain
            && self.last.elapsed() > PLAIN_EVERY
        {
            eprintln!("{label}: {msg}");
            self.last = Instant::now();
        }
    }

    /// Advances the bar by one.
    pub fn inc(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
    }

    /// Removes the bar.
    pub fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}
