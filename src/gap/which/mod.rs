//! Stages 3 and 4 of `scmflow gap DATA`: which candidate effect explains the gap, and how far
//! the gap shrinks with it on tests withheld from the fit.
//!
//! For every candidate a grid of DEM runs is made over its parameter ("off" and, by default,
//! the far end of the candidate's catalogue grid; [`GridDesign`]) and f_s (by default three
//! values of a fixed lattice around the calibrated f_s, ratio 1.6, [`f_s_window`], so the
//! joint re-calibration can move f_s by a factor 1.6 either way), for every test. The
//! base row is run with two fills (seeds), whose scatter is the model's own noise. Each test's
//! responses are smoothed by least squares (`Grid::smoothed`); then the base model (f_s alone)
//! and each candidate (its parameter and f_s together) are fitted by leave-one-test-out and
//! scored (`gap::candidates::score`, `verdict`). How far: the left-out residual of every test
//! before (base model, re-calibrated without the effect) and after (the verdict's effect).

use crate::gap::candidates::{
    base_from_fills, candidate_grid, candidate_noise, effective_sigma, least_squares, noise_gate,
    score_grouped, score_noisy, verdict, Fit, Grid, Score, MARGIN_POSITIVE, MARGIN_STRONG,
};
use crate::gap::catalogue::Candidate;
use crate::gap::lab::LabTest;
use crate::gap::observe::{observations, primary};
use crate::gap::residuals::simulated;
use crate::gap::GapError;
use crate::study::{Cached, Job, Override, Runner};
use serde::Serialize;

mod recalibrate;

pub use recalibrate::*;

/// The default candidates for lab data: the physical effects (thixotropy only when some test
/// rests before the lift; without rest it does nothing).
pub fn default_candidates(tests: &[&LabTest]) -> Vec<&'static Candidate> {
    let rest = tests
        .iter()
        .any(|t| t.scenario.config().procedure.rest_time > 0.0);
    crate::gap::catalogue::CANDIDATES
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
    /// What the stage had to change on the way (a candidate strength that could not be
    /// calibrated and the weaker one tried instead).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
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

/// How many f_s values the grid method runs by default ([`f_s_window`]). Three, since the
/// benchmark's seeds 5 and 6 (docs/gap.md): with one strength per candidate it named 33 of
/// their 50 counted cases rightly, five values with two strengths 30, for 185 runs of a
/// five-test diagnosis instead of 450.
pub const F_S_LEVELS: usize = 3;

/// The f_s values of the grid method: the lattice point of 100 Pa × 1.6^k nearest `f_s`
/// (within a factor 1.26) and `(levels − 1) / 2` either side (`levels` odd), so that with
/// the default three the joint fit can move f_s by a factor 1.6 either way, with five by
/// 2.6. A fixed lattice, not a grid centred on each calibration, so that diagnoses of labs
/// with the same tests (another batch, a recalibration, the benchmark's cases) share their
/// runs, and a window of three is part of the window of five around the same f_s.
pub fn f_s_window(f_s: f64, levels: usize) -> Vec<f64> {
    let k0 = ((f_s / 100.0).ln() / 1.6f64.ln()).round() as i32;
    let half = (levels / 2) as i32;
    (k0 - half..=k0 + half)
        .map(|k| 100.0 * 1.6f64.powi(k))
        .collect()
}

/// How many strengths of each candidate the grid method runs by default besides "off": one,
/// the far end of its catalogue grid (see [`F_S_LEVELS`]); two are the whole grid.
pub const STRENGTHS: usize = 1;

/// The grid method's runs: how many f_s values of the lattice ([`f_s_window`]) and how many
/// strengths of each candidate (besides "off": both of the catalogue's, or only the far one,
/// the surface then linear in the parameter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridDesign {
    /// f_s values: odd, 3–9 (default [`F_S_LEVELS`]).
    pub f_s_levels: usize,
    /// Strengths per candidate: 1 or 2 (default [`STRENGTHS`]).
    pub strengths: usize,
}

impl Default for GridDesign {
    fn default() -> Self {
        GridDesign {
            f_s_levels: F_S_LEVELS,
            strengths: STRENGTHS,
        }
    }
}

impl GridDesign {
    /// Check it: the f_s levels odd (a window centred on the lattice point of the
    /// calibration), at least 3 (the surfaces are quadratic in ln f_s at most) and at most 9;
    /// one or two strengths.
    pub fn check(&self) -> Result<(), GapError> {
        let levels = self.f_s_levels;
        if levels % 2 == 0 || !(3..=9).contains(&levels) {
            return Err(GapError::Data(format!(
                "f_s_levels = {levels}: the grid method needs an odd number of f_s values from 3 to 9 (default {F_S_LEVELS})"
            )));
        }
        if !(1..=2).contains(&self.strengths) {
            return Err(GapError::Data(format!(
                "strengths = {}: the grid method runs 1 or 2 strengths of each candidate (default {STRENGTHS})",
                self.strengths
            )));
        }
        Ok(())
    }

    /// The parameter values a candidate is run at, ascending, "off" among them: its
    /// catalogue grid, or with one strength "off" and the grid's far end.
    pub fn grid(&self, c: &Candidate) -> Vec<f64> {
        if self.strengths == 2 {
            return c.grid.to_vec();
        }

        let mut g = vec![c.off, c.far()];
        g.sort_by(f64::total_cmp);
        g
    }
}

/// Run the candidate stage around the calibrated `f_s`, with the runs of `design`.
pub fn which(
    tests: &[&LabTest],
    cands: &[&'static Candidate],
    f_s: f64,
    h: f64,
    design: GridDesign,
    extra: &[Override],
    runner: &Runner,
) -> Result<Which, GapError> {
    design.check()?;
    let obs = observations(tests)?;
    if tests.len() < 3 {
        return Err(GapError::Data(format!(
            "the candidate stage needs at least 3 tests (leave-one-out fits 2 parameters), got {}",
            tests.len()
        )));
    }
    let fs = f_s_window(f_s, design.f_s_levels);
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
    let grids: Vec<Vec<f64>> = cands.iter().map(|c| design.grid(c)).collect();
    for (c, grid) in cands.iter().zip(&grids) {
        for t in tests {
            for v in grid.iter().filter(|v| **v != c.off) {
                for &f in &fs {
                    jobs.push(job(t, f, h, 1, extra, Some((c, *v))));
                }
            }
        }
    }
    runner.progress.note(&format!(
        "gap: candidate stage, {} DEM runs ({} candidates x {} strength(s) x {nf} f_s x {nt} tests, base with 2 fills)",
        jobs.len(),
        cands.len(),
        design.strengths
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
    for (c, grid) in cands.iter().zip(&grids) {
        let nv = grid.len() - 1;
        let mut flat = Vec::new();
        for (r, o) in obs.iter().enumerate() {
            for vi in 0..nv {
                for k in 0..nf {
                    flat.push(value(at + (o.test * nv + vi) * nf + k, r)?);
                }
            }
        }
        at += nt * nv * nf;
        let (g, scatter) = candidate_grid(grid, c.off, &raw_base, &flat).smoothed(9, 33);
        reports.push(CandidateReport {
            name: c.name.into(),
            path: c.path.into(),
            unit: c.unit.into(),
            grid: grid.clone(),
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
        notes: vec![],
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The window is the lattice around the calibration: three values are the middle three of
    /// five (so a coarse diagnosis reuses a full one's runs, bit for bit the same keys), and
    /// an even or out-of-range count is refused by name.
    #[test]
    fn a_window_of_three_is_the_middle_of_five_and_bad_designs_are_refused() {
        let five = f_s_window(176.7, 5);
        let three = f_s_window(176.7, 3);
        assert_eq!(five.len(), 5);
        assert_eq!(three[..], five[1..4]);
        assert!((five[2] - 160.0).abs() < 1e-9, "{five:?}");
        assert!(three[0] < 176.7 && 176.7 < three[2]);
        let design = |f_s_levels, strengths| GridDesign {
            f_s_levels,
            strengths,
        };
        for bad in [0, 1, 4, 11] {
            let e = design(bad, 2).check().unwrap_err().to_string();
            assert!(e.contains(&format!("f_s_levels = {bad}")), "{e}");
        }
        for bad in [0, 3] {
            let e = design(5, bad).check().unwrap_err().to_string();
            assert!(e.contains(&format!("strengths = {bad}")), "{e}");
        }
        assert!(design(3, 1).check().is_ok() && design(9, 2).check().is_ok());
        assert_eq!(GridDesign::default(), design(3, 1));
    }

    /// One strength is "off" and the far end of the catalogue's grid, ascending, whichever
    /// end "off" is at.
    #[test]
    fn one_strength_is_the_far_end_of_the_grid() {
        let one = GridDesign {
            strengths: 1,
            ..GridDesign::default()
        };
        let c = |name| crate::gap::catalogue::candidate(name).unwrap();
        assert_eq!(one.grid(c("rolling_resistance")), vec![0.0, 0.3]);
        assert_eq!(one.grid(c("lift_speed")), vec![0.2, 1.0]);
        let two = GridDesign {
            strengths: 2,
            ..GridDesign::default()
        };
        assert_eq!(two.grid(c("lift_speed")), vec![0.2, 0.5, 1.0]);
        assert_eq!(GridDesign::default().grid(c("lift_speed")), vec![0.2, 1.0]);
    }
}
