//! A one-line progress bar on stderr (only when stderr is a terminal).

use std::io::{IsTerminal, Write};
use std::time::Instant;

pub struct Progress {
    enabled: bool,
    start: Instant,
    last: Instant,
}

impl Progress {
    pub fn new(quiet: bool) -> Self {
        Self {
            enabled: !quiet && std::io::stderr().is_terminal(),
            start: Instant::now(),
            last: Instant::now(),
        }
    }

    /// Simulated time `t` of `end`, `steps` taken, a phase label.
    pub fn update(&mut self, t: f64, end: f64, steps: u64, phase: &str) {
        if !self.enabled || self.last.elapsed().as_millis() < 200 {
            return;
        }
        self.last = Instant::now();
        let el = self.start.elapsed().as_secs_f64();
        let frac = (t / end).clamp(0.0, 1.0);
        let rate = steps as f64 / el.max(1e-9);
        let eta = if frac > 0.0 {
            el * (1.0 - frac) / frac
        } else {
            0.0
        };
        let w = 30;
        let filled = (frac * w as f64) as usize;
        eprint!(
            "\r[{}{}] t = {t:.3}/{end:.1} s  {rate:>8.0} steps/s  ETA ≤ {eta:>5.0} s  {phase:<10}",
            "#".repeat(filled),
            " ".repeat(w - filled)
        );
        let _ = std::io::stderr().flush();
    }

    pub fn finish(&mut self) {
        if self.enabled {
            eprint!("\r{}\r", " ".repeat(100));
            let _ = std::io::stderr().flush();
        }
    }
}
