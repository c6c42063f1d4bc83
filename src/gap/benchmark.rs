//! `scmflow gap benchmark [--cases N] [--seed S] [--quick] [--json]`: the diagnosis checked
//! blind on synthetic lab data.
//!
//! Five small apparatus (a cone and four cylinders of H/D 0.5–4, quarter models of 400–950
//! elements) stand in for a lab programme. Each case draws a hidden effect (or none), a random
//! strength and a random true f_s, runs the DEM with it on a fresh fill (its own seed, as a new
//! batch in the lab), adds measurement noise at σ = 5 % of each value, writes the lab file a
//! lab would hand over (`cases/case-NN.toml`: tests, procedure, measured values with σ — not
//! the effect, its strength or f_s) and diagnoses what it reads back. The synthetic lab reads
//! off every test its final spread and the spread at [`TIMES`] after the lift starts (as from
//! a video), each as the mean diameter over all directions (`mean_diameter_mm`; two axis rays
//! of a quarter model scatter several times more). The diagnosis knows the candidates, not the
//! truth: it fits each on a grid of DEM runs (parameter × f_s, shared by all cases and cached
//! in `--runs`), smoothed by least squares, by leave-one-test-out (all of a test's
//! observations left out together), and names an effect or none. The model's own noise (the
//! scatter of one run about the response) is measured from replicate fills of the base grid
//! and weighed together with the measurement σ. Reported: the confusion matrix, the rate of
//! correct verdicts and the shrink of the left-out residuals with the chosen effect.
//!
//! `--quick` is the same with coarse elements (10 mm), four tests, three f_s values, two
//! candidates and few cases: a smoke version that runs in the test suite in a couple of minutes.

use super::candidates::{
    base_from_fills, candidate_grid, candidate_noise, effective_sigma, score_grouped, score_noisy,
    verdict, Score,
};
use super::lab::LabData;
use super::observe::observations;
use super::residuals::{series_at, simulated};
use super::GapError;
use crate::sim::RunOutcome;
use crate::study::{Job, Override, Runner};
use serde::Serialize;
use std::path::Path;

/// A synthetic test: name, bottom and top diameter, height [m].
type TestDef = (&'static str, f64, f64, f64);

const TESTS: [TestDef; 5] = [
    ("cone 100/70 x 60", 0.10, 0.07, 0.06),
    ("cylinder 60 x 120", 0.06, 0.06, 0.12),
    ("cylinder 100 x 50", 0.10, 0.10, 0.05),
    ("cylinder 50 x 150", 0.05, 0.05, 0.15),
    ("cylinder 40 x 160", 0.04, 0.04, 0.16),
];

/// What the synthetic lab reads off every test: the final spread, and the spread (mean
/// diameter) at these times after the lift starts [s] — the course of the flow, as a video
/// gives it. An effect that moves every final spread alike is confounded with f_s; how fast
/// the mortar gets there tells many of them apart (a slow lift, adhesion to the mould and
/// slip on the plate each change the course differently from a weaker mortar). The times were
/// chosen on the candidate grids alone (not on the cases): the part of each effect's
/// signature that a change of f_s cannot mimic is largest for early times — by 0.6 s most
/// spreads have arrested and the spread then is the final one (docs/gap.md).
const TIMES: [f64; 3] = [0.1, 0.2, 0.3];

/// Observations per test: the final spread and the spread at each of [`TIMES`].
const PER_TEST: usize = TIMES.len() + 1;

/// The base model's lift speed [m/s] (the "lift_speed" candidate is a slower lab).
const BASE_LIFT: f64 = 0.3;

/// (name, scenario path, grid values ascending, value that means "off").
type CandDef = (&'static str, &'static str, [f64; 3], f64);

const CANDS: [CandDef; 4] = [
    (
        "rolling_resistance",
        "effects.rolling_resistance",
        [0.0, 0.6, 1.2],
        0.0,
    ),
    ("plate_slip", "effects.plate_slip", [0.0, 0.4, 0.8], 0.0),
    (
        "mould_adhesion",
        "effects.mould_adhesion",
        [0.0, 50.0, 100.0],
        0.0,
    ),
    (
        "lift_speed",
        "procedure.lift_speed",
        [0.05, 0.12, BASE_LIFT],
        BASE_LIFT,
    ),
];

/// What one benchmark runs.
struct Plan {
    tests: &'static [TestDef],
    fs: Vec<f64>,
    /// Fill seeds per base grid point (replicates measure the model's own noise).
    base_seeds: u64,
    cands: &'static [CandDef],
    /// Extra settings (fidelity).
    extra: Vec<Override>,
    /// Cache-key prefix.
    prefix: &'static str,
}

impl Plan {
    fn full() -> Plan {
        Plan {
            tests: &TESTS,
            fs: vec![60.0, 84.0, 120.0, 170.0, 240.0],
            base_seeds: 3,
            cands: &CANDS,
            extra: vec![],
            prefix: "b3",
        }
    }

    /// Coarse elements, three f_s values, two candidates.
    fn quick() -> Plan {
        Plan {
            tests: &TESTS[..4],
            fs: vec![60.0, 120.0, 240.0],
            base_seeds: 2,
            cands: &CANDS[..2],
            extra: vec![Override::number("material.radius", 0.005)],
            prefix: "b3q",
        }
    }

    /// What the lab knows of test `t`: its apparatus, geometry and procedure (overrides of
    /// the `pipe-3` scenario; the lab file lists them as its `set`).
    fn lab_overrides(&self, t: usize) -> Vec<Override> {
        let (_, db, dt, h) = self.tests[t];
        let mut s = vec![
            Override::number("apparatus.bottom_diameter", db),
            Override::number("apparatus.top_diameter", dt),
            Override::number("apparatus.height", h),
            Override::number("apparatus.plate_size", 1.0),
            Override::number("procedure.settle_time", 0.1),
            Override::number("procedure.lift_speed", BASE_LIFT),
            Override::number("procedure.max_time", 5.0),
            Override::H(0.5),
        ];
        s.extend(self.extra.iter().cloned());
        s
    }

    fn job(&self, t: usize, fs: f64, seed: u64, effect: Option<(&str, f64)>) -> Job {
        let mut key = format!("{}-t{t}-fs-{fs:.3}-s{seed}", self.prefix);
        let mut job = Job::new("", "pipe-3")
            .with_all(self.lab_overrides(t))
            .with(Override::Seed(seed))
            .with(Override::Fs(fs));
        if let Some((path, v)) = effect {
            job = job.with(Override::number(path, v));
            key.push_str(&format!("-{path}-{v:.4}"));
        }
        job.key = key;
        job
    }
}

/// A run's observations, in the order the lab data lists them (`gap::observe`): the final
/// mean spread diameter, then the one at each of [`TIMES`] after the lift starts [mm].
fn observe(o: &RunOutcome) -> Option<Vec<f64>> {
    let h = o.history.as_ref()?;
    let mut v = vec![simulated(o, "mean_diameter_mm")?];
    for t in TIMES {
        v.push(series_at(h, "spread_mm", t)?);
    }
    Some(v)
}

/// Write case `k`'s synthetic lab data (what a lab would hand over: tests, procedure, measured
/// values with σ; not the hidden effect, its strength or the true f_s) and read it back as
/// the diagnosis does. `meas` and `sigma` are laid out as [`observe`] gives them, test by test.
fn write_and_read_case(
    plan: &Plan,
    path: &Path,
    k: usize,
    meas: &[f64],
    sigma: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), GapError> {
    let nm = PER_TEST;
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut text = format!(
        "name = \"gap benchmark, case {k}\"\ndescription = \"synthetic lab data (scmflow gap benchmark): the spread at {TIMES:?} s after the lift starts and the final spread, sigma = 5 % of each value\"\n"
    );
    for t in 0..plan.tests.len() {
        let (m, sg) = (&meas[t * nm..(t + 1) * nm], &sigma[t * nm..(t + 1) * nm]);
        text.push_str(&format!(
            "\n[[test]]\nid = \"{}\"\nscenario = \"pipe-3\"\nset = [{}]\ncalibration = true\n[test.measured]\nspread_mm = {{ value = {:?}, sigma = {:?} }}\n[[test.series]]\nquantity = \"spread_mm\"\nt_s = [{}]\nvalue = [{}]\nsigma = [{}]\n",
            plan.tests[t].0.replace(' ', "_").replace('/', "-"),
            plan.lab_overrides(t)
                .iter()
                .map(|s| format!("\"{s}\""))
                .collect::<Vec<_>>()
                .join(", "),
            m[0],
            sg[0],
            list(&TIMES),
            list(&m[1..]),
            list(&sg[1..]),
        ));
    }
    std::fs::write(path, text).map_err(GapError::io(path))?;
    let lab = LabData::load(path)?;
    let tests: Vec<&super::lab::LabTest> = lab.tests.iter().collect();
    let obs = observations(&tests)?;
    if obs.len() != meas.len() {
        return Err(GapError::Data(format!(
            "{}: {} observations, expected {}",
            path.display(),
            obs.len(),
            meas.len()
        )));
    }
    Ok((
        obs.iter().map(|o| o.value).collect(),
        obs.iter().map(|o| o.sigma).collect(),
    ))
}

/// splitmix64 → uniform [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.next().max(1e-300), self.next());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

#[derive(Serialize, Debug)]
/// One synthetic case and its verdict.
pub struct Case {
    /// The lab file the diagnosis read (the hidden effect is not in it).
    pub lab_file: String,
    /// The hidden effect (`none` or a candidate's name).
    pub hidden: String,
    /// Its strength (the parameter's value).
    pub strength: f64,
    /// The true f_s \[Pa\].
    pub true_f_s: f64,
    /// How far the hidden effect moves the most affected test, in measurement σ (from the
    /// smoothed response surfaces, so the model's own scatter does not inflate it).
    pub max_effect_sigma: f64,
    /// Counted in the rate: a none-case, or an effect moving some observation by > 3σ.
    pub counted: bool,
    /// The diagnosis's verdict (a label).
    pub verdict: String,
    /// The verdict is the hidden effect.
    pub correct: bool,
    /// What the lab file says, test by test (final spread, then the series) \[mm\].
    pub measured_mm: Vec<f64>,
    /// Left-out residuals (z) of the base model and of the verdict's model.
    pub loo_z_before: Vec<f64>,
    /// See `loo_z_before`.
    pub loo_z_after: Vec<f64>,
    /// RMS of `loo_z_before`.
    pub loo_rms_before: f64,
    /// RMS of `loo_z_after`.
    pub loo_rms_after: f64,
    /// 1 − after / before of the left-out RMS (0 when the verdict is none).
    pub shrink: f64,
    /// The base model's score, then every candidate's.
    pub scores: Vec<Score>,
}

#[derive(Serialize, Debug)]
/// The benchmark's result (`benchmark.json`).
pub struct Benchmark {
    /// The synthetic tests.
    pub tests: Vec<&'static str>,
    /// What each test gives, in the order of every per-observation array: the final spread,
    /// then the spread at these times after the lift starts.
    pub observations: Vec<String>,
    /// Every case.
    pub cases: Vec<Case>,
    /// Cases counted in the rate.
    pub counted: usize,
    /// Correct verdicts among the counted cases.
    pub correct_rate: f64,
    /// None-cases in which an effect was named (false alarms).
    pub none_named_in_none_cases: usize,
    /// `none`, then the candidates.
    pub labels: Vec<String>,
    /// confusion[hidden][verdict] over the counted cases, in `labels` order.
    pub confusion: Vec<Vec<usize>>,
    /// Median shrink of the left-out RMS over the counted effect cases.
    pub median_shrink: f64,
    /// One run's scatter about the response, per test, from the base grid's replicate fills.
    pub model_noise_mm: Vec<f64>,
    /// The runs' scatter about each candidate's smoothed surface, per candidate and test.
    pub surface_scatter_mm: Vec<Vec<f64>>,
    /// DEM runs of the whole benchmark.
    pub dem_runs: usize,
}

struct Drawn {
    hidden: usize,
    true_fs: f64,
    strength: f64,
    noise: Vec<f64>,
}

/// Run the benchmark: `cases` synthetic cases drawn from `seed` (`quick`: the small
/// version), every DEM run through `runner`, each case's lab file written into `cases_dir`.
pub fn benchmark(
    cases: usize,
    seed: u64,
    quick: bool,
    runner: &Runner,
    cases_dir: &Path,
) -> Result<Benchmark, GapError> {
    std::fs::create_dir_all(cases_dir).map_err(GapError::io(cases_dir))?;
    let plan = if quick { Plan::quick() } else { Plan::full() };
    let nt = plan.tests.len();
    let nf = plan.fs.len();
    let mut labels: Vec<String> = vec!["none".into()];
    labels.extend(plan.cands.iter().map(|c| c.0.to_string()));
    // Draw the cases first, so every DEM run is known and one batch keeps the cores busy.
    let mut rng = Rng(seed ^ 0x5eed);
    let drawn: Vec<Drawn> = (0..cases as u64)
        .map(|k| {
            let hidden = (rng.next() * labels.len() as f64) as usize % labels.len();
            let true_fs = 70.0 + 100.0 * rng.next();
            let strength = if hidden == 0 {
                0.0
            } else {
                let (_, _, th, off) = plan.cands[hidden - 1];
                // Between 50 % and 100 % of the way from "off" to the far end of the grid.
                let far = if off == th[0] { th[2] } else { th[0] };
                off + (far - off) * (0.5 + 0.5 * rng.next())
            };
            // The measurement noise from the case's own stream: what the lab reads off a test
            // (TIMES) does not change which cases are drawn.
            let mut own = Rng((seed ^ 0x0b5e).wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15)));
            let noise = (0..nt * PER_TEST).map(|_| own.normal()).collect();
            Drawn {
                hidden,
                true_fs,
                strength,
                noise,
            }
        })
        .collect();
    let mut jobs = Vec::new();
    for t in 0..nt {
        for &f in &plan.fs {
            for s in 1..=plan.base_seeds {
                jobs.push(plan.job(t, f, s, None));
            }
        }
    }
    let n_base = jobs.len();
    for (_, path, th, off) in plan.cands {
        for t in 0..nt {
            for v in th.iter().filter(|v| **v != *off) {
                for &f in &plan.fs {
                    jobs.push(plan.job(t, f, 1, Some((path, *v))));
                }
            }
        }
    }
    let n_grid = jobs.len();
    for (k, d) in drawn.iter().enumerate() {
        let effect = (d.hidden > 0).then(|| (plan.cands[d.hidden - 1].1, d.strength));
        for t in 0..nt {
            jobs.push(plan.job(t, d.true_fs, 1000 + k as u64, effect));
        }
    }
    runner.progress.note(&format!(
        "gap benchmark: {} DEM runs ({} base grid with {} fills per point, {} candidate grids, {} for {cases} cases)",
        jobs.len(),
        n_base,
        plan.base_seeds,
        n_grid - n_base,
        jobs.len() - n_grid
    ));
    // Every run gives `nm` observations: the final spread, then the spread at each of TIMES.
    let nm = PER_TEST;
    let obs: Vec<Vec<f64>> = runner
        .run(&jobs)?
        .iter()
        .map(|c| {
            c.outcome
                .as_ref()
                .and_then(observe)
                .ok_or_else(|| GapError::NoValue {
                    key: c.key.clone(),
                    what: "final spread and spread series".into(),
                    error: c.error.clone(),
                })
        })
        .collect::<Result<_, _>>()?;
    // Grid rows are observations, test by test (row r is test r / nm, observation r % nm).
    let nr = nt * nm;
    let group: Vec<usize> = (0..nr).map(|r| r / nm).collect();
    let fills = plan.base_seeds as usize;
    let mut flat = Vec::with_capacity(n_base);
    for t in 0..nt {
        let runs = &obs[t * nf * fills..(t + 1) * nf * fills];
        for m in 0..nm {
            flat.extend(runs.iter().map(|o| o[m]));
        }
    }
    // Base grid: the mean over fills; the replicates give the model's own noise.
    let (raw_base, model_noise) = base_from_fills(&plan.fs, fills, &flat);
    let (base_grid, _) = raw_base.smoothed(1, 33);
    let mut grids = Vec::new();
    let mut scatter = Vec::new();
    let mut at = n_base;
    for (_, _, th, off) in plan.cands {
        let nv = th.len() - 1;
        let mut flat = Vec::with_capacity(nr * nv * nf);
        for t in 0..nt {
            let runs = &obs[at + t * nv * nf..at + (t + 1) * nv * nf];
            for m in 0..nm {
                flat.extend(runs.iter().map(|o| o[m]));
            }
        }
        at += nt * nv * nf;
        let (g, s) = candidate_grid(th, *off, &raw_base, &flat).smoothed(9, 33);
        grids.push(g);
        scatter.push(s);
    }
    runner.progress.note(&format!(
        "gap benchmark: one run's scatter (replicate fills of the base grid), per test, final and at {TIMES:?} s: {:?} mm",
        model_noise
            .iter()
            .map(|m| (m * 10.0).round() / 10.0)
            .collect::<Vec<_>>()
    ));
    let mut confusion = vec![vec![0usize; labels.len()]; labels.len()];
    let mut out = Vec::new();
    let rms = |z: &[f64]| (z.iter().map(|x| x * x).sum::<f64>() / z.len().max(1) as f64).sqrt();
    for (k, d) in drawn.iter().enumerate() {
        let truth: Vec<f64> = (0..nt)
            .flat_map(|t| obs[n_grid + k * nt + t].clone())
            .collect();
        let sigma: Vec<f64> = truth.iter().map(|s| 0.05 * s).collect();
        let meas: Vec<f64> = truth
            .iter()
            .zip(&sigma)
            .zip(&d.noise)
            .map(|((t, s), e)| t + s * e)
            .collect();
        // The diagnosis sees only what the lab file says.
        let lab_file = cases_dir.join(format!("case-{k:02}.toml"));
        let (meas, sigma) = write_and_read_case(&plan, &lab_file, k, &meas, &sigma)?;
        let max_effect = if d.hidden == 0 {
            0.0
        } else {
            let g = &grids[d.hidden - 1];
            let off = plan.cands[d.hidden - 1].3;
            (0..nr)
                .map(|r| {
                    ((g.predict(r, d.strength, d.true_fs) - g.predict(r, off, d.true_fs))
                        / sigma[r])
                        .abs()
                })
                .fold(0.0, f64::max)
        };
        // Measurement σ and the model's noise together (`effective_sigma`); a candidate's own
        // noise includes its runs' scatter about its surface.
        let s_eff = effective_sigma(&sigma, &model_noise);
        let base_score = score_grouped("none", &base_grid, &meas, &s_eff, 0, &group);
        let scores: Vec<Score> = plan
            .cands
            .iter()
            .zip(grids.iter().zip(&scatter))
            .map(|(c, (g, sc))| {
                let s_c = effective_sigma(&sigma, &candidate_noise(&model_noise, sc));
                score_noisy(c.0, g, &meas, &s_c, &s_eff, 1, &group)
            })
            .collect();
        let v = verdict(&base_score, &scores).map_or(0, |i| i + 1);
        let counted = d.hidden == 0 || max_effect > 3.0;
        let after = if v == 0 {
            base_score.loo_z.clone()
        } else {
            scores[v - 1].loo_z.clone()
        };
        if counted {
            confusion[d.hidden][v] += 1;
        }
        let (before_rms, after_rms) = (rms(&base_score.loo_z), rms(&after));
        runner.progress.note(&format!(
            "  case {k:>2}: hidden {:<18} strength {:.3} f_s {:.1}: moves a test by {max_effect:.1} sigma; verdict {:<18} {} (left-out RMS {before_rms:.2} -> {after_rms:.2})",
            labels[d.hidden], d.strength, d.true_fs, labels[v],
            if !counted { "not counted" } else if v == d.hidden { "correct" } else { "wrong" }
        ));
        out.push(Case {
            lab_file: lab_file.display().to_string(),
            hidden: labels[d.hidden].clone(),
            strength: d.strength,
            true_f_s: d.true_fs,
            max_effect_sigma: max_effect,
            counted,
            verdict: labels[v].clone(),
            correct: v == d.hidden,
            measured_mm: meas,
            loo_z_before: base_score.loo_z.clone(),
            loo_z_after: after,
            loo_rms_before: before_rms,
            loo_rms_after: after_rms,
            shrink: if before_rms > 0.0 {
                1.0 - after_rms / before_rms
            } else {
                0.0
            },
            scores: std::iter::once(base_score).chain(scores).collect(),
        });
    }
    let counted: Vec<&Case> = out.iter().filter(|c| c.counted).collect();
    let correct = counted.iter().filter(|c| c.correct).count();
    let mut shrink: Vec<f64> = counted
        .iter()
        .filter(|c| c.hidden != "none")
        .map(|c| c.shrink)
        .collect();
    shrink.sort_by(f64::total_cmp);
    Ok(Benchmark {
        tests: plan.tests.iter().map(|t| t.0).collect(),
        observations: std::iter::once("final spread [mm]".to_string())
            .chain(TIMES.iter().map(|t| format!("spread at {t} s [mm]")))
            .collect(),
        counted: counted.len(),
        correct_rate: correct as f64 / counted.len().max(1) as f64,
        none_named_in_none_cases: out
            .iter()
            .filter(|c| c.hidden == "none" && c.verdict != "none")
            .count(),
        median_shrink: shrink.get(shrink.len() / 2).copied().unwrap_or(0.0),
        labels,
        confusion,
        cases: out,
        model_noise_mm: model_noise,
        surface_scatter_mm: scatter,
        dem_runs: jobs.len(),
    })
}
