//! Stages 3 and 4 of `scmflow gap DATA`: which candidate effect explains the gap, and how far
//! the gap shrinks with it on tests withheld from the fit.
//!
//! For every candidate a grid of DEM runs is made over its parameter (the candidate's `grid`,
//! one value of which is "off") and f_s (five values of a fixed lattice around the calibrated
//! f_s, ratio 1.6, [`f_s_window`], so the joint re-calibration can move f_s by a factor of 2.6
//! or more either way), for every test. The
//! base row is run with two fills (seeds), whose scatter is the model's own noise. Each test's
//! responses are smoothed by least squares (`Grid::smoothed`); then the base model (f_s alone)
//! and each candidate (its parameter and f_s together) are fitted by leave-one-test-out and
//! scored (`gap::candidates::score`, `verdict`). How far: the left-out residual of every test
//! before (base model, re-calibrated without the effect) and after (the verdict's effect).

use super::candidates::{
    base_from_fills, candidate_grid, candidate_noise, effective_sigma, least_squares, noise_gate,
    score_grouped, score_noisy, verdict, Fit, Grid, Score, MARGIN_POSITIVE, MARGIN_STRONG,
};
use super::lab::LabTest;
use super::observe::{observations, primary};
use super::residuals::simulated;
use super::GapError;
use crate::effects::Candidate;
use crate::study::{Cached, Job, Override, Runner};
use serde::Serialize;

/// The default candidates for lab data: the physical effects (thixotropy only when some test
/// rests before the lift; without rest it does nothing).
pub fn default_candidates(tests: &[&LabTest]) -> Vec<&'static Candidate> {
    let rest = tests
        .iter()
        .any(|t| t.scenario.config().procedure.rest_time > 0.0);
    crate::effects::CANDIDATES
        .iter()
        .filter(|c| c.physical && (c.name != "thixotropy" || rest))
        .collect()
}

/// One candidate's result.
#[derive(Serialize, Debug)]
pub struct CandidateReport {
    /// The effect's name.
    pub name: String,
    /// Its parameter's scenario path.
    pub path: String,
    /// The parameter's unit.
    pub unit: String,
    /// The parameter values run (one of them "off").
    pub grid: Vec<f64>,
    /// Left-out score, penalty and fit on all tests.
    #[serde(flatten)]
    pub score: Score,
    /// RMS scatter of the runs about the smoothed surface, per test.
    pub surface_scatter: Vec<f64>,
}

/// The which and how-far stages' result.
#[derive(Serialize, Debug)]
pub struct Which {
    /// `grid` or `recalibrate`.
    pub method: String,
    /// What each row of the per-row arrays below is: a test's id (its end value), or the
    /// test, quantity and time of a series point (grid method).
    pub tests: Vec<String>,
    /// Each row's quantity.
    pub quantities: Vec<String>,
    /// Each row's measured value.
    pub measured: Vec<f64>,
    /// Each row's measurement σ.
    pub sigma: Vec<f64>,
    /// One run's scatter per observation (two fills of the base grid).
    pub model_noise: Vec<f64>,
    /// σ of the base model's score: √(σ² + 1.5 σ_model²) (a candidate's also counts its
    /// runs' scatter about its surface, `effective_sigma`, `candidate_noise`).
    pub sigma_effective: Vec<f64>,
    /// The f_s values run \[Pa\] (grid), or each model's calibrated f_s (recalibrate).
    pub f_s_grid: Vec<f64>,
    /// The base model's score (f_s alone).
    pub base: Score,
    /// Every candidate's.
    pub candidates: Vec<CandidateReport>,
    /// The candidate named (the best, when it beats the base model clearly), or None.
    pub verdict: Option<String>,
    /// Whether the named candidate brings the left-out residuals within noise.
    pub explains: bool,
    /// The verdict in words, with its margins.
    pub verdict_text: String,
    /// Left-out z per row before (base model) and after (verdict's model; = before for none).
    pub before: Vec<f64>,
    /// See `before`.
    pub after: Vec<f64>,
    /// DEM runs the stage used.
    pub dem_runs: usize,
    /// Each candidate's smoothed response surface over (θ, f_s), per row (grid method;
    /// empty for recalibrate): what the benchmark measures an effect's size on.
    #[serde(skip)]
    pub surfaces: Vec<Grid>,
}

/// The run of test `t` at f_s and h (with the file's `set`s and `extra`), on fill `seed`,
/// with a candidate at a grid value (for a relative candidate, a fraction of the test's own
/// value); the key names what differs from the test's own scenario (shared by every stage,
/// so the cache serves them all).
pub fn job(
    t: &LabTest,
    fs: f64,
    h: f64,
    seed: u64,
    extra: &[Override],
    eff: Option<(&Candidate, f64)>,
) -> Job {
    let mut key = format!("gap-{}-fs-{fs:.6}-h-{h}", t.id);
    let mut job = Job::new("", t.source.clone())
        .with_all(t.overrides.iter().cloned())
        .with_all(extra.iter().cloned())
        .with(Override::Fs(fs))
        .with(Override::H(h));
    if seed != 1 {
        job = job.with(Override::Seed(seed));
        key.push_str(&format!("-s{seed}"));
    }
    if let Some((c, v)) = eff {
        job = job.with(Override::number(
            c.path,
            c.value_for(t.scenario.config(), v),
        ));
        key.push_str(&format!("-{}-{v:.5}", c.path));
    }
    job.key = key;
    job
}

/// The f_s values of the grid method: the lattice point of 100 Pa × 1.6^k nearest `f_s`
/// (within a factor 1.26) and two either side, so the joint fit can move f_s by a factor of
/// 2.6 or more either way. A fixed lattice, not a grid centred on each calibration, so that
/// diagnoses of labs with the same tests (another batch, a recalibration, the benchmark's
/// cases) share their runs.
pub fn f_s_window(f_s: f64) -> Vec<f64> {
    let k0 = ((f_s / 100.0).ln() / 1.6f64.ln()).round() as i32;
    (k0 - 2..=k0 + 2).map(|k| 100.0 * 1.6f64.powi(k)).collect()
}

/// Run the candidate stage around the calibrated `f_s`.
pub fn which(
    tests: &[&LabTest],
    cands: &[&'static Candidate],
    f_s: f64,
    h: f64,
    extra: &[Override],
    runner: &Runner,
) -> Result<Which, GapError> {
    let obs = observations(tests)?;
    if tests.len() < 3 {
        return Err(GapError::Data(format!(
            "the candidate stage needs at least 3 tests (leave-one-out fits 2 parameters), got {}",
            tests.len()
        )));
    }
    let fs = f_s_window(f_s);
    let nt = tests.len();
    let nf = fs.len();
    let mut jobs = Vec::new();
    for t in tests {
        for &f in &fs {
            for seed in [1, 2] {
                jobs.push(job(t, f, h, seed, extra, None));
            }
        }
    }
    let n_base = jobs.len();
    for c in cands {
        for t in tests {
            for v in c.grid.iter().filter(|v| **v != c.off) {
                for &f in &fs {
                    jobs.push(job(t, f, h, 1, extra, Some((c, *v))));
                }
            }
        }
    }
    runner.progress.note(&format!(
        "gap: candidate stage, {} DEM runs ({} candidates x 2 strengths x {nf} f_s x {nt} tests, base with 2 fills)",
        jobs.len(),
        cands.len()
    ));
    let runs = runner.run(&jobs)?;
    // Grid rows are the observations (a test's end value and its series points); `value(j, r)`
    // is row r's simulated value in run j (a run of row r's test).
    let value = |j: usize, r: usize| -> Result<f64, GapError> {
        runs[j]
            .outcome
            .as_ref()
            .and_then(|o| obs[r].simulate(o))
            .ok_or_else(|| GapError::NoValue {
                key: jobs[j].key.clone(),
                what: obs[r].label(tests),
                error: runs[j].error.clone(),
            })
    };
    let group: Vec<usize> = obs.iter().map(|o| o.test).collect();
    let mut flat = Vec::new();
    for (r, o) in obs.iter().enumerate() {
        for k in 0..nf {
            for s in 0..2 {
                flat.push(value((o.test * nf + k) * 2 + s, r)?);
            }
        }
    }
    let (raw_base, model_noise) = base_from_fills(&fs, 2, &flat);
    let (base_grid, _) = raw_base.smoothed(1, 33);
    let meas: Vec<f64> = obs.iter().map(|o| o.value).collect();
    let sigma: Vec<f64> = obs.iter().map(|o| o.sigma).collect();
    let s_eff = effective_sigma(&sigma, &model_noise);
    let base = score_grouped("none", &base_grid, &meas, &s_eff, 0, &group);
    let mut at = n_base;
    let mut reports = Vec::new();
    let mut surfaces = Vec::new();
    for c in cands {
        let nv = c.grid.len() - 1;
        let mut flat = Vec::new();
        for (r, o) in obs.iter().enumerate() {
            for vi in 0..nv {
                for k in 0..nf {
                    flat.push(value(at + (o.test * nv + vi) * nf + k, r)?);
                }
            }
        }
        at += nt * nv * nf;
        let (g, scatter) = candidate_grid(&c.grid, c.off, &raw_base, &flat).smoothed(9, 33);
        reports.push(CandidateReport {
            name: c.name.into(),
            path: c.path.into(),
            unit: c.unit.into(),
            grid: c.grid.to_vec(),
            score: score_noisy(
                c.name,
                &g,
                &meas,
                &effective_sigma(&sigma, &candidate_noise(&model_noise, &scatter)),
                &s_eff,
                1,
                &group,
            ),
            surface_scatter: scatter,
        });
        surfaces.push(g);
    }
    let scores: Vec<Score> = reports.iter().map(|r| r.score.clone()).collect();
    let v = verdict(&base, &scores);
    let verdict_text = verdict_text(&base, &reports, v, obs.len());
    let before = base.loo_z.clone();
    let after = v.map_or(before.clone(), |k| scores[k].loo_z.clone());
    Ok(Which {
        method: "grid".into(),
        tests: obs.iter().map(|o| o.label(tests)).collect(),
        quantities: obs.iter().map(|o| o.quantity.clone()).collect(),
        measured: meas,
        sigma,
        model_noise,
        sigma_effective: s_eff,
        f_s_grid: fs,
        base,
        candidates: reports,
        verdict: v.map(|k| scores[k].name.clone()),
        explains: v.is_some_and(|k| scores[k].loo_chi2 <= noise_gate(obs.len())),
        verdict_text,
        before,
        after,
        dem_runs: jobs.len(),
        surfaces,
    })
}

/// The recalibrating form of the which stage (`--which recalibrate`), for expensive tests:
/// every model is calibrated the paper's way — f_s from the calibration tests — and predicts
/// the others. For the base model and for each candidate at the far end of its grid, f_s is
/// solved on the calibration tests from five runs (f_s × 1.6^−2..2 around `f0`, a quadratic in
/// ln f_s of the mean residual); the other tests are then run once at that f_s. A candidate's
/// response between "off" and its far value is taken as linear in its parameter. Leave one
/// out over the prediction tests: the parameter is fitted on the others (f_s re-calibrated
/// with it), the left-out test predicted; the base model has no parameter fitted to them, so
/// its left-out residuals are its plain residuals. DEM runs: (1 + candidates) × (5 ×
/// calibration tests + prediction tests). No fill replicates: the model's own noise is not
/// measured here and the scores use the measurement σ.
pub fn which_recalibrated(
    tests: &[&LabTest],
    cands: &[&'static Candidate],
    f0: f64,
    h: f64,
    extra: &[Override],
    runner: &Runner,
) -> Result<Which, GapError> {
    let cal: Vec<&LabTest> = tests.iter().copied().filter(|t| t.calibration).collect();
    let pred: Vec<&LabTest> = tests.iter().copied().filter(|t| !t.calibration).collect();
    if cal.is_empty() || pred.len() < 2 {
        return Err(GapError::Data(format!(
            "--which recalibrate needs calibration tests and at least 2 others, got {} and {}",
            cal.len(),
            pred.len()
        )));
    }
    let prim = |t: &LabTest| primary(t).ok_or_else(|| GapError::NoPrimary { test: t.id.clone() });
    let far = |c: &Candidate| {
        if c.off == c.grid[0] {
            c.grid[2]
        } else {
            c.grid[0]
        }
    };
    let models: Vec<Option<(&Candidate, f64)>> = std::iter::once(None)
        .chain(cands.iter().map(|c| Some((*c, far(c)))))
        .collect();
    let ladder: Vec<f64> = (-2..=2).map(|k| f0 * 1.6f64.powi(k)).collect();
    let mut jobs = Vec::new();
    for m in &models {
        for &f in &ladder {
            for t in &cal {
                jobs.push(job(t, f, h, 1, extra, *m));
            }
        }
    }
    runner.progress.note(&format!(
        "gap: candidate stage (recalibrate), {} calibration runs for {} models",
        jobs.len(),
        models.len()
    ));
    let runs = runner.run(&jobs)?;
    let z_of = |t: &LabTest, c: &Cached| -> Result<f64, GapError> {
        let (q, v, s) = prim(t)?;
        let y = c
            .outcome
            .as_ref()
            .and_then(|o| simulated(o, q))
            .ok_or_else(|| GapError::NoValue {
                key: c.key.clone(),
                what: q.to_string(),
                error: c.error.clone(),
            })?;
        Ok((y - v) / s)
    };
    let mut f_cal = Vec::new();
    for (mi, m) in models.iter().enumerate() {
        let mut rows = Vec::new();
        let mut y = Vec::new();
        for (k, f) in ladder.iter().enumerate() {
            let at = (mi * ladder.len() + k) * cal.len();
            let z: f64 = cal
                .iter()
                .zip(&runs[at..at + cal.len()])
                .map(|(t, c)| z_of(t, c))
                .sum::<Result<f64, GapError>>()?
                / cal.len() as f64;
            let x = (f / f0).ln();
            rows.push(vec![1.0, x, x * x]);
            y.push(z);
        }
        let c = least_squares(&rows, &y)
            .ok_or_else(|| GapError::Calibration("degenerate fit".into()))?;
        // The zero of the quadratic on the ladder (the first sign change from + to −), else
        // the ladder point closest to zero.
        let (x0, x1) = ((ladder[0] / f0).ln(), (ladder[4] / f0).ln());
        let q = |x: f64| c[0] + c[1] * x + c[2] * x * x;
        let xs: Vec<f64> = (0..=400)
            .map(|i| x0 + (x1 - x0) * i as f64 / 400.0)
            .collect();
        let root = xs
            .windows(2)
            .find(|w| q(w[0]) > 0.0 && q(w[1]) <= 0.0)
            .map(|w| w[0] + (w[1] - w[0]) * q(w[0]) / (q(w[0]) - q(w[1])));
        let x = root.unwrap_or_else(|| {
            let k = (0..y.len())
                .min_by(|&a, &b| y[a].abs().total_cmp(&y[b].abs()))
                .unwrap_or(2);
            runner.progress.note(&format!(
                "gap: warning: the calibration of {} does not cross zero on {:.0}..{:.0} Pa; using the closest ladder point",
                m.map_or("the base model", |m| m.0.path),
                ladder[0],
                ladder[4]
            ));
            rows[k][1]
        });
        let f = f0 * x.exp();
        runner.progress.note(&format!(
            "gap: {} calibrated f_s = {f:.2} Pa (mean residuals on the ladder: {})",
            m.map_or("base model".to_string(), |m| format!(
                "{} = {}",
                m.0.path, m.1
            )),
            y.iter()
                .map(|z| format!("{z:+.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        f_cal.push(f);
    }
    let mut pjobs = Vec::new();
    for (m, f) in models.iter().zip(&f_cal) {
        for t in &pred {
            pjobs.push(job(t, *f, h, 1, extra, *m));
        }
    }
    runner
        .progress
        .note(&format!("gap: {} prediction runs", pjobs.len()));
    let pruns = runner.run(&pjobs)?;
    let np = pred.len();
    // z[model][test]
    let z: Vec<Vec<f64>> = (0..models.len())
        .map(|mi| {
            pred.iter()
                .zip(&pruns[mi * np..(mi + 1) * np])
                .map(|(t, c)| z_of(t, c))
                .collect::<Result<Vec<f64>, GapError>>()
        })
        .collect::<Result<_, GapError>>()?;
    let zero_fit = |fs: f64, chi2: f64| Fit {
        theta: 0.0,
        fs,
        chi2,
    };
    let chi = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
    let base = Score {
        name: "none".into(),
        loo_z: z[0].clone(),
        loo_chi2: chi(&z[0]),
        penalty: 0.0,
        noise_term: 0.0,
        score: chi(&z[0]),
        fit: zero_fit(f_cal[0], chi(&z[0])),
    };
    let mut reports = Vec::new();
    for (ci, c) in cands.iter().enumerate() {
        let (z_off, z_far) = (&z[0], &z[ci + 1]);
        // z at fraction u ∈ [0, 1] of the way from off to far (linear), and the f_s with it.
        let at = |t: usize, u: f64| z_off[t] + u * (z_far[t] - z_off[t]);
        let fit_on = |ts: &[usize]| -> (f64, f64) {
            (0..=200)
                .map(|i| {
                    let u = i as f64 / 200.0;
                    (u, ts.iter().map(|&t| at(t, u).powi(2)).sum::<f64>())
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0.0, f64::INFINITY))
        };
        let loo: Vec<f64> = (0..np)
            .map(|left| {
                let others: Vec<usize> = (0..np).filter(|&t| t != left).collect();
                at(left, fit_on(&others).0)
            })
            .collect();
        let all: Vec<usize> = (0..np).collect();
        let (u, c2) = fit_on(&all);
        let theta = c.off + u * (far(c) - c.off);
        let penalty = (np as f64).ln();
        let s = Score {
            name: c.name.into(),
            loo_chi2: chi(&loo),
            penalty,
            noise_term: 0.0,
            score: chi(&loo) + penalty,
            loo_z: loo,
            fit: Fit {
                theta,
                fs: (f_cal[0].ln() + u * (f_cal[ci + 1].ln() - f_cal[0].ln())).exp(),
                chi2: c2,
            },
        };
        reports.push(CandidateReport {
            name: c.name.into(),
            path: c.path.into(),
            unit: c.unit.into(),
            grid: vec![c.off, far(c)],
            score: s,
            surface_scatter: vec![],
        });
    }
    let scores: Vec<Score> = reports.iter().map(|r| r.score.clone()).collect();
    let v = verdict(&base, &scores);
    let verdict_text = verdict_text(&base, &reports, v, np);
    let before = base.loo_z.clone();
    let after = v.map_or(before.clone(), |k| scores[k].loo_z.clone());
    let prim_all: Vec<(&str, f64, f64)> = pred
        .iter()
        .map(|t| prim(t))
        .collect::<Result<_, GapError>>()?;
    Ok(Which {
        method: "recalibrate".into(),
        tests: pred.iter().map(|t| t.id.clone()).collect(),
        quantities: prim_all.iter().map(|p| p.0.to_string()).collect(),
        measured: prim_all.iter().map(|p| p.1).collect(),
        sigma: prim_all.iter().map(|p| p.2).collect(),
        model_noise: vec![0.0; np],
        sigma_effective: prim_all.iter().map(|p| p.2).collect(),
        f_s_grid: f_cal,
        base,
        candidates: reports,
        verdict: v.map(|k| scores[k].name.clone()),
        explains: v.is_some_and(|k| scores[k].loo_chi2 <= noise_gate(np)),
        verdict_text,
        before,
        after,
        dem_runs: jobs.len() + pjobs.len(),
        surfaces: vec![],
    })
}

fn verdict_text(base: &Score, reports: &[CandidateReport], v: Option<usize>, nt: usize) -> String {
    let gate = noise_gate(nt);
    let best = reports
        .iter()
        .min_by(|a, b| a.score.score.total_cmp(&b.score.score))
        .map_or("-".into(), |b| format!("{} {:.1}", b.name, b.score.score));
    match v {
        Some(k) if reports[k].score.loo_chi2 <= gate => {
            let s = &reports[k].score;
            format!(
                "{} explains the gap: its left-out score {:.1} (Σz² {:.1} + noise term {:.1} + penalty {:.1}) beats the re-calibrated base model's {:.1} by {:.1} ({}), and its left-out residuals are within noise (Σz² ≤ {gate:.1}); fitted {} = {:.4} {} with f_s = {:.1} Pa",
                reports[k].name, s.score, s.loo_chi2, s.noise_term, s.penalty, base.score,
                base.score - s.score,
                if base.loo_chi2 > gate {
                    format!("more than {MARGIN_POSITIVE}, with the base model's left-out Σz² {:.1} beyond noise", base.loo_chi2)
                } else {
                    format!("more than {MARGIN_STRONG}, strong evidence although the base model's left-out Σz² {:.1} alone would pass as noise", base.loo_chi2)
                },
                reports[k].path, s.fit.theta, reports[k].unit, s.fit.fs
            )
        }
        Some(k) => {
            let s = &reports[k].score;
            let rms =
                |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
            format!(
                "no candidate explains the gap. The best, {}, improves the left-out score from {:.1} to {:.1} (left-out RMS z {:.1} -> {:.1}, {:.0} % smaller; fitted {} = {:.4} {} with f_s = {:.1} Pa), but its left-out residuals stay far beyond noise (Σz² {:.1} > {gate:.1}): it acts in the right direction, and the gap is mostly something else",
                reports[k].name, base.score, s.score, rms(&base.loo_z), rms(&s.loo_z),
                100.0 * (1.0 - rms(&s.loo_z) / rms(&base.loo_z).max(1e-300)),
                reports[k].path, s.fit.theta, reports[k].unit, s.fit.fs, s.loo_chi2
            )
        }
        None if base.loo_chi2 <= gate => {
            format!(
                "none: the re-calibrated base model predicts the left-out tests within noise (Σz² {:.1} ≤ {gate:.1}, the 95 % point for {nt} left-out values) and no candidate beats its score {:.1} by more than {MARGIN_STRONG} (best: {})",
                base.loo_chi2,
                base.score,
                best
            )
        }
        None => {
            format!(
                "none of the candidates: the base model misses beyond noise (Σz² {:.1} > {gate:.1}) but no candidate's penalised left-out score beats its {:.1} by more than {MARGIN_POSITIVE} (best: {})",
                base.loo_chi2,
                base.score,
                best
            )
        }
    }
}
