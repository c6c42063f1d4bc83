//! `scmflow reproduce [--json] [--out DIR] [--studies] [--jobs N]`: the paper's Table 2
//! (`scmflow::reproduce`).

use super::progress::Log;
use clap::Args;
use scmflow::reproduce::Options;
use scmflow::study::Override;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Where the report (reproduction.md, .json, figures) is written.
    #[arg(long, value_name = "DIR", default_value = "docs")]
    pub out: PathBuf,
    /// Where the runs are cached (resumable; a study's runs stay out of docs/).
    #[arg(long, value_name = "DIR", default_value = "studies/reproduction/runs")]
    pub runs: PathBuf,
    /// Also run the studies (readings, quarter vs full, dt, trends).
    #[arg(long)]
    pub studies: bool,
    /// Runs at once (default: the machine's cores); each run has one thread, and the last
    /// run of a batch also takes the cores the others left idle.
    #[arg(long, default_value_t = scmflow::study::machine_cores())]
    pub jobs: usize,
    /// Skip the calibrations (the Fig. 11 validation and the cone-only one).
    #[arg(long)]
    pub no_calibration: bool,
    /// Skip the Fig. 11 validation (f_s on the cone, η_p on the funnel at Rm = 1, 0.75, 1.25).
    #[arg(long)]
    pub no_validation: bool,
    /// Rm values of the validation's sensitivity study (each a calibration and four pipes).
    #[arg(long, value_delimiter = ',', default_value = "0.75,1.25")]
    pub sensitivity: Vec<f64>,
    /// Skip the sensitivity study (the headline at Rm = 1 only).
    #[arg(long)]
    pub no_sensitivity: bool,
    /// Accepted funnel-time error of the validation's calibration, relative (a single funnel
    /// run scatters by ≈ 3–5 % between fills).
    #[arg(long, default_value_t = 0.04)]
    pub time_tolerance: f64,
    /// Never run: every run must come from the cache (regenerate the report only).
    #[arg(long)]
    pub offline: bool,
    /// Plan instead of run, for a cluster: each batch of runs not in the cache is written to
    /// DIR (manifest.tsv, study.slurm, jobs/) and the command stops with exit code 3; run it
    /// again once the array has run (docs/performance.md, "Studies on a cluster").
    #[arg(long, value_name = "DIR")]
    pub plan: Option<PathBuf>,
    /// Extra `--set` applied to every run (e.g. lift_speed=0.3).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

pub fn reproduce(a: ReproduceArgs) -> anyhow::Result<ExitCode> {
    let opts = Options {
        out: a.out.clone(),
        runs: a.runs,
        studies: a.studies,
        jobs: a.jobs,
        calibration: !a.no_calibration,
        validation: !a.no_validation,
        sensitivity: if a.no_sensitivity {
            Vec::new()
        } else {
            a.sensitivity
        },
        time_tolerance: a.time_tolerance,
        offline: a.offline,
        plan: a.plan,
        extra: Override::parse_all(&a.set)?,
    };
    let report = scmflow::reproduce::reproduce(&opts, &Log)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("wrote {}", a.out.join("reproduction.md").display());
    }
    Ok(ExitCode::SUCCESS)
}
