//! `scmflow gap benchmark [--cases N] [--seed S] [--json]`: the diagnosis checked blind on
//! synthetic lab data.
//!
//! Four small pipe cones (Ø50/60 mm × 50/90 mm, quarter models, 1.5 s) stand in for a lab
//! programme. Each case draws a hidden effect (or none), a random strength and a random true
//! f_s, runs the DEM with it, adds measurement noise at σ = 5 % of each spread, and hands the
//! diagnosis only the noisy numbers. The diagnosis fits each candidate on a grid of DEM runs
//! (parameter × f_s, shared by all cases and cached in `--runs`) by leave-one-test-out and
//! names an effect or none. Reported: the confusion matrix, the rate of correct verdicts, and
//! the shrink of the left-out residuals with the chosen effect.

use super::batch::{run_all, Job};
use scmflow::gap::candidates::{combined_sigma, score, verdict, Grid};
use scmflow::gap::residuals::simulated;
use serde::Serialize;
use std::path::Path;

/// (D, H) of the synthetic tests [m].
const TESTS: [(f64, f64); 4] = [(0.05, 0.05), (0.05, 0.09), (0.06, 0.05), (0.06, 0.09)];
/// f_s grid [Pa].
const FS: [f64; 5] = [40.0, 56.6, 80.0, 113.1, 160.0];

/// (name, scenario path, grid values ascending, value that means "off").
const CANDS: [(&str, &str, [f64; 3], f64); 4] = [
    (
        "rolling_resistance",
        "effects.rolling_resistance",
        [0.0, 0.15, 0.3],
        0.0,
    ),
    ("plate_slip", "effects.plate_slip", [0.0, 0.4, 0.8], 0.0),
    (
        "mould_adhesion",
        "effects.mould_adhesion",
        [0.0, 3.0, 6.0],
        0.0,
    ),
    ("lift_speed", "procedure.lift_speed", [0.1, 0.3, 0.5], 0.5),
];

fn sets(d: f64, h: f64) -> Vec<String> {
    vec![
        format!("apparatus.bottom_diameter={d}"),
        format!("apparatus.top_diameter={d}"),
        format!("apparatus.height={h}"),
        "apparatus.plate_size=0.5".into(),
        "procedure.settle_time=0.05".into(),
        "procedure.lift_speed=0.5".into(),
        "procedure.max_time=1.5".into(),
        "h=0.5".into(),
    ]
}

fn job(t: usize, fs: f64, extra: Option<(&str, f64)>) -> Job {
    let (d, h) = TESTS[t];
    let mut s = sets(d, h);
    s.push(format!("f_s={fs}"));
    let mut key = format!("bench-t{t}-fs-{fs:.3}");
    if let Some((path, v)) = extra {
        s.push(format!("{path}={v}"));
        key.push_str(&format!("-{path}-{v:.4}"));
    }
    Job {
        key,
        scenario: "pipe-3".into(),
        sets: s,
    }
}

fn spreads(jobs: &[Job], workers: usize, dir: &Path) -> anyhow::Result<Vec<f64>> {
    run_all(jobs, workers, dir)?
        .iter()
        .map(|c| {
            c.outcome
                .as_ref()
                .and_then(|o| simulated(o, "spread_mm"))
                .ok_or_else(|| anyhow::anyhow!("run {} failed: {:?}", c.key, c.error))
        })
        .collect()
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
struct Case {
    hidden: String,
    strength: f64,
    true_f_s: f64,
    max_effect_sigma: f64,
    counted: bool,
    verdict: String,
    correct: bool,
    loo_rms_before: f64,
    loo_rms_after: f64,
}

#[derive(Serialize, Debug)]
pub struct Benchmark {
    cases: Vec<Case>,
    counted: usize,
    correct_rate: f64,
    none_named_in_none_cases: usize,
    labels: Vec<String>,
    /// confusion[hidden][verdict] over the counted cases, in `labels` order.
    confusion: Vec<Vec<usize>>,
    median_shrink: f64,
    model_noise_mm: Vec<f64>,
}

pub fn benchmark(cases: usize, seed: u64, workers: usize, dir: &Path) -> anyhow::Result<Benchmark> {
    // The grids, shared by every case.
    let nt = TESTS.len();
    let mut grids = Vec::new();
    let base_jobs: Vec<Job> = (0..nt)
        .flat_map(|t| FS.iter().map(move |&f| job(t, f, None)))
        .collect();
    let base = spreads(&base_jobs, workers, dir)?;
    let base_grid = Grid {
        theta: vec![0.0],
        fs: FS.to_vec(),
        values: (0..nt)
            .map(|t| vec![base[t * FS.len()..(t + 1) * FS.len()].to_vec()])
            .collect(),
    };
    for (name, path, th, off) in CANDS {
        let jobs: Vec<Job> = (0..nt)
            .flat_map(|t| {
                th.iter().flat_map(move |&v| {
                    FS.iter()
                        .map(move |&f| job(t, f, (v != off).then_some((path, v))))
                })
            })
            .collect();
        eprintln!("gap benchmark: grid of {name} ({} runs)", jobs.len());
        let v = spreads(&jobs, workers, dir)?;
        let per = th.len() * FS.len();
        grids.push(Grid {
            theta: th.to_vec(),
            fs: FS.to_vec(),
            values: (0..nt)
                .map(|t| {
                    (0..th.len())
                        .map(|i| v[t * per + i * FS.len()..t * per + (i + 1) * FS.len()].to_vec())
                        .collect()
                })
                .collect(),
        });
    }
    let model_noise = base_grid.model_noise();
    eprintln!(
        "gap benchmark: model noise per test (scatter of the base grid about a smooth curve): {:?} mm",
        model_noise.iter().map(|m| (m * 10.0).round() / 10.0).collect::<Vec<_>>()
    );
    let mut labels: Vec<String> = vec!["none".into()];
    labels.extend(CANDS.iter().map(|c| c.0.to_string()));
    let mut confusion = vec![vec![0usize; labels.len()]; labels.len()];
    let mut out = Vec::new();
    let mut rng = Rng(seed ^ 0x5eed);
    for k in 0..cases {
        let h = (rng.next() * labels.len() as f64) as usize % labels.len();
        let true_fs = 50.0 + 70.0 * rng.next();
        let (strength, extra) = if h == 0 {
            (0.0, None)
        } else {
            let (_, path, th, off) = CANDS[h - 1];
            // A strength between 40 % and 100 % of the way from "off" to the far end.
            let far = if off == th[0] { th[2] } else { th[0] };
            let s = off + (far - off) * (0.4 + 0.6 * rng.next());
            (s, Some((path, s)))
        };
        let jobs: Vec<Job> = (0..nt).map(|t| job(t, true_fs, extra)).collect();
        let truth = spreads(&jobs, workers, dir)?;
        let sigma: Vec<f64> = truth.iter().map(|s| 0.05 * s).collect();
        let meas: Vec<f64> = truth
            .iter()
            .zip(&sigma)
            .map(|(t, s)| t + s * rng.normal())
            .collect();
        // How far the hidden effect moves each test, against the base model at the same f_s.
        let max_effect = (0..nt)
            .map(|t| ((truth[t] - base_grid.predict(t, 0.0, true_fs)) / sigma[t]).abs())
            .fold(0.0, f64::max);
        // The diagnosis weighs residuals by measurement and model noise together.
        let s_eff = combined_sigma(&sigma, &model_noise);
        let base_score = score("none", &base_grid, &meas, &s_eff, 0);
        let scores: Vec<_> = CANDS
            .iter()
            .zip(&grids)
            .map(|(c, g)| score(c.0, g, &meas, &s_eff, 1))
            .collect();
        let v = verdict(&base_score, &scores).map_or(0, |i| i + 1);
        let counted = h == 0 || max_effect > 3.0;
        let rms = |z: &[f64]| (z.iter().map(|x| x * x).sum::<f64>() / z.len() as f64).sqrt();
        let after = if v == 0 {
            rms(&base_score.loo_z)
        } else {
            rms(&scores[v - 1].loo_z)
        };
        if counted {
            confusion[h][v] += 1;
        }
        eprintln!(
            "  case {k:>2}: hidden {:<18} strength {strength:.3} f_s {true_fs:.1}: moves a test by {max_effect:.1} sigma; verdict {:<18} {}",
            labels[h], labels[v], if v == h { "correct" } else { "wrong" }
        );
        out.push(Case {
            hidden: labels[h].clone(),
            strength,
            true_f_s: true_fs,
            max_effect_sigma: max_effect,
            counted,
            verdict: labels[v].clone(),
            correct: v == h,
            loo_rms_before: rms(&base_score.loo_z),
            loo_rms_after: after,
        });
    }
    let counted: Vec<&Case> = out.iter().filter(|c| c.counted).collect();
    let correct = counted.iter().filter(|c| c.correct).count();
    let mut shrink: Vec<f64> = out
        .iter()
        .filter(|c| c.counted && c.hidden != "none" && c.loo_rms_before > 0.0)
        .map(|c| 1.0 - c.loo_rms_after / c.loo_rms_before)
        .collect();
    shrink.sort_by(f64::total_cmp);
    Ok(Benchmark {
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
    })
}
