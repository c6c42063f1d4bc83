//! Stage 1: calibrate the base model's f_s on the lab file's calibration tests.
//!
//! f_s such that the σ-weighted mean residual of the calibration tests is zero (the paper's
//! procedure: match the calibration test's spread by f_s), solved against the model's own
//! noise. A bisection chases that noise (near the solution the mortar cone's spread jumps by a
//! σ for 0.05 Pa, and at the screening fidelity by 10σ), so instead: (a) a ladder of f_s values
//! a factor 2 apart (10–640 Pa), walked outward from its middle (80, 160, 320 Pa) only as far
//! as needed, finds where the mean residual changes sign; (b) five values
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

/// The ladder walked from its middle: the three values around 160 Pa first (one batch of
/// runs), then one value at a time outward while the mean residual has not changed sign
/// across what was run. Returns the trials run, in ladder order, and the range of ladder
/// indices they cover. Where the residual falls with f_s (it does, but for noise) the first
/// sign change in them is the one a run of the whole ladder finds, without the ladder's
/// ends: 10 and 20 Pa spread to the time limit and cost as much as the rest of it.
fn walk(
    ladder: &[f64],
    mut eval: impl FnMut(&[f64]) -> Result<Vec<Trial>, GapError>,
) -> Result<(Vec<Trial>, usize, usize), GapError> {
    // The ladder value nearest 160 Pa (the paper's mortars and the benchmark's cases lie
    // between 70 and 300 Pa), and its neighbours.
    let mid = (0..ladder.len())
        .min_by(|&i, &j| {
            (ladder[i] / 160.0)
                .ln()
                .abs()
                .total_cmp(&(ladder[j] / 160.0).ln().abs())
        })
        .expect("a ladder");
    let (mut a, mut b) = (mid.saturating_sub(1), (mid + 1).min(ladder.len() - 1));
    let mut run: Vec<Option<Trial>> = vec![None; ladder.len()];
    for (k, t) in (a..=b).zip(eval(&ladder[a..=b])?) {
        run[k] = Some(t);
    }
    let z = |run: &[Option<Trial>], k: usize| run[k].map_or(f64::NAN, |t| t.2);
    loop {
        let next = if z(&run, a) <= 0.0 && a > 0 {
            a -= 1;
            a
        } else if z(&run, b) > 0.0 && b + 1 < ladder.len() {
            b += 1;
            b
        } else {
            break;
        };
        run[next] = eval(&ladder[next..=next])?.pop();
    }
    Ok((run[a..=b].iter().flatten().copied().collect(), a, b))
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
    let (first, a, b) = walk(&ladder, |fs| eval(fs, &[1]))?;
    let cross = first.windows(2).position(|w| w[0].2 > 0.0 && w[1].2 <= 0.0);
    let Some(k) = cross else {
        return Err(GapError::Calibration(format!(
            "the mean residual of the calibration tests does not change sign over f_s = {:.0}..{:.0} Pa ({}); the model cannot match them by f_s alone",
            ladder[a], ladder[b],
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The walk runs the middle three, goes out only as far as the sign change, and finds the
    /// bracket a run of the whole ladder finds (a residual that falls with f_s, crossing zero
    /// at `root`); without a sign change it ends at the ladder's end.
    #[test]
    fn the_ladder_walk_goes_only_as_far_as_the_sign_change() {
        let ladder: Vec<f64> = (0..7).map(|k| 10.0 * 2f64.powi(k)).collect();
        for (root, runs, bracket) in [
            (150.0, 3, (80.0, 160.0)),
            (200.0, 3, (160.0, 320.0)),
            (30.0, 5, (20.0, 40.0)),
            (5.0, 6, (f64::NAN, f64::NAN)),
            (500.0, 4, (320.0, 640.0)),
            (1e4, 4, (f64::NAN, f64::NAN)),
        ] {
            let mut ran = 0;
            let (trials, a, b) = walk(&ladder, |fs| {
                ran += fs.len();
                Ok(fs.iter().map(|&f| (f, 1, (root / f).ln())).collect())
            })
            .unwrap();
            assert_eq!(ran, runs, "root {root}: {trials:?}");
            assert_eq!(trials.len(), b - a + 1);
            assert!(
                trials.windows(2).all(|w| w[0].0 < w[1].0),
                "in ladder order"
            );
            let cross = trials
                .windows(2)
                .find(|w| w[0].2 > 0.0 && w[1].2 <= 0.0)
                .map_or((f64::NAN, f64::NAN), |w| (w[0].0, w[1].0));
            let whole = ladder
                .windows(2)
                .find(|w| (root / w[0]).ln() > 0.0 && (root / w[1]).ln() <= 0.0)
                .map_or((f64::NAN, f64::NAN), |w| (w[0], w[1]));
            assert_eq!(format!("{cross:?}"), format!("{bracket:?}"), "root {root}");
            assert_eq!(format!("{cross:?}"), format!("{whole:?}"), "root {root}");
        }
    }
}
