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

/// A study's progress as log lines on stderr (one per job started, cached or finished).
pub struct Log;

impl scmflow::study::Progress for Log {
    fn cached(&self, done: usize, total: usize, key: &str) {
        eprintln!("  [{:>3}/{total}] {key:<28} cached", done + 1);
    }
    fn started(&self, key: &str, elapsed: f64) {
        eprintln!("  [start] {key:<28} ({elapsed:.0} s elapsed)");
    }
    fn finished(&self, done: usize, total: usize, c: &scmflow::study::Cached, seconds: f64) {
        self.finished_eta(done, total, c, seconds, None);
    }
    fn finished_eta(
        &self,
        done: usize,
        total: usize,
        c: &scmflow::study::Cached,
        seconds: f64,
        remaining: Option<f64>,
    ) {
        let what = match (&c.error, &c.outcome) {
            (Some(e), _) => format!("FAILED: {e}"),
            (_, Some(o)) => match (o.spread_mm, o.funnel_time_s) {
                (Some([a, b]), _) => format!("spread {a:.0} x {b:.0} mm"),
                (_, Some(t)) => format!("funnel t = {t:.2} s"),
                _ => "done".into(),
            },
            _ => "done".into(),
        };
        // The batch's time left, once some run has set its pace (an estimate that errs long).
        let left = match remaining {
            Some(r) if done + 1 < total => format!("; batch ≈ {} left", duration(r)),
            _ => String::new(),
        };
        eprintln!(
            "  [{:>3}/{total}] {:<28} {what} in {seconds:.0} s{left}",
            done + 1,
            c.key
        );
    }
    fn note(&self, line: &str) {
        eprintln!("{line}");
    }
}

/// A duration for a person: seconds under two minutes, then minutes, then hours.
fn duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}
