//! Scores, the noise gate and the verdict.

use super::*;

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
