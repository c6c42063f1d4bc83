//! Stage 1: calibrate the base model's f_s on the lab file's calibration tests.
//!
//! f_s such that the σ-weighted mean residual of the calibration tests is zero (the paper's
//! procedure: match the calibration test's spread by f_s), solved against the model's own
//! noise. A bisection chases that noise (near the solution the mortar cone's spread jumps by a
//! σ for 0.05 Pa, and at the screening fidelity by 10σ), so instead: (a) a ladder of f_s values
//! a factor 2 apart (10–640 Pa) finds where the mean residual changes sign; (b) five values
//! across that bracket, each with two fills, give a straight line of the mean residual against
//! ln f_s by least squares, whose zero is the calibrated f_s. Every trial is recorded.

use super::candidates::least_squares;
use super::lab::LabTest;
use super::residuals::residuals;
use super::which::job;
use super::GapError;
use crate::study::{Cached, Override, Runner};

/// One calibration trial: f_s \[Pa\], the fill's seed, the mean residual of the calibration
/// tests \[σ\].
pub type Trial = (f64, u64, f64);

/// The mean z of the calibration tests' end values in one set of runs (one per test).
pub fn mean_z(tests: &[&LabTest], runs: &[Cached]) -> Result<f64, GapError> {
    let mut s = 0.0;
    let mut n = 0.0;
    for (t, c) in tests.iter().zip(runs) {
        // The paper's procedure matches end values (a time series, if any, is left to the
        // diagnosis).
        for r in residuals(t, c.outcome()?)
            .into_iter()
            .filter(|r| r.phase == "final")
        {
            s += r.z;
            n += 1.0;
        }
    }
    if n == 0.0 {
        return Err(GapError::Calibration(
            "the calibration tests have no simulated values to compare".into(),
        ));
    }
    Ok(s / n)
}

/// Calibrate f_s at damping `h` on `cal` (runs with the `extra` overrides); the trials are
/// appended to `trials`.
pub fn calibrate(
    cal: &[&LabTest],
    h: f64,
    extra: &[Override],
    runner: &Runner,
    trials: &mut Vec<Trial>,
) -> Result<f64, GapError> {
    if cal.is_empty() {
        return Err(GapError::Data(
            "no test is marked `calibration = true`".into(),
        ));
    }
    let mut eval = |fs: &[f64], seeds: &[u64]| -> Result<Vec<Trial>, GapError> {
        let mut jobs = Vec::new();
        for &f in fs {
            for &seed in seeds {
                for t in cal {
                    jobs.push(job(t, f, h, seed, extra, None));
                }
            }
        }
        let runs = runner.run(&jobs)?;
        let n = cal.len();
        let mut out = Vec::new();
        for (k, chunk) in runs.chunks(n).enumerate() {
            let (f, seed) = (fs[k / seeds.len()], seeds[k % seeds.len()]);
            let z = mean_z(cal, chunk)?;
            runner.progress.note(&format!(
                "  calibration trial f_s = {f:.3} Pa (fill {seed}): mean residual {z:+.2} sigma"
            ));
            out.push((f, seed, z));
        }
        trials.extend(out.iter().copied());
        Ok(out)
    };
    let ladder: Vec<f64> = (0..7).map(|k| 10.0 * 2f64.powi(k)).collect();
    let first = eval(&ladder, &[1])?;
    let cross = first.windows(2).position(|w| w[0].2 > 0.0 && w[1].2 <= 0.0);
    let Some(k) = cross else {
        return Err(GapError::Calibration(format!(
            "the mean residual of the calibration tests does not change sign over f_s = 10..640 Pa ({}); the model cannot match them by f_s alone",
            first.iter().map(|t| format!("{:.0} Pa: {:+.1}", t.0, t.2)).collect::<Vec<_>>().join(", ")
        )));
    };
    let (lo, hi) = (first[k].0, first[k + 1].0);
    // The bracket's ends are the ladder's own values (exp(ln x) need not give x back, and a
    // value that differs in its last bit is another run under the same cache key).
    let fine: Vec<f64> = (0..5)
        .map(|i| match i {
            0 => lo,
            4 => hi,
            _ => (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / 4.0).exp(),
        })
        .collect();
    let second = eval(&fine, &[1, 2])?;
    let pts: Vec<(f64, f64)> = second
        .iter()
        .map(|t| (t.0.ln(), t.2))
        .chain([(lo.ln(), first[k].2), (hi.ln(), first[k + 1].2)])
        .collect();
    let rows: Vec<Vec<f64>> = pts.iter().map(|p| vec![1.0, p.0 - lo.ln()]).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let c =
        least_squares(&rows, &y).ok_or_else(|| GapError::Calibration("degenerate fit".into()))?;
    if c[1].is_nan() || c[1] >= 0.0 {
        return Err(GapError::Calibration(format!(
            "across {lo:.0}..{hi:.0} Pa the mean residual does not fall with f_s (slope {:+.2} sigma per ln Pa): the calibration tests are dominated by the model's noise at this fidelity",
            c[1]
        )));
    }
    let f = (lo.ln() - c[0] / c[1]).exp().clamp(lo, hi);
    let scatter = (pts
        .iter()
        .map(|p| (p.1 - c[0] - c[1] * (p.0 - lo.ln())).powi(2))
        .sum::<f64>()
        / (pts.len() - 2) as f64)
        .sqrt();
    runner.progress.note(&format!(
        "gap: calibrated f_s = {f:.3} Pa (line through {} trials in {lo:.0}..{hi:.0} Pa; scatter about it {scatter:.2} sigma)",
        pts.len()
    ));
    Ok(f)
}
