//! `scmflow gap DATA [--f-s X] [--h H] [--runs DIR] [--jobs N] [--out DIR] [--json]`
//!
//! The sim-to-real gap diagnosis. Stages built so far: (1) calibrate the base model's f_s on
//! the calibration tests (the paper's procedure, generalised: the σ-weighted mean residual of
//! the calibration tests is brought to zero), (2) *where*: residuals per test and metric in σ
//! and their correlation with the tests' descriptors. The candidate stage (which effect, how far
//! the gap shrinks) is not built yet; the report says so. Runs are cached in `--runs`
//! (resumable; a configuration already run under another name is reused).

use super::batch::{run_all, Cached, Job};
use clap::Args;
use scmflow::calibrate::{solve_monotone, CalibrationError, Solve};
use scmflow::gap::lab::{LabData, LabTest};
use scmflow::gap::residuals::{correlations, residuals, Residual};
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
    /// `gap benchmark`: number of synthetic cases.
    #[arg(long, default_value_t = 20)]
    pub cases: usize,
    /// `gap benchmark`: seed of the synthetic cases.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// `gap benchmark`: the small version (coarse elements, two candidates; minutes).
    #[arg(long)]
    pub quick: bool,
}

fn job(t: &LabTest, f_s: f64, h: f64, extra: &[String]) -> Job {
    let mut sets: Vec<String> = extra.to_vec();
    sets.push(format!("f_s={f_s}"));
    sets.push(format!("h={h}"));
    Job {
        key: format!("gap-{}-fs-{f_s:.6}-h-{h}", t.id),
        scenario: t.source.clone(),
        sets: t.sets.iter().cloned().chain(sets).collect(),
    }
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
        for r in residuals(t, &outcome(c, &t.id)?) {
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
        let b = super::gap_bench::benchmark(a.cases, a.seed, a.quick, a.jobs, &dir)?;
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
        None => {
            let solved = solve_monotone(
                |f| {
                    let jobs: Vec<Job> = cal.iter().map(|t| job(t, f, a.h, &a.set)).collect();
                    let runs = run_all(&jobs, a.jobs, &a.runs)
                        .map_err(|e| CalibrationError::Run(e.to_string()))?;
                    let z =
                        mean_z(&cal, &runs).map_err(|e| CalibrationError::Run(e.to_string()))?;
                    eprintln!("  calibration trial f_s = {f:.4} Pa: mean residual {z:+.3} sigma");
                    trials.push((f, z));
                    Ok(z)
                },
                &Solve {
                    target: 0.0,
                    bracket: (2.0, 2000.0),
                    // The model's own noise: the cone's spread scatters by ±7 mm over seeds
                    // (0.57 sigma at sigma = 5 %) and jumps by a sigma for f_s changes of
                    // 0.05 Pa, so a tighter tolerance chases noise.
                    tol: 0.5,
                    start: Some(50.0),
                    max_evaluations: 14,
                    names: ("mean residual of the calibration tests [sigma]", "f_s"),
                    log_offset: None,
                },
            )?;
            solved.x
        }
    };
    eprintln!("gap: base model f_s = {f_s:.4} Pa, h = {}", a.h);
    let jobs: Vec<Job> = all.iter().map(|t| job(t, f_s, a.h, &a.set)).collect();
    let runs = run_all(&jobs, a.jobs, &a.runs)?;
    let mut res: Vec<Residual> = Vec::new();
    let mut durations = Vec::new();
    for (t, c) in all.iter().zip(&runs) {
        let o = outcome(c, &t.id)?;
        durations.push(o["sim_time_s"].as_f64().unwrap_or(0.0));
        res.extend(residuals(t, &o));
    }
    let corr = correlations(&all, &res, &durations);
    let withheld: Vec<&Residual> = res.iter().filter(|r| !r.calibration).collect();
    let rms =
        |v: &[&Residual]| (v.iter().map(|r| r.z * r.z).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let report = serde_json::json!({
        "data": a.data, "f_s_pa": f_s, "h": a.h, "calibration_trials": trials,
        "where": {"residuals": res, "correlations": corr, "rms_z_withheld": rms(&withheld)},
        "candidates": null,
        "verdict": "not evaluated: the candidate stage of the diagnosis is not built yet",
        "before": res.iter().filter(|r| !r.calibration).map(|r| serde_json::json!({"test": r.test, "z": r.z})).collect::<Vec<_>>(),
        "after": null,
    });
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)?;
        std::fs::write(
            dir.join("report.json"),
            serde_json::to_string_pretty(&report)?,
        )?;
        let chart = Chart {
            title: format!("Residuals of the base model (f_s = {f_s:.1} Pa)"),
            x_label: "test (in file order)".into(),
            y_label: "(simulated - measured) / sigma".into(),
            series: vec![
                Series {
                    label: "calibration".into(),
                    points: res
                        .iter()
                        .enumerate()
                        .filter(|(_, r)| r.calibration)
                        .map(|(k, r)| (k as f64 + 1.0, r.z))
                        .collect(),
                    markers: true,
                },
                Series {
                    label: "withheld".into(),
                    points: res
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
        let mut md = format!(
            "# Gap report: {}\n\nBase model f_s = {f_s:.4} Pa, h = {} (calibrated on {}).\n\n![residuals](residuals.svg)\n\n| test | quantity | measured | sigma | simulated | z | relative |\n|---|---|---|---|---|---|---|\n",
            lab.name,
            a.h,
            cal.iter().map(|t| t.id.as_str()).collect::<Vec<_>>().join(", ")
        );
        for r in &res {
            md.push_str(&format!(
                "| {}{} | {} | {:.1} | {:.1} | {:.1} | {:+.1} | {:+.1} % |\n",
                r.test,
                if r.calibration { " (cal.)" } else { "" },
                r.quantity,
                r.measured,
                r.sigma,
                r.simulated,
                r.z,
                100.0 * r.relative
            ));
        }
        md.push_str("\nCorrelation of the spread residuals (z) with the tests' descriptors:\n\n| descriptor | Pearson r |\n|---|---|\n");
        for c in &corr {
            md.push_str(&format!("| {} | {:+.2} |\n", c.descriptor, c.r));
        }
        md.push_str(&format!("\nRMS residual of the withheld tests: {:.1} sigma.\n\nWhich effect explains the gap, and how far it shrinks: not evaluated — the candidate stage is not built yet.\n", rms(&withheld)));
        std::fs::write(dir.join("report.md"), md)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("base model: f_s = {f_s:.4} Pa, h = {}", a.h);
        for r in &res {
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
        for c in &corr {
            println!(
                "  correlation of z with {:<26} r = {:+.2}",
                c.descriptor, c.r
            );
        }
        println!("  which effect / how far: not evaluated (the candidate stage is not built yet)");
    }
    Ok(ExitCode::SUCCESS)
}
