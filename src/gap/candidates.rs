//! Which effect: fitting candidates on a grid of simulated responses and scoring them by
//! leave-one-test-out prediction.
//!
//! For one candidate, [`Grid`] holds each test's simulated value over a grid of the effect's
//! parameter θ and the base strength f_s (what the DEM runs give); [`Grid::predict`] interpolates
//! it (bilinear in θ and ln f_s). [`loo`] fits (θ, f_s) — or f_s alone for the base model — on
//! all tests but one and predicts the one left out, for each test in turn. [`score`] turns the
//! left-out residuals into a score with a penalty for the extra parameter, and [`verdict`] names
//! the candidate that explains the gap, or none when the base model already predicts within
//! noise or no candidate beats it by more than the penalty.

use serde::Serialize;

/// Simulated responses of every test over a (θ, f_s) grid.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Effect parameter values (ascending; one value for the base model).
    pub theta: Vec<f64>,
    /// f_s values \[Pa\] (ascending, > 0).
    pub fs: Vec<f64>,
    /// `values[test][k_theta][k_fs]`.
    pub values: Vec<Vec<Vec<f64>>>,
}

fn bracket(xs: &[f64], x: f64) -> (usize, f64) {
    if xs.len() == 1 || x <= xs[0] {
        return (0, 0.0);
    }
    let n = xs.len();
    if x >= xs[n - 1] {
        return (n - 2, 1.0);
    }
    let k = xs.windows(2).position(|w| x < w[1]).unwrap_or(n - 2);
    (k, (x - xs[k]) / (xs[k + 1] - xs[k]))
}

impl Grid {
    /// Interpolated response of `test` at (θ, f_s), clamped to the grid.
    pub fn predict(&self, test: usize, theta: f64, fs: f64) -> f64 {
        let v = &self.values[test];
        // Linear in ln f_s between the bracketing grid points (no allocation: this runs in
        // the fits' inner loops).
        let (j, v_f) = {
            let (j, _) = bracket(&self.fs, fs);
            if self.fs.len() == 1 || fs <= self.fs[0] {
                (0, 0.0)
            } else if fs >= self.fs[self.fs.len() - 1] {
                (j, 1.0)
            } else {
                (
                    j,
                    (fs.ln() - self.fs[j].ln()) / (self.fs[j + 1].ln() - self.fs[j].ln()),
                )
            }
        };
        let at = |i: usize| {
            let row = &v[i];
            if row.len() == 1 {
                row[0]
            } else {
                row[j] * (1.0 - v_f) + row[j + 1] * v_f
            }
        };
        if self.theta.len() == 1 {
            return at(0);
        }
        let (i, u) = bracket(&self.theta, theta);
        at(i) * (1.0 - u) + at(i + 1) * u
    }
}

/// Least squares: the coefficients c minimising Σ (y − Σ_k c_k basis_k)², by the normal
/// equations and Gauss–Jordan elimination with partial pivoting (a handful of unknowns).
/// None when the basis is degenerate on these points.
pub fn least_squares(rows: &[Vec<f64>], y: &[f64]) -> Option<Vec<f64>> {
    let p = rows.first()?.len();
    let mut m = vec![vec![0.0f64; p + 1]; p];
    for (r, yi) in rows.iter().zip(y) {
        for i in 0..p {
            for j in 0..p {
                m[i][j] += r[i] * r[j];
            }
            m[i][p] += r[i] * yi;
        }
    }
    let scale = m
        .iter()
        .map(|r| r[..p].iter().fold(0.0f64, |a, b| a.max(b.abs())))
        .fold(0.0, f64::max);
    for i in 0..p {
        let k = (i..p).max_by(|&a, &b| m[a][i].abs().total_cmp(&m[b][i].abs()))?;
        m.swap(i, k);
        let piv = m[i][i];
        if piv.abs() <= 1e-12 * scale.max(1e-300) {
            return None;
        }
        let row: Vec<f64> = m[i].iter().map(|v| v / piv).collect();
        for (k, r) in m.iter_mut().enumerate() {
            if k != i {
                let f = r[i];
                for (x, pv) in r.iter_mut().zip(&row) {
                    *x -= f * pv;
                }
            }
        }
        m[i] = row;
    }
    Some(m.iter().map(|r| r[p]).collect())
}

impl Grid {
    /// The regression basis at (θ, f_s), its first `terms` of 1, x, x², u, u·x, u², u²·x, u·x²,
    /// u²·x² (x = ln f_s and u = θ mapped to [0, 1] over the grid, for conditioning): quadratic
    /// in ln f_s (3 terms) for the base model; for a grid with several θ also quadratic in θ
    /// with one interaction (6), with the two next interactions (8), or biquadratic (9).
    fn basis(&self, theta: f64, fs: f64, terms: usize) -> Vec<f64> {
        let (l0, l1) = (self.fs[0].ln(), self.fs[self.fs.len() - 1].ln());
        let x = if l1 > l0 {
            (fs.ln() - l0) / (l1 - l0)
        } else {
            0.0
        };
        let u = if self.theta.len() == 1 {
            0.0
        } else {
            let (t0, t1) = (self.theta[0], self.theta[self.theta.len() - 1]);
            (theta - t0) / (t1 - t0)
        };
        let all = [
            1.0,
            x,
            x * x,
            u,
            u * x,
            u * u,
            u * u * x,
            u * x * x,
            u * u * x * x,
        ];
        all[..terms.min(all.len())].to_vec()
    }

    /// The bases [`Grid::smoothed`] chooses from (numbers of terms of [`Grid::basis`]).
    fn bases(&self) -> &'static [usize] {
        if self.theta.len() == 1 {
            &[3]
        } else {
            &[6, 8, 9]
        }
    }

    /// The grid with each test's response replaced by its least-squares surface (see
    /// [`Grid::basis`]), tabulated densely (`n_theta` × `n_fs` nodes over the same ranges) so
    /// that [`Grid::predict`] follows the surface. Single DEM runs scatter about a smooth
    /// response (a small change of f_s reorders which joints part); the surface averages that
    /// scatter over the whole grid instead of passing through every noisy run.
    /// The residual scatter of the runs about their surface is returned too (per test, RMS
    /// corrected for the fitted coefficients; 0 when there are no spare runs).
    pub fn smoothed(&self, n_theta: usize, n_fs: usize) -> (Grid, Vec<f64>) {
        let nt = if self.theta.len() == 1 {
            1
        } else {
            n_theta.max(2)
        };
        let theta: Vec<f64> = (0..nt)
            .map(|i| {
                if nt == 1 {
                    self.theta[0]
                } else {
                    self.theta[0]
                        + (self.theta[self.theta.len() - 1] - self.theta[0]) * i as f64
                            / (nt - 1) as f64
                }
            })
            .collect();
        let (l0, l1) = (self.fs[0].ln(), self.fs[self.fs.len() - 1].ln());
        let nf = n_fs.max(2);
        let fs: Vec<f64> = (0..nf)
            .map(|k| (l0 + (l1 - l0) * k as f64 / (nf - 1) as f64).exp())
            .collect();
        let mut scatter = Vec::new();
        let values = self
            .values
            .iter()
            .map(|v| {
                let mut points = Vec::new();
                let mut y = Vec::new();
                for (i, th) in self.theta.iter().enumerate() {
                    for (k, f) in self.fs.iter().enumerate() {
                        points.push((*th, *f));
                        y.push(v[i][k]);
                    }
                }
                // The basis with the smallest leave-one-run-out prediction error (PRESS) on
                // these runs: a richer surface only where the runs ask for it.
                let press = |terms: usize| -> Option<f64> {
                    if y.len() < terms + 2 {
                        return None;
                    }
                    let mut e = 0.0;
                    for left in 0..y.len() {
                        let (rows, ys): (Vec<Vec<f64>>, Vec<f64>) = points
                            .iter()
                            .zip(&y)
                            .enumerate()
                            .filter(|(i, _)| *i != left)
                            .map(|(_, ((th, f), yi))| (self.basis(*th, *f, terms), *yi))
                            .unzip();
                        let c = least_squares(&rows, &ys)?;
                        let (th, f) = points[left];
                        let p: f64 = self
                            .basis(th, f, terms)
                            .iter()
                            .zip(&c)
                            .map(|(b, c)| b * c)
                            .sum();
                        e += (y[left] - p).powi(2);
                    }
                    Some(e)
                };
                let bases = self.bases();
                let terms = if bases.len() == 1 {
                    bases[0]
                } else {
                    bases
                        .iter()
                        .filter_map(|&t| press(t).map(|e| (t, e)))
                        .min_by(|a, b| a.1.total_cmp(&b.1))
                        .map_or(bases[0], |(t, _)| t)
                };
                let rows: Vec<Vec<f64>> = points
                    .iter()
                    .map(|(th, f)| self.basis(*th, *f, terms))
                    .collect();
                let p = rows[0].len();
                let Some(c) = least_squares(&rows, &y) else {
                    // Too few runs for the surface: keep the runs themselves.
                    scatter.push(0.0);
                    let raw = Grid {
                        theta: self.theta.clone(),
                        fs: self.fs.clone(),
                        values: vec![v.clone()],
                    };
                    return theta
                        .iter()
                        .map(|th| fs.iter().map(|f| raw.predict(0, *th, *f)).collect())
                        .collect();
                };
                let eval = |th: f64, f: f64| -> f64 {
                    self.basis(th, f, terms)
                        .iter()
                        .zip(&c)
                        .map(|(b, c)| b * c)
                        .sum()
                };
                let ss: f64 = rows
                    .iter()
                    .zip(&y)
                    .map(|(r, yi)| (yi - r.iter().zip(&c).map(|(b, c)| b * c).sum::<f64>()).powi(2))
                    .sum();
                scatter.push(if y.len() > p {
                    (ss / (y.len() - p) as f64).sqrt()
                } else {
                    0.0
                });
                theta
                    .iter()
                    .map(|th| fs.iter().map(|f| eval(*th, *f)).collect())
                    .collect()
            })
            .collect();
        (Grid { theta, fs, values }, scatter)
    }

    /// The model's own noise per test: the scatter of the (single-θ) responses about a
    /// quadratic in ln f_s, corrected for the three fitted coefficients.
    pub fn model_noise(&self) -> Vec<f64> {
        self.smoothed(1, 2).1
    }
}

/// Pooled standard deviation of replicate groups (e.g. the spreads of several fill seeds at
/// each grid point): √(Σ_groups Σ (y − ȳ_group)² / Σ_groups (n_group − 1)). 0 without
/// replicates.
pub fn pooled_sd(groups: &[Vec<f64>]) -> f64 {
    let (mut ss, mut dof) = (0.0, 0usize);
    for g in groups.iter().filter(|g| g.len() > 1) {
        let m = g.iter().sum::<f64>() / g.len() as f64;
        ss += g.iter().map(|y| (y - m).powi(2)).sum::<f64>();
        dof += g.len() - 1;
    }
    if dof == 0 {
        0.0
    } else {
        (ss / dof as f64).sqrt()
    }
}

/// The base model's grid from replicate fills, laid out test by test, f_s by f_s, fill by fill
/// (`runs[(t · fs.len() + k) · fills + s]`): the mean over the fills per point, and the model's
/// own noise per test (the pooled scatter between fills).
pub fn base_from_fills(fs: &[f64], fills: usize, runs: &[f64]) -> (Grid, Vec<f64>) {
    let nf = fs.len();
    let nt = runs.len() / (nf * fills);
    let at = |t: usize, k: usize| &runs[(t * nf + k) * fills..(t * nf + k + 1) * fills];
    let noise = (0..nt)
        .map(|t| pooled_sd(&(0..nf).map(|k| at(t, k).to_vec()).collect::<Vec<_>>()))
        .collect();
    let values = (0..nt)
        .map(|t| {
            vec![(0..nf)
                .map(|k| at(t, k).iter().sum::<f64>() / fills as f64)
                .collect()]
        })
        .collect();
    (
        Grid {
            theta: vec![0.0],
            fs: fs.to_vec(),
            values,
        },
        noise,
    )
}

/// A candidate's grid over `theta` (ascending, containing `off`): the "off" row is the base
/// model's (`base`, as from [`base_from_fills`]), the others come from `runs`, laid out test by
/// test, then θ (without `off`), then f_s.
pub fn candidate_grid(theta: &[f64], off: f64, base: &Grid, runs: &[f64]) -> Grid {
    let nf = base.fs.len();
    let mut at = 0;
    let values = base
        .values
        .iter()
        .map(|b| {
            theta
                .iter()
                .map(|v| {
                    if *v == off {
                        b[0].clone()
                    } else {
                        at += nf;
                        runs[at - nf..at].to_vec()
                    }
                })
                .collect()
        })
        .collect();
    Grid {
        theta: theta.to_vec(),
        fs: base.fs.clone(),
        values,
    }
}

/// Measurement and model noise combined, per test.
pub fn combined_sigma(sigma: &[f64], model: &[f64]) -> Vec<f64> {
    sigma
        .iter()
        .zip(model)
        .map(|(s, m)| (s * s + m * m).sqrt())
        .collect()
}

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

/// A candidate's score.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Score {
    /// Candidate name ("none" for the base model).
    pub name: String,
    /// Left-out z per test.
    pub loo_z: Vec<f64>,
    /// Σ of the left-out z².
    pub loo_chi2: f64,
    /// Penalty for its extra parameters (ln n per parameter, as BIC).
    pub penalty: f64,
    /// Σ ln(σ_c² / σ_ref²) over the observations: what a candidate whose own predictions
    /// scatter more than the base model's (σ_c > σ_ref) pays for that vagueness (the rest of
    /// −2 ln L of Gaussian residuals; 0 for the base model).
    pub noise_term: f64,
    /// loo_chi2 + noise_term + penalty.
    pub score: f64,
    /// The fit on all tests.
    pub fit: Fit,
}

/// Score a candidate (`extra` parameters beyond f_s).
pub fn score(name: &str, g: &Grid, meas: &[f64], sigma: &[f64], extra: usize) -> Score {
    let each: Vec<usize> = (0..meas.len()).collect();
    score_grouped(name, g, meas, sigma, extra, &each)
}

/// As [`score`] with several observations per test ([`loo_grouped`]); the penalty counts
/// observations (ln n_obs per extra parameter, as BIC).
pub fn score_grouped(
    name: &str,
    g: &Grid,
    meas: &[f64],
    sigma: &[f64],
    extra: usize,
    group: &[usize],
) -> Score {
    let z = loo_grouped(g, meas, sigma, group);
    let chi2: f64 = z.iter().map(|x| x * x).sum();
    let n = meas.len() as f64;
    let penalty = extra as f64 * n.ln();
    let all: Vec<usize> = (0..meas.len()).collect();
    Score {
        name: name.into(),
        loo_chi2: chi2,
        penalty,
        noise_term: 0.0,
        score: chi2 + penalty,
        fit: fit(g, &all, meas, sigma),
        loo_z: z,
    }
}

/// As [`score_grouped`] for a candidate whose predictions carry their own noise: z with
/// `sigma` (≥ `reference`, the base model's σ), and the score with the noise term, so that
/// scores stay comparable as −2 ln L of the left-out residuals (+ penalty).
pub fn score_noisy(
    name: &str,
    g: &Grid,
    meas: &[f64],
    sigma: &[f64],
    reference: &[f64],
    extra: usize,
    group: &[usize],
) -> Score {
    let mut s = score_grouped(name, g, meas, sigma, extra, group);
    s.noise_term = sigma
        .iter()
        .zip(reference)
        .map(|(a, b)| (a * a / (b * b)).ln())
        .sum();
    s.score += s.noise_term;
    s
}

/// The σ a model's left-out residuals are weighed with: the measurement's σ and the model's
/// own noise per observation, √(σ² + 1.5 noise²) — one run's scatter is in the measured value
/// (a lab "truth" is one fill) and half as much again in the smoothed surface it is compared
/// with. For the base model the noise is the scatter between replicate fills; for a candidate
/// the larger of that and the scatter of its runs about its surface (an effect can make the
/// flow itself more erratic — plate slip near its far end does — and then a lab value and the
/// candidate's prediction are both less certain).
pub fn effective_sigma(sigma: &[f64], noise: &[f64]) -> Vec<f64> {
    sigma
        .iter()
        .zip(noise)
        .map(|(s, m)| (s * s + 1.5 * m * m).sqrt())
        .collect()
}

/// A candidate's noise per observation: the larger of the base model's (`model`) and the
/// scatter of the candidate's runs about its surface (`surface`).
pub fn candidate_noise(model: &[f64], surface: &[f64]) -> Vec<f64> {
    model.iter().zip(surface).map(|(m, s)| m.max(*s)).collect()
}

/// The 95 % point of χ² with n degrees of freedom, ≈ n + 2√(2n): left-out residuals with a
/// smaller Σz² are within noise.
pub fn noise_gate(n: usize) -> f64 {
    let n = n as f64;
    n + 2.0 * (2.0 * n).sqrt()
}

/// Score margins of the verdict, on the scale of 2 ln(Bayes factor) that the scores'
/// differences approximate (−2 ln L of the left-out residuals + a BIC penalty; Kass & Raftery,
/// JASA 1995: 2–6 "positive", 6–10 "strong" evidence).
pub const MARGIN_POSITIVE: f64 = 4.0;
/// See [`MARGIN_POSITIVE`].
pub const MARGIN_STRONG: f64 = 6.0;

/// The verdict: the best candidate when its penalised score beats the base model's
/// - by more than [`MARGIN_POSITIVE`] and the base model's left-out residuals exceed noise
///   (Σ z² above the 95 % point of χ² with n degrees of freedom, ≈ n + 2√(2n)), or
/// - by more than [`MARGIN_STRONG`], even when the base model passes that test: a χ² test of
///   the fit is an omnibus test and weak against one specific alternative with many
///   observations (a candidate that predicts the left-out tests e³ times more likely is
///   evidence of its effect even when the base model's misfit looks like noise);
///
/// otherwise none.
pub fn verdict(base: &Score, candidates: &[Score]) -> Option<usize> {
    let (k, best) = candidates
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.score.total_cmp(&b.1.score))?;
    let gain = base.score - best.score;
    let misfit = base.loo_chi2 > noise_gate(base.loo_z.len());
    ((misfit && gain > MARGIN_POSITIVE) || gain > MARGIN_STRONG).then_some(k)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An analytic stand-in for the DEM: spread_i = a_i f_s^-0.4 (1 + c_i θ).
    fn grid(a: &[f64], c: &[f64], theta: &[f64]) -> Grid {
        let fs = vec![20.0, 40.0, 80.0, 160.0, 320.0];
        Grid {
            values: a
                .iter()
                .zip(c)
                .map(|(a, c)| {
                    theta
                        .iter()
                        .map(|th| {
                            fs.iter()
                                .map(|f| a * f64::powf(*f, -0.4) * (1.0 + c * th))
                                .collect()
                        })
                        .collect()
                })
                .collect(),
            theta: theta.to_vec(),
            fs,
        }
    }

    const A: [f64; 5] = [1000.0, 1500.0, 2000.0, 1200.0, 1800.0];

    fn truth(c: &[f64], th: f64, fs: f64) -> Vec<f64> {
        A.iter()
            .zip(c)
            .map(|(a, c)| a * fs.powf(-0.4) * (1.0 + c * th))
            .collect()
    }

    #[test]
    fn the_verdict_needs_positive_evidence_and_a_misfit_or_strong_evidence() {
        let sc = |name: &str, chi2: f64, n: usize, penalty: f64| Score {
            name: name.into(),
            loo_z: vec![(chi2 / n as f64).sqrt(); n],
            loo_chi2: chi2,
            penalty,
            noise_term: 0.0,
            score: chi2 + penalty,
            fit: Fit {
                theta: 0.0,
                fs: 100.0,
                chi2,
            },
        };
        let gate = noise_gate(20);
        // Base beyond noise: a gain of 5 (> 4) names the candidate, 3 does not.
        let base = sc("none", gate + 10.0, 20, 0.0);
        assert_eq!(verdict(&base, &[sc("a", gate + 2.0, 20, 3.0)]), Some(0));
        assert_eq!(verdict(&base, &[sc("a", gate + 4.0, 20, 3.0)]), None);
        // Base within noise: only strong evidence (gain > 6) names it.
        let base = sc("none", gate - 1.0, 20, 0.0);
        assert_eq!(verdict(&base, &[sc("a", gate - 6.0, 20, 0.0)]), None);
        assert_eq!(
            verdict(
                &base,
                &[sc("a", gate - 10.0, 20, 3.0), sc("b", gate - 9.0, 20, 3.0)]
            ),
            None
        );
        assert_eq!(
            verdict(
                &base,
                &[sc("a", gate - 9.0, 20, 1.0), sc("b", gate - 12.0, 20, 3.0)]
            ),
            Some(1)
        );
    }

    #[test]
    fn grouped_leave_one_out_leaves_a_whole_test_out() {
        // Six rows: three tests with two observations each.
        let c = [0.0, 0.3, 0.6, 0.9, 1.2, 0.2];
        let a6 = [1000.0, 1500.0, 2000.0, 1200.0, 1800.0, 900.0];
        let g = Grid {
            values: a6
                .iter()
                .zip(&c)
                .map(|(a, c)| {
                    [0.0, 1.0]
                        .iter()
                        .map(|th| {
                            [20.0, 80.0, 320.0]
                                .iter()
                                .map(|f: &f64| a * f.powf(-0.4) * (1.0 + c * th))
                                .collect()
                        })
                        .collect()
                })
                .collect(),
            theta: vec![0.0, 1.0],
            fs: vec![20.0, 80.0, 320.0],
        };
        let meas: Vec<f64> = (0..6)
            .map(|r| g.predict(r, 0.4, 60.0) * (1.0 + 0.03 * r as f64))
            .collect();
        let sigma: Vec<f64> = meas.iter().map(|m| 0.05 * m).collect();
        let group = [0, 0, 1, 1, 2, 2];
        let z = loo_grouped(&g, &meas, &sigma, &group);
        for left in 0..3 {
            let others: Vec<usize> = (0..6).filter(|r| group[*r] != left).collect();
            let f = fit(&g, &others, &meas, &sigma);
            for r in (0..6).filter(|r| group[*r] == left) {
                let want = (g.predict(r, f.theta, f.fs) - meas[r]) / sigma[r];
                assert!((z[r] - want).abs() < 1e-12, "row {r}: {} vs {want}", z[r]);
            }
        }
        // One observation per test is plain leave-one-out; the penalty counts observations.
        let each: Vec<usize> = (0..6).collect();
        assert_eq!(
            loo_grouped(&g, &meas, &sigma, &each),
            loo(&g, &meas, &sigma)
        );
        let s = score_grouped("c", &g, &meas, &sigma, 1, &group);
        assert!((s.penalty - 6f64.ln()).abs() < 1e-12 && s.loo_z == z);
        // A vaguer candidate (σ doubled) pays ln 4 per observation and has a quarter of the χ².
        let wide: Vec<f64> = sigma.iter().map(|x| 2.0 * x).collect();
        let v = score_noisy("c", &g, &meas, &wide, &sigma, 1, &group);
        assert!((v.noise_term - 6.0 * 4f64.ln()).abs() < 1e-9);
        assert!((v.loo_chi2 - 0.25 * s.loo_chi2).abs() < 1e-9 * s.loo_chi2.max(1.0));
        assert!((v.score - (v.loo_chi2 + v.noise_term + v.penalty)).abs() < 1e-9);
        assert_eq!(
            effective_sigma(&[3.0], &[(16.0f64 / 1.5).sqrt()]),
            vec![5.0]
        );
        assert_eq!(candidate_noise(&[1.0, 4.0], &[2.0, 3.0]), vec![2.0, 4.0]);
    }

    #[test]
    fn interpolation_reproduces_the_grid_and_is_linear_between() {
        let g = grid(&A, &[0.5; 5], &[0.0, 1.0]);
        assert!((g.predict(0, 0.0, 80.0) - 1000.0 * 80f64.powf(-0.4)).abs() < 1e-9);
        let mid = g.predict(0, 0.5, 80.0);
        assert!((mid - 1000.0 * 80f64.powf(-0.4) * 1.25).abs() < 1e-9);
    }

    #[test]
    fn the_hidden_effect_is_named_and_none_when_there_is_none() {
        let sig = [0.2, 0.4, 0.6, 0.8, 1.0];
        let c1 = [0.0, 0.3, 0.6, 0.9, 1.2]; // grows along the tests
        let c2 = [1.0, 0.0, 1.0, 0.0, 1.0]; // alternates
        let meas = truth(&c1, 0.6, 60.0);
        let sigma: Vec<f64> = meas
            .iter()
            .zip(sig)
            .map(|(m, s)| 0.02 * m * (1.0 + 0.1 * s))
            .collect();
        let base = score("none", &grid(&A, &[0.0; 5], &[0.0]), &meas, &sigma, 0);
        let cands = [
            score("c1", &grid(&A, &c1, &[0.0, 0.5, 1.0]), &meas, &sigma, 1),
            score("c2", &grid(&A, &c2, &[0.0, 0.5, 1.0]), &meas, &sigma, 1),
        ];
        assert_eq!(verdict(&base, &cands), Some(0), "{base:?} {cands:?}");
        assert!(
            (cands[0].fit.theta - 0.6).abs() < 0.05 && (cands[0].fit.fs / 60.0 - 1.0).abs() < 0.05
        );
        // No effect: the base model predicts within noise; nothing is named.
        let meas = truth(&c1, 0.0, 60.0);
        let base = score("none", &grid(&A, &[0.0; 5], &[0.0]), &meas, &sigma, 0);
        let cands = [score(
            "c1",
            &grid(&A, &c1, &[0.0, 0.5, 1.0]),
            &meas,
            &sigma,
            1,
        )];
        assert_eq!(verdict(&base, &cands), None);
    }
}

#[cfg(test)]
mod noise_tests {
    use super::*;

    #[test]
    fn model_noise_is_zero_on_a_smooth_response_and_sees_scatter() {
        let fs = vec![40.0, 56.6, 80.0, 113.1, 160.0];
        let smooth: Vec<f64> = fs
            .iter()
            .map(|f: &f64| 300.0 - 20.0 * f.ln() + 2.0 * f.ln().powi(2))
            .collect();
        let mut rough = smooth.clone();
        rough[2] += 30.0;
        let g = Grid {
            theta: vec![0.0],
            fs,
            values: vec![vec![smooth], vec![rough]],
        };
        let n = g.model_noise();
        assert!(n[0] < 1e-6, "{n:?}");
        assert!(n[1] > 10.0, "{n:?}");
        assert_eq!(combined_sigma(&[3.0], &[4.0]), vec![5.0]);
    }

    #[test]
    fn the_smoothed_surface_recovers_a_polynomial_response_through_noise() {
        // y = 400 − 60 x + 5 x² + θ (−80 + 10 x), x = ln f_s; a fixed ±8 "noise" pattern.
        let fs = vec![50.0, 70.0, 100.0, 140.0, 200.0];
        let theta = vec![0.0, 0.5, 1.0];
        let truth = |th: f64, f: f64| {
            let x = f64::ln(f);
            400.0 - 60.0 * x + 5.0 * x * x + th * (-80.0 + 10.0 * x)
        };
        let noise = [8.0, -8.0, 5.0, -5.0, 0.0];
        let values = vec![theta
            .iter()
            .enumerate()
            .map(|(i, th)| {
                fs.iter()
                    .enumerate()
                    .map(|(k, f)| truth(*th, *f) + noise[(i + k) % 5])
                    .collect()
            })
            .collect()];
        let g = Grid { theta, fs, values };
        let (s, scatter) = g.smoothed(9, 33);
        // The surface is closer to the truth than the noise amplitude, and the scatter is seen.
        for (th, f) in [(0.25, 60.0), (0.75, 150.0), (0.0, 100.0)] {
            let e = (s.predict(0, th, f) - truth(th, f)).abs();
            assert!(e < 5.0, "error {e} at {th}, {f}");
        }
        assert!(scatter[0] > 3.0 && scatter[0] < 12.0, "{scatter:?}");
        assert!((pooled_sd(&[vec![1.0, 3.0], vec![10.0, 12.0]]) - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(pooled_sd(&[vec![1.0]]), 0.0);
        assert_eq!(
            least_squares(&[vec![1.0, 1.0], vec![1.0, 1.0]], &[1.0, 2.0]),
            None
        );
    }

    #[test]
    fn the_surface_basis_is_chosen_by_leave_one_run_out_error() {
        // A response whose effect grows with f_s as θ² (a u²·x term): the 6-term basis cannot
        // follow it, the 8-term one can, and leave-one-run-out picks it.
        let fs = vec![50.0, 70.0, 100.0, 140.0, 200.0];
        let theta = vec![0.0, 0.5, 1.0];
        let (l0, l1) = (f64::ln(50.0), f64::ln(200.0));
        let truth = |th: f64, f: f64| {
            let x = (f64::ln(f) - l0) / (l1 - l0);
            300.0 - 60.0 * x + 5.0 * x * x + th * (-40.0 + 10.0 * x) + 90.0 * th * th * x
        };
        let values = vec![theta
            .iter()
            .map(|th| fs.iter().map(|f| truth(*th, *f)).collect())
            .collect()];
        let g = Grid { theta, fs, values };
        let (s, scatter) = g.smoothed(9, 33);
        assert!(scatter[0] < 1e-6, "{scatter:?}");
        for (th, f) in [(0.25, 60.0), (0.75, 150.0), (1.0, 80.0)] {
            assert!(
                (s.predict(0, th, f) - truth(th, f)).abs() < 0.5,
                "at {th}, {f}"
            );
        }
    }

    #[test]
    fn grids_are_assembled_from_fills_and_candidate_runs_in_their_layout() {
        // 2 tests × 2 f_s × 2 fills.
        let fs = [10.0, 20.0];
        let runs = [1.0, 3.0, 5.0, 5.0, 10.0, 12.0, 20.0, 22.0];
        let (b, noise) = base_from_fills(&fs, 2, &runs);
        assert_eq!(b.values, vec![vec![vec![2.0, 5.0]], vec![vec![11.0, 21.0]]]);
        // Fills differ by 2, 0, 2, 2: pooled variance (2 + 0) / 2 for test 0, (2 + 2) / 2 for 1.
        assert!((noise[0] - 1.0).abs() < 1e-12 && (noise[1] - 2f64.sqrt()).abs() < 1e-12);
        // θ = [0, 1, 2] with off = 0: runs per test, θ = 1 then 2, f_s inner.
        let c = candidate_grid(
            &[0.0, 1.0, 2.0],
            0.0,
            &b,
            &[6.0, 7.0, 8.0, 9.0, 60.0, 70.0, 80.0, 90.0],
        );
        assert_eq!(
            c.values[0],
            vec![vec![2.0, 5.0], vec![6.0, 7.0], vec![8.0, 9.0]]
        );
        assert_eq!(c.values[1][2], vec![80.0, 90.0]);
    }
}
