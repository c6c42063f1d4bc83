//! `scmflow gap DATA [--f-s X] [--h H] [--runs DIR] [--jobs N] [--out DIR] [--json]`
//!
//! The sim-to-real gap diagnosis. Stages built so far: (1) calibrate the base model's f_s on
//! the calibration tests (the paper's procedure, generalised: the σ-weighted mean residual of
//! the calibration tests is brought to zero), (2) *where*: residuals per test and metric in σ
//! and their correlation with the tests' descriptors. The candidate stage (which effect, how far
//! the gap shrinks) is not built yet; the report says so. Runs are cached in `--runs`
//! (resumable; a configuration already run under another name is reused).

use super::batch::{run_all, Cached, Job};
use super::gap_which::job;
use clap::Args;
use scmflow::gap::candidates::least_squares;
use scmflow::gap::lab::{LabData, LabTest};
use scmflow::gap::residuals::{by_phase, correlations, residuals, Residual};
use scmflow::report::svg::{Chart, Series};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct GapArgs {
    /// Lab-data file (TOML, see examples/lab/).
    pub data: PathBuf,
    /// Use this f_s [Pa] instead of calibrating.
    #[arg(long = "f-s", value_name = "PA")]
    pub f_s: Option<f64>,
    /// Damping coefficient h of the base model.
    #[arg(long, default_value_t = 0.5)]
    pub h: f64,
    /// Run cache (resumable).
    #[arg(long, default_value = "gap-runs")]
    pub runs: PathBuf,
    /// Runs in parallel.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Write report.md, report.json and the charts here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the JSON report.
    #[arg(long)]
    pub json: bool,
    /// Extra `--set` applied to every test (e.g. a fidelity setting: material.radius=0.004).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Candidate effects for the which stage, comma-separated (names as in `src/effects`;
    /// default: the physical ones; `none` skips the stage).
    #[arg(long, value_delimiter = ',')]
    pub candidates: Vec<String>,
    /// Fidelity: `full` (the scenarios as they are) or `screening` (10 mm elements: about 16×
    /// cheaper; calibrate and diagnose at it, confirm at full).
    #[arg(long, default_value = "full")]
    pub fidelity: String,
    /// Which-stage method: `grid` (every candidate fitted with f_s on a grid of runs of every
    /// test, by leave-one-test-out; model noise from two fills) or `recalibrate` (f_s
    /// calibrated on the calibration tests for each candidate, the others predicted; far fewer
    /// runs of the expensive tests).
    #[arg(long, default_value = "grid")]
    pub which: String,
    #[arg(long, default_value_t = 20)]
    pub cases: usize,
    /// `gap benchmark`: seed of the synthetic cases.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// `gap benchmark`: the small version (coarse elements, two candidates; minutes).
    #[arg(long)]
    pub quick: bool,
}

fn outcome(c: &Cached, id: &str) -> anyhow::Result<serde_json::Value> {
    match (&c.outcome, &c.error) {
        (Some(o), _) => Ok(o.clone()),
        (None, Some(e)) => anyhow::bail!("test `{id}` failed: {e}"),
        _ => anyhow::bail!("test `{id}`: no result"),
    }
}

fn mean_z(tests: &[&LabTest], runs: &[Cached]) -> anyhow::Result<f64> {
    let mut s = 0.0;
    let mut n = 0.0;
    for (t, c) in tests.iter().zip(runs) {
        // The paper's procedure matches end values (a time series, if any, is left to the
        // diagnosis).
        for r in residuals(t, &outcome(c, &t.id)?)
            .into_iter()
            .filter(|r| r.phase == "final")
        {
            s += r.z;
            n += 1.0;
        }
    }
    anyhow::ensure!(
        n > 0.0,
        "the calibration tests have no simulated values to compare"
    );
    Ok(s / n)
}

pub fn run(a: GapArgs) -> anyhow::Result<ExitCode> {
    if a.data.as_os_str() == "benchmark" {
        let dir = if a.runs == std::path::Path::new("gap-runs") {
            PathBuf::from("gap-bench-runs")
        } else {
            a.runs.clone()
        };
        // The synthetic lab files go with the report (or with the runs without --out).
        let cases_dir = a.out.as_ref().unwrap_or(&dir).join("cases");
        let b = super::gap_bench::benchmark(a.cases, a.seed, a.quick, a.jobs, &dir, &cases_dir)?;
        let text = serde_json::to_string_pretty(&b)?;
        if let Some(out) = &a.out {
            std::fs::create_dir_all(out)?;
            std::fs::write(out.join("benchmark.json"), &text)?;
        }
        if a.json {
            println!("{text}");
        } else {
            let v: serde_json::Value = serde_json::from_str(&text)?;
            println!(
                "gap benchmark: {} counted cases, correct verdicts {:.0} %, effects named in none-cases: {}, median shrink of the left-out residuals {:.0} %",
                v["counted"], 100.0 * v["correct_rate"].as_f64().unwrap_or(0.0),
                v["none_named_in_none_cases"], 100.0 * v["median_shrink"].as_f64().unwrap_or(0.0)
            );
            println!("confusion (rows hidden, columns verdict): {}", v["labels"]);
            for (l, row) in v["labels"]
                .as_array()
                .into_iter()
                .flatten()
                .zip(v["confusion"].as_array().into_iter().flatten())
            {
                println!("  {:<20} {row}", l.as_str().unwrap_or(""));
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut a = a;
    match a.fidelity.as_str() {
        "full" => {}
        "screening" => a.set.insert(0, "material.radius=0.005".into()),
        other => anyhow::bail!("--fidelity must be `full` or `screening`, got `{other}`"),
    }
    anyhow::ensure!(
        ["grid", "recalibrate"].contains(&a.which.as_str()),
        "--which must be `grid` or `recalibrate`, got `{}`",
        a.which
    );
    let cands: Vec<&'static scmflow::effects::Candidate> =
        if a.candidates.is_empty() || a.candidates == ["none"] {
            vec![]
        } else {
            a.candidates
                .iter()
                .map(|n| {
                    scmflow::effects::candidate(n).ok_or_else(|| {
                        anyhow::anyhow!(
                            "--candidates: unknown effect `{n}` (known: {})",
                            scmflow::effects::CANDIDATES
                                .iter()
                                .map(|c| c.name)
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    })
                })
                .collect::<anyhow::Result<_>>()?
        };
    let lab = LabData::load(&a.data)?;
    let cal: Vec<&LabTest> = lab.tests.iter().filter(|t| t.calibration).collect();
    let all: Vec<&LabTest> = lab.tests.iter().collect();
    eprintln!(
        "gap: {} tests ({} for calibration) from {}",
        all.len(),
        cal.len(),
        a.data.display()
    );
    let mut trials = Vec::new();
    let f_s = match a.f_s {
        Some(f) => f,
        None => calibrate(&cal, &a, &mut trials)?,
    };
    eprintln!("gap: base model f_s = {f_s:.4} Pa, h = {}", a.h);
    let jobs: Vec<Job> = all
        .iter()
        .map(|t| job(t, f_s, a.h, 1, &a.set, None))
        .collect();
    let runs = run_all(&jobs, a.jobs, &a.runs)?;
    let mut res: Vec<Residual> = Vec::new();
    let mut durations = Vec::new();
    for (t, c) in all.iter().zip(&runs) {
        let o = outcome(c, &t.id)?;
        durations.push(o["sim_time_s"].as_f64().unwrap_or(0.0));
        res.extend(residuals(t, &o));
    }
    let corr = correlations(&all, &res, &durations);
    let phases = by_phase(&res);
    let cands = if a.candidates.is_empty() {
        super::gap_which::default_candidates(&all)
    } else {
        cands
    };
    let skipped = if cands.is_empty() {
        Some("not evaluated (--candidates none)".to_string())
    } else if all.len() < 3 {
        Some(format!(
            "not evaluated: the candidate stage needs at least 3 tests (leave-one-out fits f_s and one parameter), the data has {}",
            all.len()
        ))
    } else {
        None
    };
    let which = if skipped.is_some() {
        None
    } else {
        Some(match a.which.as_str() {
            "grid" => super::gap_which::which(&all, &cands, f_s, a.h, &a.set, a.jobs, &a.runs)?,
            "recalibrate" => super::gap_which::which_recalibrated(
                &all, &cands, f_s, a.h, &a.set, a.jobs, &a.runs,
            )?,
            other => anyhow::bail!("--which must be `grid` or `recalibrate`, got `{other}`"),
        })
    };
    let withheld: Vec<&Residual> = res.iter().filter(|r| !r.calibration).collect();
    let rms =
        |v: &[&Residual]| (v.iter().map(|r| r.z * r.z).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let report = serde_json::json!({
        "data": a.data, "f_s_pa": f_s, "h": a.h, "calibration_trials": trials,
        "where": {"residuals": res, "phases": phases, "correlations": corr, "rms_z_withheld": rms(&withheld)},
        "fidelity": a.fidelity, "sets": a.set,
        "candidates": which.as_ref().map(|w| serde_json::json!({
            "base": w.base, "candidates": w.candidates, "model_noise": w.model_noise,
            "sigma_effective": w.sigma_effective, "f_s_grid": w.f_s_grid, "dem_runs": w.dem_runs,
            "quantities": w.quantities, "method": w.method,
        })),
        "verdict": which.as_ref().map_or(skipped.clone().unwrap_or_default(), |w| w.verdict_text.clone()),
        "verdict_effect": which.as_ref().and_then(|w| w.verdict.clone()),
        "verdict_explains_gap": which.as_ref().map(|w| w.explains),
        "before": which.as_ref().map(|w| w.tests.iter().zip(&w.before).map(|(t, z)| serde_json::json!({"test": t, "z": z})).collect::<Vec<_>>()),
        "after": which.as_ref().map(|w| w.tests.iter().zip(&w.after).map(|(t, z)| serde_json::json!({"test": t, "z": z})).collect::<Vec<_>>()),
    });
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)?;
        std::fs::write(
            dir.join("report.json"),
            serde_json::to_string_pretty(&report)?,
        )?;
        let finals: Vec<&Residual> = res.iter().filter(|r| r.phase == "final").collect();
        let chart = Chart {
            title: format!("Residuals of the base model (f_s = {f_s:.1} Pa)"),
            x_label: "test (in file order)".into(),
            y_label: "(simulated - measured) / sigma".into(),
            series: vec![
                Series {
                    label: "calibration".into(),
                    points: finals
                        .iter()
                        .enumerate()
                        .filter(|(_, r)| r.calibration)
                        .map(|(k, r)| (k as f64 + 1.0, r.z))
                        .collect(),
                    markers: true,
                },
                Series {
                    label: "withheld".into(),
                    points: finals
                        .iter()
                        .enumerate()
                        .filter(|(_, r)| !r.calibration)
                        .map(|(k, r)| (k as f64 + 1.0, r.z))
                        .collect(),
                    markers: true,
                },
            ],
            ..Default::default()
        };
        std::fs::write(dir.join("residuals.svg"), chart.to_svg())?;
        let series_chart = series_chart(&res, f_s);
        if let Some(c) = &series_chart {
            std::fs::write(dir.join("residuals-series.svg"), c.to_svg())?;
        }
        let mut md = format!(
            "# Gap report: {}\n\nBase model f_s = {f_s:.4} Pa, h = {} (calibrated on {}).\n\n![residuals](residuals.svg)\n\n| test | quantity | t after release [s] | phase | measured | sigma | simulated | z | relative |\n|---|---|---|---|---|---|---|---|---|\n",
            lab.name,
            a.h,
            cal.iter().map(|t| t.id.as_str()).collect::<Vec<_>>().join(", ")
        );
        for r in &res {
            md.push_str(&format!(
                "| {}{} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:+.1} | {:+.1} % |\n",
                r.test,
                if r.calibration { " (cal.)" } else { "" },
                r.quantity,
                r.t_s.map_or("end".to_string(), |t| format!("{t:.2}")),
                r.phase,
                r.measured,
                r.sigma,
                r.simulated,
                r.z,
                100.0 * r.relative
            ));
        }
        if series_chart.is_some() {
            md.push_str("\nBy flow phase (series points: `release` while the mould is lifted or the gate opens in the simulation, `flow` until the simulated test ends, `at_rest` after; `final` = end values):\n\n![series residuals](residuals-series.svg)\n\n| test | quantity | phase | n | mean z | RMS z |\n|---|---|---|---|---|---|\n");
            for p in &phases {
                md.push_str(&format!(
                    "| {} | {} | {} | {} | {:+.1} | {:.1} |\n",
                    p.test, p.quantity, p.phase, p.n, p.mean_z, p.rms_z
                ));
            }
        }
        md.push_str("\nCorrelation of the spread residuals (z) with the tests' descriptors:\n\n| descriptor | Pearson r |\n|---|---|\n");
        for c in &corr {
            md.push_str(&format!("| {} | {:+.2} |\n", c.descriptor, c.r));
        }
        md.push_str(&format!(
            "\nRMS residual of the withheld tests: {:.1} sigma.\n",
            rms(&withheld)
        ));
        match &which {
            None => md.push_str(&format!(
                "\nWhich effect, how far: {}.\n",
                skipped.as_deref().unwrap_or("not evaluated")
            )),
            Some(w) => {
                md.push_str(&which_markdown(w));
                std::fs::write(dir.join("before-after.svg"), before_after_chart(w).to_svg())?;
            }
        }
        std::fs::write(dir.join("report.md"), md)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("base model: f_s = {f_s:.4} Pa, h = {}", a.h);
        for r in res.iter().filter(|r| r.phase == "final") {
            println!(
                "  {:<14} {:<10} measured {:8.1} ± {:6.1}  simulated {:8.1}  z = {:+6.1}{}",
                r.test,
                r.quantity,
                r.measured,
                r.sigma,
                r.simulated,
                r.z,
                if r.calibration { "  (calibration)" } else { "" }
            );
        }
        for p in phases.iter().filter(|p| p.phase != "final") {
            println!(
                "  {:<14} {:<10} {:<8} {:>3} series points: mean z = {:+6.1}, RMS z = {:5.1}",
                p.test, p.quantity, p.phase, p.n, p.mean_z, p.rms_z
            );
        }
        for c in &corr {
            println!(
                "  correlation of z with {:<26} r = {:+.2}",
                c.descriptor, c.r
            );
        }
        match &which {
            None => println!(
                "  which effect / how far: {}",
                skipped.as_deref().unwrap_or("not evaluated")
            ),
            Some(w) => {
                println!("  candidates (left-out score = sum z^2 + penalty; lower is better):");
                println!(
                    "    {:<20} {:>8}",
                    "none (base)",
                    format!("{:.1}", w.base.score)
                );
                for c in &w.candidates {
                    println!(
                        "    {:<20} {:>8}  fit {} = {:.4}, f_s = {:.1} Pa",
                        c.name,
                        format!("{:.1}", c.score.score),
                        c.path,
                        c.score.fit.theta,
                        c.score.fit.fs
                    );
                }
                println!("  verdict: {}", w.verdict_text);
                for (t, (b, af)) in w.tests.iter().zip(w.before.iter().zip(&w.after)) {
                    println!("    {t:<14} left-out z before {b:+6.1}  after {af:+6.1}");
                }
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Residuals of the series points against time, one line per test and quantity; None when the
/// data has no series (or the runs no history).
fn series_chart(res: &[Residual], f_s: f64) -> Option<Chart> {
    let mut series: Vec<Series> = Vec::new();
    for r in res.iter().filter(|r| r.t_s.is_some()) {
        // The test alone for a spread (the common case; the legend stays short).
        let label = if r.quantity == "spread_mm" {
            r.test.clone()
        } else {
            format!("{} {}", r.test, r.quantity)
        };
        let k = match series.iter().position(|s| s.label == label) {
            Some(k) => k,
            None => {
                series.push(Series {
                    label,
                    points: vec![],
                    markers: true,
                });
                series.len() - 1
            }
        };
        series[k].points.push((r.t_s.unwrap_or(0.0), r.z));
    }
    (!series.is_empty()).then(|| Chart {
        title: format!("Series residuals of the base model (f_s = {f_s:.1} Pa)"),
        x_label: "time after release [s]".into(),
        y_label: "(simulated - measured) / sigma".into(),
        series,
        ..Default::default()
    })
}

fn which_markdown(w: &super::gap_which::Which) -> String {
    let method = if w.method == "grid" {
        format!(
            "Every candidate fitted with f_s by leave-one-test-out (a test's observations left out together) on a grid of {} DEM runs (f_s {} Pa; the base row with two fills, whose scatter is the model's own noise: {} mm per observation), each observation's runs smoothed by a least-squares surface (the basis of least leave-one-run-out error). Score = Σ of the left-out z² + noise term + ln(n) per extra parameter (n observations); σ_eff = √(σ² + 1.5 σ_noise²), where a candidate's noise is the larger of the model's and its runs' scatter about its surface, and the noise term Σ ln(σ_c²/σ_eff²) is what that vagueness costs.",
            w.dem_runs,
            w.f_s_grid.iter().map(|f| format!("{f:.1}")).collect::<Vec<_>>().join(", "),
            w.model_noise.iter().map(|m| format!("{m:.1}")).collect::<Vec<_>>().join(", ")
        )
    } else {
        format!(
            "Recalibrating method ({} DEM runs): the base model and every candidate at the far end of its grid calibrated on the calibration tests (f_s = {} Pa, in that order), the other tests predicted; each candidate's parameter fitted by leave-one-test-out over the predicted tests (linear between off and its far value). Score = Σ of the left-out z² + ln(n) for the parameter; σ = the measurement's (the model's own noise is not measured by this method).",
            w.dem_runs,
            w.f_s_grid.iter().map(|f| format!("{f:.1}")).collect::<Vec<_>>().join(", ")
        )
    };
    let mut md = format!(
        "\n## Which effect\n\n{method}\n\n| model | left-out Σz² | noise term | penalty | score | fit |\n|---|---|---|---|---|---|\n| base (f_s only) | {:.1} | 0 | 0 | {:.1} | f_s = {:.1} Pa |\n",
        w.base.loo_chi2, w.base.score, w.base.fit.fs
    );
    for c in &w.candidates {
        md.push_str(&format!(
            "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {} = {:.4} {}, f_s = {:.1} Pa |\n",
            c.name,
            c.score.loo_chi2,
            c.score.noise_term,
            c.score.penalty,
            c.score.score,
            c.path,
            c.score.fit.theta,
            c.unit,
            c.score.fit.fs
        ));
    }
    md.push_str(&format!("\n**Verdict:** {}\n\n## How far the gap shrinks (left-out tests)\n\n![before and after](before-after.svg)\n\n| test | measured | σ_eff | left-out z before | after |\n|---|---|---|---|---|\n", w.verdict_text));
    for k in 0..w.tests.len() {
        md.push_str(&format!(
            "| {} | {:.1} | {:.1} | {:+.1} | {:+.1} |\n",
            w.tests[k], w.measured[k], w.sigma_effective[k], w.before[k], w.after[k]
        ));
    }
    md
}

fn before_after_chart(w: &super::gap_which::Which) -> Chart {
    let pts = |z: &[f64]| -> Vec<(f64, f64)> {
        z.iter()
            .enumerate()
            .map(|(k, z)| (k as f64 + 1.0, *z))
            .collect()
    };
    Chart {
        title: format!(
            "Left-out residuals before / after ({})",
            w.verdict.as_deref().unwrap_or("no effect named")
        ),
        x_label: format!("test: {}", w.tests.join(", ")),
        y_label: "(predicted - measured) / sigma_eff".into(),
        series: vec![
            Series {
                label: "before (base)".into(),
                points: pts(&w.before),
                markers: true,
            },
            Series {
                label: "after".into(),
                points: pts(&w.after),
                markers: true,
            },
        ],
        y_from_zero: true,
        ..Default::default()
    }
}

/// Stage 1: f_s such that the σ-weighted mean residual of the calibration tests is zero (the
/// paper's procedure: match the calibration test's spread by f_s), solved against the model's
/// own noise. A bisection chases that noise (near the solution the mortar cone's spread jumps
/// by a σ for 0.05 Pa, and at the screening fidelity by 10σ), so instead: (a) a ladder of f_s
/// values a factor 2 apart (10–640 Pa) finds where the mean residual changes sign; (b) five
/// values across that bracket, each with two fills, give a straight line of the mean residual
/// against ln f_s by least squares, whose zero is the calibrated f_s. Every trial is recorded.
fn calibrate(
    cal: &[&LabTest],
    a: &GapArgs,
    trials: &mut Vec<(f64, u64, f64)>,
) -> anyhow::Result<f64> {
    anyhow::ensure!(!cal.is_empty(), "no test is marked `calibration = true`");
    let mut eval = |fs: &[f64], seeds: &[u64]| -> anyhow::Result<Vec<(f64, u64, f64)>> {
        let mut jobs = Vec::new();
        for &f in fs {
            for &seed in seeds {
                for t in cal {
                    jobs.push(job(t, f, a.h, seed, &a.set, None));
                }
            }
        }
        let runs = run_all(&jobs, a.jobs, &a.runs)?;
        let n = cal.len();
        let mut out = Vec::new();
        for (k, chunk) in runs.chunks(n).enumerate() {
            let (f, seed) = (fs[k / seeds.len()], seeds[k % seeds.len()]);
            let z = mean_z(cal, chunk)?;
            eprintln!(
                "  calibration trial f_s = {f:.3} Pa (fill {seed}): mean residual {z:+.2} sigma"
            );
            out.push((f, seed, z));
        }
        trials.extend(out.iter().copied());
        Ok(out)
    };
    let ladder: Vec<f64> = (0..7).map(|k| 10.0 * 2f64.powi(k)).collect();
    let first = eval(&ladder, &[1])?;
    let cross = first.windows(2).position(|w| w[0].2 > 0.0 && w[1].2 <= 0.0);
    let Some(k) = cross else {
        anyhow::bail!(
            "calibration: the mean residual of the calibration tests does not change sign over f_s = 10..640 Pa ({}); the model cannot match them by f_s alone",
            first.iter().map(|t| format!("{:.0} Pa: {:+.1}", t.0, t.2)).collect::<Vec<_>>().join(", ")
        );
    };
    let (lo, hi) = (first[k].0, first[k + 1].0);
    let fine: Vec<f64> = (0..5)
        .map(|i| (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / 4.0).exp())
        .collect();
    let second = eval(&fine, &[1, 2])?;
    let pts: Vec<(f64, f64)> = second
        .iter()
        .map(|t| (t.0.ln(), t.2))
        .chain([(lo.ln(), first[k].2), (hi.ln(), first[k + 1].2)])
        .collect();
    let rows: Vec<Vec<f64>> = pts.iter().map(|p| vec![1.0, p.0 - lo.ln()]).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let c =
        least_squares(&rows, &y).ok_or_else(|| anyhow::anyhow!("calibration: degenerate fit"))?;
    anyhow::ensure!(
        c[1] < 0.0,
        "calibration: across {lo:.0}..{hi:.0} Pa the mean residual does not fall with f_s (slope {:+.2} sigma per ln Pa): the calibration tests are dominated by the model's noise at this fidelity",
        c[1]
    );
    let f = (lo.ln() - c[0] / c[1]).exp().clamp(lo, hi);
    let scatter = (pts
        .iter()
        .map(|p| (p.1 - c[0] - c[1] * (p.0 - lo.ln())).powi(2))
        .sum::<f64>()
        / (pts.len() - 2) as f64)
        .sqrt();
    eprintln!(
        "gap: calibrated f_s = {f:.3} Pa (line through {} trials in {lo:.0}..{hi:.0} Pa; scatter about it {scatter:.2} sigma)",
        pts.len()
    );
    Ok(f)
}
