//! `scmflow gap DATA [--f-s X] [--h H] [--runs DIR] [--jobs N] [--out DIR] [--json]` and
//! `scmflow gap benchmark [--cases N] [--seed S] [--quick]`: parse, call `scmflow::gap`, print.
//!
//! The diagnosis (calibration, where, which, how far) and its benchmark live in the library
//! (`scmflow::gap::diagnose`, `scmflow::gap::benchmark`); runs are cached in `--runs`
//! (resumable; a configuration already run under another name is reused).

use super::progress::Log;
use clap::Args;
use scmflow::gap::lab::LabData;
use scmflow::gap::pipeline::{Candidates, Diagnosis, Fidelity, Method, Options};
use scmflow::gap::which::GridDesign;
use scmflow::study::{Override, Runner};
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
    /// Runs at once (default: the machine's cores); each run has one thread, and the last
    /// run of a batch also takes the cores the others left idle.
    #[arg(long, default_value_t = scmflow::study::machine_cores())]
    pub jobs: usize,
    /// Write report.md, report.json and the charts here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the JSON report.
    #[arg(long)]
    pub json: bool,
    /// Plan instead of run, for a cluster: each batch of runs not in the cache is written to
    /// DIR (manifest.tsv, study.slurm, jobs/) and the command stops with exit code 3; run it
    /// again once the array has run (docs/performance.md, "Studies on a cluster").
    #[arg(long, value_name = "DIR")]
    pub plan: Option<PathBuf>,
    /// Never run: every run must come from the cache (a re-analysis; a missing run is an
    /// error naming it).
    #[arg(long)]
    pub offline: bool,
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
    /// Grid method: how many f_s values of the lattice 100 Pa x 1.6^k the candidates are run
    /// at around the calibrated f_s (odd, 3-9). Three lets a candidate's fit move f_s by a
    /// factor 1.6 either way, five by 2.6 at 5/3 of the runs (docs/gap.md compares the
    /// designs' verdicts on the benchmark).
    #[arg(long = "f-s-levels", value_name = "N", default_value_t = scmflow::gap::which::F_S_LEVELS)]
    pub f_s_levels: usize,
    /// Grid method: strengths of each candidate besides "off": 1 (the far end of its catalogue
    /// grid; the response linear in the parameter) or 2 (the whole grid, twice the candidates'
    /// runs).
    #[arg(long, value_name = "N", default_value_t = scmflow::gap::which::STRENGTHS)]
    pub strengths: usize,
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

impl GapArgs {
    /// The grid method's design from `--f-s-levels` and `--strengths`.
    fn design(&self) -> GridDesign {
        GridDesign {
            f_s_levels: self.f_s_levels,
            strengths: self.strengths,
        }
    }
}

pub fn run(a: GapArgs) -> anyhow::Result<ExitCode> {
    if a.data.as_os_str() == "benchmark" {
        return benchmark(&a);
    }
    let fidelity = match a.fidelity.as_str() {
        "full" => Fidelity::Full,
        "screening" => Fidelity::Screening,
        other => anyhow::bail!("--fidelity must be `full` or `screening`, got `{other}`"),
    };
    let method = match a.which.as_str() {
        "grid" => Method::Grid,
        "recalibrate" => Method::Recalibrate,
        other => anyhow::bail!("--which must be `grid` or `recalibrate`, got `{other}`"),
    };
    let options = Options {
        f_s: a.f_s,
        h: a.h,
        extra: Override::parse_all(&a.set)?,
        candidates: Candidates::from_names(&a.candidates)?,
        fidelity,
        method,
        design: a.design(),
    };
    let lab = LabData::load(&a.data)?;
    let mut runner = Runner::new(&a.runs, a.jobs, &Log);
    runner.offline = a.offline;
    runner.plan = a.plan.clone();
    let d = scmflow::gap::diagnose(&lab, &options, &runner)?;
    if let Some(dir) = &a.out {
        scmflow::gap::report::write(&d, dir)?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&scmflow::gap::report::json(&d))?
        );
    } else {
        print_summary(&d);
    }
    Ok(ExitCode::SUCCESS)
}

fn benchmark(a: &GapArgs) -> anyhow::Result<ExitCode> {
    let dir = if a.runs == std::path::Path::new("gap-runs") {
        PathBuf::from("gap-bench-runs")
    } else {
        a.runs.clone()
    };
    // The synthetic lab files go with the report (or with the runs without --out).
    let cases_dir = a.out.as_ref().unwrap_or(&dir).join("cases");
    let mut runner = Runner::new(&dir, a.jobs, &Log);
    runner.offline = a.offline;
    runner.plan = a.plan.clone();
    let b = scmflow::gap::benchmark::benchmark(
        a.cases,
        a.seed,
        a.quick,
        a.design(),
        &runner,
        &cases_dir,
    )?;
    let text = serde_json::to_string_pretty(&b)?;
    if let Some(out) = &a.out {
        std::fs::create_dir_all(out)?;
        std::fs::write(out.join("benchmark.json"), &text)?;
    }
    if a.json {
        println!("{text}");
    } else {
        println!(
            "gap benchmark: {} counted cases, correct verdicts {:.0} %, effects named in none-cases: {}, median shrink of the left-out residuals where the effect was named rightly {:.0} % ({} DEM runs)",
            b.counted,
            100.0 * b.correct_rate,
            b.none_named_in_none_cases,
            100.0 * b.median_shrink_when_right,
            b.dem_runs
        );
        println!(
            "confusion (rows hidden, columns verdict {}):",
            serde_json::to_string(&b.verdict_labels)?
        );
        for (l, row) in b.labels.iter().zip(&b.confusion) {
            println!("  {l:<20} {}", serde_json::to_string(row)?);
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn print_summary(d: &Diagnosis) {
    println!("base model: f_s = {:.4} Pa, h = {}", d.f_s, d.h);
    for r in d.residuals.iter().filter(|r| r.phase == "final") {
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
    for p in d.phases.iter().filter(|p| p.phase != "final") {
        println!(
            "  {:<14} {:<10} {:<8} {:>3} series points: mean z = {:+6.1}, RMS z = {:5.1}",
            p.test, p.quantity, p.phase, p.n, p.mean_z, p.rms_z
        );
    }
    for c in &d.correlations {
        println!(
            "  correlation of z with {:<26} r = {:+.2}",
            c.descriptor, c.r
        );
    }
    match &d.which {
        None => println!(
            "  which effect / how far: {}",
            d.skipped.as_deref().unwrap_or("not evaluated")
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
