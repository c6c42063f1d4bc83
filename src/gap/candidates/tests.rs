//! The fitting and scoring on analytic stand-ins for the DEM.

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
    assert!((cands[0].fit.theta - 0.6).abs() < 0.05 && (cands[0].fit.fs / 60.0 - 1.0).abs() < 0.05);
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
