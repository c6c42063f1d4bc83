//! Fits of a flow curve: Bingham τ = τ0 + η_p γ̇ and Herschel–Bulkley τ = τ0 + K γ̇ⁿ, by
//! weighted least squares with standard errors from the parameter covariance.

use serde::{Deserialize, Serialize};

/// A Bingham fit with 1σ standard errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bingham {
    /// Yield stress τ0 \[Pa\].
    pub tau0_pa: f64,
    /// Its standard error \[Pa\].
    pub tau0_se_pa: f64,
    /// Plastic viscosity η_p \[Pa·s\].
    pub eta_p_pa_s: f64,
    /// Its standard error \[Pa·s\].
    pub eta_p_se_pa_s: f64,
    /// Root-mean-square residual \[Pa\].
    pub rms_residual_pa: f64,
}

/// A Herschel–Bulkley fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HerschelBulkley {
    /// Yield stress τ0 \[Pa\].
    pub tau0_pa: f64,
    /// Its standard error at the best n \[Pa\].
    pub tau0_se_pa: f64,
    /// Consistency K \[Pa·sⁿ\].
    pub k_pa_sn: f64,
    /// Its standard error at the best n.
    pub k_se_pa_sn: f64,
    /// Flow index n \[-\] (1 = Bingham; < 1 shear-thinning).
    pub n: f64,
    /// Range of n whose weighted residual stays within one (reduced-χ²-scaled) unit of the
    /// best: a 1σ interval \[-\].
    pub n_interval: [f64; 2],
    /// Root-mean-square residual \[Pa\].
    pub rms_residual_pa: f64,
}

/// Weighted linear least squares of y = a + b x; returns (a, b, se_a, se_b, chi2). The
/// covariance is scaled by the reduced χ² when there are degrees of freedom (so the errors
/// include the scatter about the line, not only the points' own errors).
fn line(x: &[f64], y: &[f64], w: &[f64]) -> Option<(f64, f64, f64, f64, f64)> {
    let n = x.len();
    if n < 2 {
        return None;
    }
    let (mut s, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        s += w[k];
        sx += w[k] * x[k];
        sy += w[k] * y[k];
        sxx += w[k] * x[k] * x[k];
        sxy += w[k] * x[k] * y[k];
    }
    let det = s * sxx - sx * sx;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let b = (s * sxy - sx * sy) / det;
    let a = (sy * sxx - sx * sxy) / det;
    let chi2: f64 = (0..n).map(|k| w[k] * (y[k] - a - b * x[k]).powi(2)).sum();
    let scale = if n > 2 {
        (chi2 / (n - 2) as f64).max(1.0)
    } else {
        1.0
    };
    Some((
        a,
        b,
        (sxx / det * scale).sqrt(),
        (s / det * scale).sqrt(),
        chi2,
    ))
}

fn weights(se: &[f64], y: &[f64]) -> Vec<f64> {
    // A floor of 1 % of the largest stress keeps one very quiet point from owning the fit.
    let top = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    se.iter()
        .map(|s| 1.0 / s.max(0.01 * top).max(1e-12).powi(2))
        .collect()
}

fn rms(r: impl Iterator<Item = f64>, n: usize) -> f64 {
    (r.map(|v| v * v).sum::<f64>() / n.max(1) as f64).sqrt()
}

/// Bingham fit of stresses `tau` (with standard errors `se`) against rates `rate`.
pub fn bingham(rate: &[f64], tau: &[f64], se: &[f64]) -> Option<Bingham> {
    let w = weights(se, tau);
    let (a, b, sa, sb, _) = line(rate, tau, &w)?;
    Some(Bingham {
        tau0_pa: a,
        tau0_se_pa: sa,
        eta_p_pa_s: b,
        eta_p_se_pa_s: sb,
        rms_residual_pa: rms(rate.iter().zip(tau).map(|(x, y)| y - a - b * x), rate.len()),
    })
}

/// Herschel–Bulkley fit: n on a grid in [0.1, 2] (step 0.005), (τ0, K) linear at each n.
pub fn herschel_bulkley(rate: &[f64], tau: &[f64], se: &[f64]) -> Option<HerschelBulkley> {
    if rate.len() < 3 || rate.iter().any(|r| r.is_nan() || *r <= 0.0) {
        return None;
    }
    let w = weights(se, tau);
    let mut table: Vec<(f64, f64, f64, f64, f64, f64)> = Vec::new();
    for k in 0..=380 {
        let n = 0.1 + 0.005 * k as f64;
        let x: Vec<f64> = rate.iter().map(|r| r.powf(n)).collect();
        if let Some((a, b, sa, sb, chi2)) = line(&x, tau, &w) {
            table.push((n, a, b, sa, sb, chi2));
        }
    }
    let best = table.iter().min_by(|p, q| p.5.total_cmp(&q.5)).copied()?;
    let dof = (rate.len() as f64 - 3.0).max(1.0);
    let limit = best.5 + (best.5 / dof).max(1.0);
    let inside: Vec<f64> = table.iter().filter(|t| t.5 <= limit).map(|t| t.0).collect();
    let (n, a, b, sa, sb, _) = best;
    Some(HerschelBulkley {
        tau0_pa: a,
        tau0_se_pa: sa,
        k_pa_sn: b,
        k_se_pa_sn: sb,
        n,
        n_interval: [
            inside.iter().copied().fold(f64::INFINITY, f64::min),
            inside.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ],
        rms_residual_pa: rms(
            rate.iter().zip(tau).map(|(x, y)| y - a - b * x.powf(n)),
            rate.len(),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bingham_recovers_a_line() {
        let rate = [1.0, 2.0, 5.0, 10.0, 20.0];
        let tau: Vec<f64> = rate.iter().map(|r| 20.0 + 3.0 * r).collect();
        let se = [0.1; 5];
        let b = bingham(&rate, &tau, &se).unwrap();
        assert!((b.tau0_pa - 20.0).abs() < 1e-9 && (b.eta_p_pa_s - 3.0).abs() < 1e-9);
        assert!(b.rms_residual_pa < 1e-9);
    }

    #[test]
    fn herschel_bulkley_recovers_a_power_law() {
        let rate = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0];
        let tau: Vec<f64> = rate
            .iter()
            .map(|r: &f64| 10.0 + 4.0 * r.powf(0.6))
            .collect();
        let se = [0.05; 6];
        let h = herschel_bulkley(&rate, &tau, &se).unwrap();
        assert!((h.n - 0.6).abs() < 0.006, "{h:?}");
        assert!((h.tau0_pa - 10.0).abs() < 0.2 && (h.k_pa_sn - 4.0).abs() < 0.2);
        assert!(h.n_interval[0] <= 0.6 && h.n_interval[1] >= 0.6);
    }
}
