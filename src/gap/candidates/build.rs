//! The grids of simulated responses: the base model's from replicate fills, a candidate's over
//! its parameter, and the noise they carry.

use super::*;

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
