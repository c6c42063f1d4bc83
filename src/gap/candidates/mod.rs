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

mod build;
mod fit;
mod score;
#[cfg(test)]
mod tests;

pub use build::*;
pub use fit::*;
pub use score::*;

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
    /// `Grid::basis`), tabulated densely (`n_theta` × `n_fs` nodes over the same ranges) so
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
