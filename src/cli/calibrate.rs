//! `scmflow calibrate --spread-mm D [--spread2-mm D2] [--funnel-time-s T] ...`: the paper's
//! parameter selection (Fig. 11) on the DEM.

use super::progress::Log;
use clap::Args;
use scmflow::calibrate::dem::DemCalibration;
use scmflow::calibrate::{gamma_of, FunnelParameter, Targets};
use scmflow::study::{Override, Runner};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Measured mortar-flow spread d1 [mm].
    #[arg(long, value_name = "MM")]
    pub spread_mm: f64,
    /// Measured perpendicular spread d2 [mm] (default: equal to d1).
    #[arg(long, value_name = "MM")]
    pub spread2_mm: Option<f64>,
    /// Measured funnel time [s]; with it h is calibrated too (else h stays at --h).
    #[arg(long, value_name = "S")]
    pub funnel_time_s: Option<f64>,
    /// Accepted spread error, relative [-] (default 1 %).
    #[arg(long, default_value_t = 0.01)]
    pub tolerance: f64,
    /// Accepted funnel-time error, relative [-].
    #[arg(long, default_value_t = 0.03)]
    pub time_tolerance: f64,
    /// Starting f_s [Pa].
    #[arg(long, default_value_t = 50.0)]
    pub start_fs: f64,
    /// Starting (and, without a funnel time, fixed) h; with `--funnel-param h`, where the
    /// funnel's search starts.
    #[arg(long, default_value_t = 0.5)]
    pub h: f64,
    /// The parameter the funnel time calibrates: `h` (the paper's reading) or
    /// `plastic-viscosity` (η_p of the viscous term, Pa s).
    #[arg(long, value_enum, default_value = "plastic-viscosity")]
    pub funnel_param: FunnelParam,
    /// Where the funnel's search starts (default: --h, or 10 Pa s for the viscosity).
    #[arg(long)]
    pub start_second: Option<f64>,
    /// Cone scenario (built-in or file).
    #[arg(long, default_value = "mortar-cone")]
    pub cone: String,
    /// Funnel scenario (built-in or file).
    #[arg(long, default_value = "mortar-funnel")]
    pub funnel: String,
    /// Extra `--set` for every trial.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print JSON (`f_s_pa`, `h`, `gamma_m`, `r_m`, `trials`).
    #[arg(long)]
    pub json: bool,
    /// Trial runs are cached here (a repeated calibration reuses them) and the result written.
    #[arg(long, value_name = "DIR", default_value = "calibration")]
    pub out: PathBuf,
    /// Threads per trial run (0 = all cores; with --ensemble, runs go in parallel instead).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Realisations per trial (seeds 1..N): the trial's response is their mean. The DEM is
    /// chaotic (a single cone run scatters by ≈ 4 % in spread), so N > 1 makes the response
    /// smooth enough for the tolerance.
    #[arg(long, default_value_t = 1)]
    pub ensemble: usize,
    /// Plan instead of run, for a cluster: each batch of runs not in the cache is written to
    /// DIR (manifest.tsv, study.slurm, jobs/) and the command stops with exit code 3; run it
    /// again once the array has run (docs/performance.md, "Studies on a cluster").
    #[arg(long, value_name = "DIR")]
    pub plan: Option<PathBuf>,
}

/// `--funnel-param` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum FunnelParam {
    /// The damping coefficient h.
    H,
    /// The plastic viscosity η_p [Pa s].
    PlasticViscosity,
}

impl From<FunnelParam> for FunnelParameter {
    fn from(p: FunnelParam) -> Self {
        match p {
            FunnelParam::H => FunnelParameter::H,
            FunnelParam::PlasticViscosity => FunnelParameter::PlasticViscosity,
        }
    }
}

pub fn run(a: CalibrateArgs) -> anyhow::Result<ExitCode> {
    let d2 = a.spread2_mm.unwrap_or(a.spread_mm);
    anyhow::ensure!(
        a.spread_mm.is_finite() && a.spread_mm > 100.0,
        "--spread-mm must exceed the cone's 100 mm base, got {}",
        a.spread_mm
    );
    anyhow::ensure!(
        d2.is_finite() && d2 > 0.0,
        "--spread2-mm must be positive, got {d2}"
    );
    anyhow::ensure!(
        a.tolerance > 0.0 && a.tolerance < 0.5,
        "--tolerance must be in (0, 0.5), got {}",
        a.tolerance
    );
    if let Some(t) = a.funnel_time_s {
        anyhow::ensure!(
            t.is_finite() && t > 0.0,
            "--funnel-time-s must be positive, got {t}"
        );
    }
    scmflow::model::params::check_h("--h", a.h)?;
    let threads = if a.threads == 0 {
        scmflow::study::machine_cores()
    } else {
        a.threads
    };
    let dir = a.out.join("runs");
    let target_g = gamma_of(a.spread_mm, d2, 100.0);
    // Γm of a spread that is off by the tolerance.
    let gamma_tol = gamma_of(
        a.spread_mm * (1.0 + a.tolerance),
        d2 * (1.0 + a.tolerance),
        100.0,
    ) - target_g;
    let targets = Targets {
        gamma_m: target_g,
        gamma_tol,
        funnel_time: a.funnel_time_s,
        time_rel_tol: a.time_tolerance,
    };
    eprintln!(
        "calibrating: target Γm = {target_g:.3} (± {gamma_tol:.3}){}",
        a.funnel_time_s
            .map(|t| format!(", funnel time {t} s (± {:.0} %)", 100.0 * a.time_tolerance))
            .unwrap_or_default()
    );
    anyhow::ensure!(
        a.ensemble >= 1,
        "--ensemble must be >= 1, got {}",
        a.ensemble
    );
    let extra = Override::parse_all(&a.set)?;
    let (workers, per_run) = if a.ensemble > 1 {
        (threads, 1)
    } else {
        (1, threads)
    };
    let mut runner = Runner::new(&dir, workers, &Log).with_threads(per_run);
    runner.plan = a.plan.clone();
    let spec = DemCalibration {
        cone: a.cone.clone(),
        funnel: a.funnel.clone(),
        extra,
        targets,
        start_fs: a.start_fs,
        start_second: a.start_second.unwrap_or(match a.funnel_param {
            FunnelParam::H => a.h,
            FunnelParam::PlasticViscosity => 10.0,
        }),
        second: a.funnel_param.into(),
        ensemble: a.ensemble,
        fs_range: (1.0, 2000.0),
        max_rounds: 5,
    };
    let start = std::time::Instant::now();
    let result = scmflow::calibrate::dem::run(&runner, &spec, &|line| eprintln!("{line}"));
    let out = match result {
        Ok(c) => c,
        Err(e) => anyhow::bail!("calibration failed: {e}"),
    };
    let json = serde_json::json!({
        "f_s_pa": out.f_s,
        "second": out.second_name,
        out.second_name: out.second,
        "gamma_m": out.gamma_m,
        "funnel_time_s": out.funnel_time,
        "r_m": out.funnel_time.map(|t| 10.0 / t),
        "trials": out.trials,
        "rounds": out.rounds,
        "gamma_m_scatter": out.gamma_scatter,
        "funnel_time_scatter_s": out.funnel_scatter,
        "target_gamma_m": target_g,
        "ensemble": a.ensemble,
        "wall_time_s": start.elapsed().as_secs_f64(),
    });
    std::fs::create_dir_all(&a.out)?;
    std::fs::write(
        a.out.join("calibration.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!(
            "f_s = {:.3} Pa, {} = {:.3}: Γm = {:.3} (target {target_g:.3}){} after {} trials in {} round(s), {:.0} s",
            out.f_s,
            out.second_name,
            out.second,
            out.gamma_m,
            out.funnel_time.map(|t| format!(", t = {t:.2} s, Rm = {:.3}", 10.0 / t)).unwrap_or_default(),
            out.trials.len(),
            out.rounds,
            start.elapsed().as_secs_f64()
        );
        if let Some(sd) = out.gamma_scatter {
            println!(
                "  Γm scattered by {sd:.3} (RMS) from run to run near the target, more than the tolerance: \
                 f_s is where the trend through those trials meets it (raise --ensemble to average seeds)"
            );
        }
        if let Some(sd) = out.funnel_scatter {
            println!(
                "  the funnel time scattered by {sd:.3} s (RMS) near the target, more than the tolerance: \
                 {} is where the trend through those trials meets it",
                out.second_name
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
