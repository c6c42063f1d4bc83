//! `scmflow gap benchmark`: the diagnosis checked blind on synthetic lab data, through the very
//! pipeline users run ([`super::diagnose`], the effect library's candidates and grids).
//!
//! Five small apparatus (a cone and four cylinders of H/D 0.5–4, quarter models of 400–950
//! elements, rested 0.2 s before a 0.3 m/s lift) stand in for a lab programme. Each case draws
//! a hidden class — none, one of the library's physical candidates (each at 50–100 % of the
//! way from "off" to the far end of its grid), or an effect the library does not contain (a
//! viscous shear dashpot, `model.shear_dashpot = parallel`: rate-dependent dissipation no
//! candidate models) — and a true f_s, runs the DEM with it on a fresh fill (its own seed, as
//! a new batch in the lab), adds measurement noise at σ = 5 % of each value, and writes the lab
//! file a lab would hand over (`cases/case-NN.toml`: tests, procedure, the final spread and the
//! spread at [`TIMES`] after the lift starts, with σ — not the class, its strength or f_s).
//! The diagnosis then reads that file and runs [`super::diagnose`] with the default options:
//! the calibration of f_s, the where stage, and the which stage over the default candidates
//! of the library on the grid method. Runs are shared between cases through the cache (the
//! calibration's ladder, the which stage's fixed f_s lattice, [`super::which::f_s_window`]).
//!
//! A case is *counted* when it is a none- or an out-of-library case, or when its effect moves
//! some observation by more than 3σ (measured on the diagnosis's own smoothed surface of that
//! candidate at the true f_s). The verdict's label is the named candidate, `none` (nothing
//! named, the base model within noise) or `unexplained` (nothing named, the base model beyond
//! noise). Correct: the hidden candidate named; `none` for a none-case; for the out-of-library
//! class, a gap that no candidate explains (`unexplained`, or a candidate named whose left-out
//! residuals stay beyond noise, which the verdict words as "no candidate explains the gap").
//!
//! `--quick` is the same with coarse elements (10 mm), three tests, two candidates and few
//! cases: a smoke version for the test suite.

use super::candidates::noise_gate;
use super::lab::LabData;
use super::pipeline::{Candidates, Options};
use super::residuals::{series_at, simulated};
use super::which::default_candidates;
use super::GapError;
use crate::gap::catalogue::Candidate;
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

/// What the synthetic lab reads off every test besides the final spread: the spread (mean
/// diameter) at these times after the lift starts \[s\], as a video gives it. An effect that
/// moves every final spread alike is confounded with f_s; how fast the mortar gets there
/// tells many of them apart. Chosen on the candidate grids of benchmark v3, before any case
/// of it ran (docs/gap.md).
pub const TIMES: [f64; 3] = [0.1, 0.2, 0.3];

/// The synthetic lab's lift speed [m/s].
const LIFT: f64 = 0.3;

/// The synthetic lab's rest between levelling and the lift [s] (thixotropy acts on it).
const REST: f64 = 0.2;

/// The out-of-library class: its label and the scenario value that makes it.
const UNEXPLAINED: (&str, &str, &str) = ("viscous_shear", "model.shear_dashpot", "parallel");

/// What one benchmark runs.
struct Plan {
    tests: &'static [TestDef],
    /// The candidates the diagnosis tries (the hidden physical classes are these).
    candidates: Vec<&'static Candidate>,
    /// The diagnosis's candidate option (the default for the full benchmark).
    option: Candidates,
    /// Extra settings (fidelity), part of the lab's procedure.
    extra: Vec<Override>,
    /// Cache-key prefix of the cases' own runs.
    prefix: &'static str,
}

impl Plan {
    fn full() -> Plan {
        Plan {
            tests: &TESTS,
            candidates: vec![],
            option: Candidates::Default,
            extra: vec![],
            prefix: "b4",
        }
    }

    /// Coarse elements, three tests, two candidates.
    fn quick() -> Plan {
        let pick = ["rolling_resistance", "plate_slip"];
        let c: Vec<&'static Candidate> = pick
            .iter()
            .map(|n| crate::gap::catalogue::candidate(n).expect("a library candidate"))
            .collect();
        Plan {
            tests: &TESTS[1..4],
            candidates: c.clone(),
            option: Candidates::List(c),
            extra: vec![Override::number("material.radius", 0.005)],
            prefix: "b4q",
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
            Override::number("procedure.rest_time", REST),
            Override::number("procedure.lift_speed", LIFT),
            Override::number("procedure.max_time", 5.0),
            Override::H(0.5),
        ];
        s.extend(self.extra.iter().cloned());
        s
    }
}

/// A run's observations, in the order the lab file lists them (`gap::observe`): the final
/// mean spread diameter, then the one at each of [`TIMES`] after the lift starts [mm].
fn observe(o: &RunOutcome) -> Option<Vec<f64>> {
    let h = o.history.as_ref()?;
    let mut v = vec![simulated(o, "mean_diameter_mm")?];
    for t in TIMES {
        v.push(series_at(h, "spread_mm", t)?);
    }
    Some(v)
}

/// Case `k`'s synthetic lab file (what a lab would hand over: tests, procedure, measured
/// values with σ; not the hidden class, its strength or the true f_s). `meas` and `sigma` are
/// laid out as [`observe`] gives them, test by test.
fn case_text(plan: &Plan, k: usize, meas: &[f64], sigma: &[f64]) -> String {
    let nm = TIMES.len() + 1;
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
    text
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

/// One synthetic case and its verdict.
#[derive(Serialize, Debug)]
pub struct Case {
    /// The lab file the diagnosis read (the hidden class is not in it).
    pub lab_file: String,
    /// The hidden class: `none`, a candidate's name, or the out-of-library class.
    pub hidden: String,
    /// Its strength (the candidate's parameter; 0 for none and the out-of-library class).
    pub strength: f64,
    /// The true f_s \[Pa\].
    pub true_f_s: f64,
    /// How far the hidden candidate moves the most affected observation, in measurement σ
    /// (on the diagnosis's smoothed surface of that candidate at the true f_s, so the model's
    /// own scatter does not inflate it); 0 for the other classes.
    pub max_effect_sigma: f64,
    /// Counted in the rate (see the module's doc).
    pub counted: bool,
    /// The f_s the diagnosis calibrated \[Pa\].
    pub calibrated_f_s: f64,
    /// The verdict's label: a candidate's name, `none` or `unexplained`.
    pub verdict: String,
    /// The named candidate brings the left-out residuals within noise.
    pub explains: bool,
    /// The verdict in the diagnosis's words.
    pub verdict_text: String,
    /// The verdict is right for the hidden class.
    pub correct: bool,
    /// What the lab file says, test by test (final spread, then the series) \[mm\].
    pub measured_mm: Vec<f64>,
    /// Left-out residuals (z) of the base model.
    pub loo_z_before: Vec<f64>,
    /// Left-out residuals (z) of the verdict's model (= before when nothing is named).
    pub loo_z_after: Vec<f64>,
    /// RMS of `loo_z_before`.
    pub loo_rms_before: f64,
    /// RMS of `loo_z_after`.
    pub loo_rms_after: f64,
    /// 1 − after / before of the left-out RMS (0 when nothing is named).
    pub shrink: f64,
    /// The base model's left-out Σz², and the χ² gate it is compared with.
    pub base_loo_chi2: f64,
    /// See `base_loo_chi2`.
    pub noise_gate: f64,
    /// Every candidate's score, then the base model's.
    pub scores: Vec<super::candidates::Score>,
}

/// The benchmark's result (`benchmark.json`).
#[derive(Serialize, Debug)]
pub struct Benchmark {
    /// The synthetic tests.
    pub tests: Vec<&'static str>,
    /// What each test gives, in the order of every per-observation array.
    pub observations: Vec<String>,
    /// The candidates the diagnosis tried (the library's default for this lab).
    pub candidates: Vec<&'static str>,
    /// Every case.
    pub cases: Vec<Case>,
    /// Cases counted in the rate.
    pub counted: usize,
    /// Correct verdicts among the counted cases.
    pub correct_rate: f64,
    /// None-cases in which an effect was named (false alarms).
    pub none_named_in_none_cases: usize,
    /// Rows of the confusion matrix: `none`, the candidates, the out-of-library class.
    pub labels: Vec<String>,
    /// Its columns: `none`, the candidates, `unexplained`.
    pub verdict_labels: Vec<String>,
    /// confusion\[hidden\]\[verdict\] over the counted cases.
    pub confusion: Vec<Vec<usize>>,
    /// Median shrink of the left-out RMS over the counted cases whose hidden candidate was
    /// named.
    pub median_shrink_when_right: f64,
    /// DEM runs the cases and their diagnoses used (shared runs counted once).
    pub dem_runs: usize,
}

struct Drawn {
    /// 0 = none, 1..=n = candidate, n + 1 = out of library.
    hidden: usize,
    true_fs: f64,
    strength: f64,
    noise: Vec<f64>,
}

/// Run the benchmark: `cases` synthetic cases drawn from `seed` (`quick`: the small
/// version), every DEM run through `runner`, each case's lab file written into `cases_dir`
/// and diagnosed by [`super::diagnose`] with the default options, except the grid method's
/// `design` ([`super::which::GridDesign`]).
pub fn benchmark(
    cases: usize,
    seed: u64,
    quick: bool,
    design: super::which::GridDesign,
    runner: &Runner,
    cases_dir: &Path,
) -> Result<Benchmark, GapError> {
    design.check()?;
    std::fs::create_dir_all(cases_dir).map_err(GapError::io(cases_dir))?;
    let mut plan = if quick { Plan::quick() } else { Plan::full() };
    let nt = plan.tests.len();
    let nm = TIMES.len() + 1;
    if plan.candidates.is_empty() {
        // The library's default for a lab of these tests (any values: only the tests count).
        let text = case_text(&plan, 0, &vec![300.0; nt * nm], &vec![15.0; nt * nm]);
        let lab = LabData::parse(Path::new("benchmark"), &text)?;
        plan.candidates = default_candidates(&lab.tests.iter().collect::<Vec<_>>());
    }
    let nc = plan.candidates.len();
    let mut labels: Vec<String> = vec!["none".into()];
    labels.extend(plan.candidates.iter().map(|c| c.name.to_string()));
    labels.push(UNEXPLAINED.0.into());
    let mut verdict_labels = labels.clone();
    *verdict_labels.last_mut().expect("labels") = "unexplained".into();
    // Draw the cases first, so their own runs go in one batch that keeps the cores busy.
    let mut rng = Rng(seed ^ 0x5eed_0004);
    let drawn: Vec<Drawn> = (0..cases as u64)
        .map(|k| {
            let hidden = (rng.next() * labels.len() as f64) as usize % labels.len();
            let true_fs = 70.0 + 100.0 * rng.next();
            let strength = if (1..=nc).contains(&hidden) {
                let c = plan.candidates[hidden - 1];
                let far = c.far();
                // Between 50 % and 100 % of the way from "off" to the far end of the grid.
                c.off + (far - c.off) * (0.5 + 0.5 * rng.next())
            } else {
                0.0
            };
            // The measurement noise from the case's own stream.
            let mut own = Rng((seed ^ 0x0b5e).wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15)));
            let noise = (0..nt * nm).map(|_| own.normal()).collect();
            Drawn {
                hidden,
                true_fs,
                strength,
                noise,
            }
        })
        .collect();
    let mut jobs = Vec::new();
    for (k, d) in drawn.iter().enumerate() {
        for t in 0..nt {
            let mut job = Job::new(format!("{}-case{k:02}-t{t}", plan.prefix), "pipe-3")
                .with_all(plan.lab_overrides(t))
                .with(Override::Seed(1000 + k as u64))
                .with(Override::Fs(d.true_fs));
            if (1..=nc).contains(&d.hidden) {
                let c = plan.candidates[d.hidden - 1];
                let sc = job.scenario().map_err(|error| {
                    GapError::Study(crate::study::StudyError::Scenario {
                        key: job.key.clone(),
                        error,
                    })
                })?;
                job = job.with(Override::number(
                    c.path,
                    c.value_for(sc.config(), d.strength),
                ));
            } else if d.hidden == nc + 1 {
                job = job.with(
                    Override::parse(&format!("{}={}", UNEXPLAINED.1, UNEXPLAINED.2))
                        .expect("a valid assignment"),
                );
            }
            jobs.push(job);
        }
    }
    runner.progress.note(&format!(
        "gap benchmark: {} cases ({} DEM runs of their own), each diagnosed by the lab pipeline with {} candidates",
        cases,
        jobs.len(),
        nc
    ));
    let truth: Vec<Vec<f64>> = runner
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
    let options = Options {
        candidates: plan.option.clone(),
        design,
        ..Options::default()
    };
    let mut confusion = vec![vec![0usize; labels.len()]; labels.len()];
    let mut out = Vec::new();
    let rms = |z: &[f64]| (z.iter().map(|x| x * x).sum::<f64>() / z.len().max(1) as f64).sqrt();
    for (k, d) in drawn.iter().enumerate() {
        // The hidden class: a library candidate, or the one outside the library.
        let library = (1..=nc).contains(&d.hidden);
        let outside = d.hidden == nc + 1;
        let truth: Vec<f64> = (0..nt).flat_map(|t| truth[k * nt + t].clone()).collect();
        let sigma: Vec<f64> = truth.iter().map(|s| 0.05 * s).collect();
        let meas: Vec<f64> = truth
            .iter()
            .zip(&sigma)
            .zip(&d.noise)
            .map(|((t, s), e)| t + s * e)
            .collect();
        // The diagnosis sees only what the lab file says, and runs as a user's would.
        let lab_file = cases_dir.join(format!("case-{k:02}.toml"));
        std::fs::write(&lab_file, case_text(&plan, k, &meas, &sigma))
            .map_err(GapError::io(&lab_file))?;
        let lab = LabData::load(&lab_file)?;
        runner.progress.note(&format!("gap benchmark: case {k}"));
        let diag = match super::diagnose(&lab, &options, runner) {
            Ok(d) => d,
            // The pipeline's answer that f_s alone cannot match the calibration tests: a gap
            // that no candidate was asked to explain.
            Err(GapError::Calibration(why)) => {
                let column = labels.len() - 1;
                // A library effect's size is unknown without the which stage's surfaces.
                let counted = !library;
                let correct = outside;
                if counted {
                    confusion[d.hidden][column] += 1;
                }
                runner.progress.note(&format!(
                    "  case {k:>2}: hidden {:<20} f_s {:.1}: calibration failed ({why}); verdict unexplained{}",
                    labels[d.hidden], d.true_fs,
                    if !counted { ", not counted" } else if correct { ", correct" } else { ", wrong" }
                ));
                out.push(Case {
                    lab_file: lab_file.display().to_string(),
                    hidden: labels[d.hidden].clone(),
                    strength: d.strength,
                    true_f_s: d.true_fs,
                    max_effect_sigma: 0.0,
                    counted,
                    calibrated_f_s: f64::NAN,
                    verdict: "unexplained".into(),
                    explains: false,
                    verdict_text: format!("calibration failed: {why}"),
                    correct,
                    measured_mm: meas,
                    loo_z_before: vec![],
                    loo_z_after: vec![],
                    loo_rms_before: f64::NAN,
                    loo_rms_after: f64::NAN,
                    shrink: 0.0,
                    base_loo_chi2: f64::NAN,
                    noise_gate: f64::NAN,
                    scores: vec![],
                });
                continue;
            }
            Err(e) => return Err(e),
        };
        let w = diag.which.as_ref().ok_or_else(|| {
            GapError::Data(format!(
                "case {k}: the which stage did not run ({})",
                diag.skipped.as_deref().unwrap_or("?")
            ))
        })?;
        let sigma_obs = &w.sigma;
        let max_effect = if library {
            let g = &w.surfaces[d.hidden - 1];
            let off = plan.candidates[d.hidden - 1].off;
            (0..sigma_obs.len())
                .map(|r| {
                    ((g.predict(r, d.strength, d.true_fs) - g.predict(r, off, d.true_fs))
                        / sigma_obs[r])
                        .abs()
                })
                .fold(0.0, f64::max)
        } else {
            0.0
        };
        let gate = noise_gate(w.tests.len());
        let v = match &w.verdict {
            Some(name) => labels.iter().position(|l| l == name).unwrap_or(0),
            None if w.base.loo_chi2 > gate => nc + 1,
            None => 0,
        };
        let counted = !library || max_effect > 3.0;
        let correct = if outside {
            !w.explains && v != 0
        } else {
            v == d.hidden
        };
        // The out-of-library class is right as "unexplained" whether or not a candidate was
        // named as the best that does not explain it.
        let column = if outside && correct { nc + 1 } else { v };
        if counted {
            confusion[d.hidden][column] += 1;
        }
        let (before_rms, after_rms) = (rms(&w.before), rms(&w.after));
        runner.progress.note(&format!(
            "  case {k:>2}: hidden {:<20} strength {:.3} f_s {:.1} (calibrated {:.1}): moves an observation by {max_effect:.1} sigma; verdict {:<20}{} {} (left-out RMS {before_rms:.2} -> {after_rms:.2})",
            labels[d.hidden], d.strength, d.true_fs, diag.f_s, verdict_labels[v],
            if w.verdict.is_some() && !w.explains { " (does not explain)" } else { "" },
            if !counted { "not counted" } else if correct { "correct" } else { "wrong" }
        ));
        out.push(Case {
            lab_file: lab_file.display().to_string(),
            hidden: labels[d.hidden].clone(),
            strength: d.strength,
            true_f_s: d.true_fs,
            max_effect_sigma: max_effect,
            counted,
            calibrated_f_s: diag.f_s,
            verdict: verdict_labels[v].clone(),
            explains: w.explains,
            verdict_text: w.verdict_text.clone(),
            correct,
            measured_mm: meas,
            loo_z_before: w.before.clone(),
            loo_z_after: w.after.clone(),
            loo_rms_before: before_rms,
            loo_rms_after: after_rms,
            shrink: if before_rms > 0.0 && w.verdict.is_some() {
                1.0 - after_rms / before_rms
            } else {
                0.0
            },
            base_loo_chi2: w.base.loo_chi2,
            noise_gate: gate,
            scores: w
                .candidates
                .iter()
                .map(|c| c.score.clone())
                .chain(std::iter::once(w.base.clone()))
                .collect(),
        });
    }
    let counted: Vec<&Case> = out.iter().filter(|c| c.counted).collect();
    let correct = counted.iter().filter(|c| c.correct).count();
    let mut shrink: Vec<f64> = counted
        .iter()
        .filter(|c| c.correct && c.hidden != "none" && c.hidden != UNEXPLAINED.0)
        .map(|c| c.shrink)
        .collect();
    shrink.sort_by(f64::total_cmp);
    Ok(Benchmark {
        tests: plan.tests.iter().map(|t| t.0).collect(),
        observations: std::iter::once("final spread [mm]".to_string())
            .chain(TIMES.iter().map(|t| format!("spread at {t} s [mm]")))
            .collect(),
        candidates: plan.candidates.iter().map(|c| c.name).collect(),
        counted: counted.len(),
        correct_rate: correct as f64 / counted.len().max(1) as f64,
        none_named_in_none_cases: out
            .iter()
            .filter(|c| c.hidden == "none" && c.verdict != "none" && c.verdict != "unexplained")
            .count(),
        median_shrink_when_right: shrink.get(shrink.len() / 2).copied().unwrap_or(0.0),
        labels,
        verdict_labels,
        confusion,
        cases: out,
        dem_runs: runner.jobs_seen(),
    })
}
