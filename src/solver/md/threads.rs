//! Whether a step of MD runs its stages on all of the pool's threads or on one: timed
//! while the run goes, not guessed. Both give the same bits (fixed chunks, ordered
//! sums), so the choice is free to follow the machine.
//!
//! A second thread pays only when a step has enough work to split, and what is enough
//! depends on the machine and its load: on a shared two-core machine the same step of
//! 5 000 disks ran 1.4× faster on two threads one minute and 1.9× slower the next.
//! So a step below a floor of work (`DEFAULT_PARALLEL_MIN_WORK`) runs on one thread,
//! and above it every [`PERIOD`] steps begin with [`PROBE`] steps on all threads and
//! `PROBE` on one; the rest of the period takes whichever had the smaller median
//! duration. A step's duration is the time from the start of its force pass to the
//! start of the next one's, which includes the detection and what the caller does
//! between steps (the same for both); the first step of each probe is left out, and
//! the median keeps a list rebuild out of the comparison.
//!
//! This module does not decide how the work is split (the fixed chunks of `forces` and
//! `update`), nor report the choice.

use std::time::Instant;

/// Steps between two probes.
pub(super) const PERIOD: u64 = 1000;
/// Steps of each probe (on all threads, then on one).
pub(super) const PROBE: usize = 8;

/// The timing of the probes and the choice they made.
#[derive(Debug, Default)]
pub(super) struct ThreadChoice {
    /// This step's place in the period.
    k: u64,
    /// When the previous step's force pass started, and its probe slot, if it had one.
    last: Option<(Instant, Option<usize>)>,
    /// Probe durations (s): slots `0..PROBE` on all threads, `PROBE..2 PROBE` on one.
    samples: [f64; 2 * PROBE],
    /// The choice for the steps after the probes.
    parallel: bool,
}

impl ThreadChoice {
    /// Whether the step that starts now runs on all threads: `eligible` says the pool
    /// has several threads and the step enough work; `always` skips the timing.
    pub(super) fn next(&mut self, eligible: bool, always: bool) -> bool {
        let now = Instant::now();
        if let Some((t0, Some(slot))) = self.last {
            self.samples[slot] = (now - t0).as_secs_f64();
        }
        let k = self.k;
        self.k = (k + 1) % PERIOD;
        let (parallel, slot) = if !eligible {
            (false, None)
        } else if always {
            (true, None)
        } else if (k as usize) < 2 * PROBE {
            ((k as usize) < PROBE, Some(k as usize))
        } else {
            if k as usize == 2 * PROBE {
                self.parallel =
                    median(&self.samples[1..PROBE]) < median(&self.samples[PROBE + 1..]);
            }
            (self.parallel, None)
        };
        self.last = Some((now, slot));
        parallel
    }
}

/// The median of at most [`PROBE`] durations, sorted in a copy on the stack: a step
/// allocates nothing.
fn median(x: &[f64]) -> f64 {
    let mut v = [0.0; PROBE];
    let v = &mut v[..x.len()];
    v.copy_from_slice(x);
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probes_both_then_keeps_the_faster_and_probes_again() {
        let mut c = ThreadChoice::default();
        let modes: Vec<bool> = (0..2 * PERIOD).map(|_| c.next(true, false)).collect();
        for k in [0, PERIOD] {
            let k = k as usize;
            assert!(modes[k..k + PROBE].iter().all(|&m| m), "all threads first");
            assert!(
                modes[k + PROBE..k + 2 * PROBE].iter().all(|&m| !m),
                "then one"
            );
        }
        // After the probes, one choice for the rest of the period.
        let rest = &modes[2 * PROBE..PERIOD as usize];
        assert!(rest.iter().all(|&m| m == rest[0]));
        // Not eligible: one thread, whatever was measured; `always`: all threads.
        assert!(!c.next(false, false));
        assert!(c.next(true, true));
    }

    /// Steps that take `par` or `seq` milliseconds as they run on all threads or on
    /// one: after the probes the faster is kept.
    fn choice_after_probes(par: u64, seq: u64) -> bool {
        let mut c = ThreadChoice::default();
        let mut mode = false;
        for _ in 0..=2 * PROBE {
            mode = c.next(true, false);
            std::thread::sleep(std::time::Duration::from_millis(if mode {
                par
            } else {
                seq
            }));
        }
        mode
    }

    #[test]
    fn keeps_the_mode_whose_probe_steps_were_faster() {
        // 1 against 20 ms: a loaded machine may oversleep by a few milliseconds, not
        // on most of the probe's steps by twenty.
        assert!(!choice_after_probes(20, 1), "one thread was faster");
        assert!(choice_after_probes(1, 20), "all threads were faster");
    }

    #[test]
    fn the_median_ignores_one_slow_step() {
        assert_eq!(median(&[1.0, 9.0, 2.0]), 2.0);
    }
}
