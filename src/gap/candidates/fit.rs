//! Fitting (θ, f_s) on a grid, and the leave-one-test-out predictions.

use super::*;

/// A fit of (θ, f_s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// Effect parameter.
    pub theta: f64,
    /// f_s \[Pa\].
    pub fs: f64,
    /// Σ z² over the fitted tests.
    pub chi2: f64,
}

/// Fit on `tests` (indices) to `meas` ± `sigma` (all tests' arrays); θ is searched over the
/// grid's range when the grid has more than one θ.
pub fn fit(g: &Grid, tests: &[usize], meas: &[f64], sigma: &[f64]) -> Fit {
    let chi2 = |th: f64, fs: f64| {
        tests
            .iter()
            .map(|&t| ((g.predict(t, th, fs) - meas[t]) / sigma[t]).powi(2))
            .sum::<f64>()
    };
    let (t0, t1) = (g.theta[0], *g.theta.last().expect("theta"));
    let (l0, l1) = (g.fs[0].ln(), g.fs.last().expect("fs").ln());
    let nt = if g.theta.len() > 1 { 41 } else { 1 };
    let mut best = Fit {
        theta: t0,
        fs: g.fs[0],
        chi2: f64::INFINITY,
    };
    let search = |ta: f64, tb: f64, la: f64, lb: f64, best: &mut Fit| {
        for i in 0..nt {
            let th = if nt == 1 {
                ta
            } else {
                ta + (tb - ta) * i as f64 / (nt - 1) as f64
            };
            for k in 0..=80 {
                let fs = (la + (lb - la) * k as f64 / 80.0).exp();
                let c = chi2(th, fs);
                if c < best.chi2 {
                    *best = Fit {
                        theta: th,
                        fs,
                        chi2: c,
                    };
                }
            }
        }
    };
    search(t0, t1, l0, l1, &mut best);
    // One refinement around the best point.
    let dt = (t1 - t0) / 40.0;
    let dl = (l1 - l0) / 80.0;
    let (bt, bl) = (best.theta, best.fs.ln());
    search(
        (bt - dt).max(t0),
        (bt + dt).min(t1),
        (bl - dl).max(l0),
        (bl + dl).min(l1),
        &mut best,
    );
    best
}

/// Leave-one-test-out: the z of each test predicted from a fit on the others.
pub fn loo(g: &Grid, meas: &[f64], sigma: &[f64]) -> Vec<f64> {
    let each: Vec<usize> = (0..meas.len()).collect();
    loo_grouped(g, meas, sigma, &each)
}

/// Leave-one-test-out when a test gives several observations (the grid's rows; `group[r]` is
/// the test of row r): all of a test's rows are left out together and predicted from a fit on
/// the other tests. The z of every row.
pub fn loo_grouped(g: &Grid, meas: &[f64], sigma: &[f64], group: &[usize]) -> Vec<f64> {
    let n = meas.len();
    let mut z = vec![0.0; n];
    let mut tests: Vec<usize> = group.to_vec();
    tests.sort_unstable();
    tests.dedup();
    for left in tests {
        let others: Vec<usize> = (0..n).filter(|&r| group[r] != left).collect();
        let f = fit(g, &others, meas, sigma);
        for r in (0..n).filter(|&r| group[r] == left) {
            z[r] = (g.predict(r, f.theta, f.fs) - meas[r]) / sigma[r];
        }
    }
    z
}
