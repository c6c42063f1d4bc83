//! The paper's Table 2 reproduced (`scmflow reproduce`), as a library pipeline.
//!
//! 1. The five Table 2 tests and the funnel with the paper's f_s = 10 Pa, h = 0.5.
//! 2. The paper's own validation: f_s calibrated (h = 0.5) on the mortar cone's measured spread
//!    alone, then the four pipe cones predicted with it; and the Fig. 11 validation (f_s on the
//!    cone, η_p on the funnel, `crate::calibrate::validation`).
//! 3. With [`Options::studies`]: the runs that decide the readings of the paper's ambiguities,
//!    a quarter against full comparison, a halved time step, and the f_s × h trends of
//!    Figs. 9–10.
//!
//! Every run goes through the study cache in [`Options::runs`] (resumable);
//! `reproduction.md`, `.json` and the figures are written to [`Options::out`] at the end from
//! whatever has been run ([`report`]).

pub mod report;

use crate::calibrate::validation::{ValidationSpec, TABLE2};
use crate::model::params::ParamError;
use crate::study::{Cached, Job, Override, Progress, Runner, StudyError};
use serde_json::json;
use std::path::PathBuf;

/// What a reproduction runs and where it writes.
#[derive(Clone, Debug)]
pub struct Options {
    /// Where the report (reproduction.md, .json, figures) is written.
    pub out: PathBuf,
    /// Where the runs are cached.
    pub runs: PathBuf,
    /// Also run the studies (readings, quarter vs full, dt, trends).
    pub studies: bool,
    /// Runs at once.
    pub jobs: usize,
    /// Run the calibrations (the cone-only one and, with `validation`, Fig. 11's).
    pub calibration: bool,
    /// Run the Fig. 11 validation (f_s on the cone, η_p on the funnel).
    pub validation: bool,
    /// Rm values of the validation's sensitivity study (empty: the headline at Rm = 1 only).
    pub sensitivity: Vec<f64>,
    /// Accepted funnel-time error of the validation's calibration, relative, in (0, 0.5).
    pub time_tolerance: f64,
    /// Never run: every run must come from the cache.
    pub offline: bool,
    /// Plan instead of run, for a cluster (`crate::study::Runner::plan`).
    pub plan: Option<PathBuf>,
    /// Overrides applied to every run.
    pub extra: Vec<Override>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            out: "docs".into(),
            runs: "studies/reproduction/runs".into(),
            studies: false,
            jobs: crate::study::machine_cores(),
            calibration: true,
            validation: true,
            sensitivity: vec![0.75, 1.25],
            time_tolerance: 0.04,
            offline: false,
            plan: None,
            extra: Vec::new(),
        }
    }
}

impl Options {
    /// Check the values that are not a run's (the error names the option).
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.time_tolerance > 0.0 && self.time_tolerance < 0.5) {
            return Err(ParamError::new(
                "--time-tolerance",
                self.time_tolerance,
                "in (0, 0.5)",
            ));
        }
        for &rm in &self.sensitivity {
            if !(rm.is_finite() && rm > 0.0 && rm <= 10.0) {
                return Err(ParamError::new(
                    "--sensitivity",
                    rm,
                    "in (0, 10] for every Rm",
                ));
            }
        }
        Ok(())
    }
}

/// Why a reproduction stopped.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// An option is out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A run could not be made, read or planned.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The report could not be written.
    #[error("writing the report in {}: {source}", .dir.display())]
    Write {
        /// The report folder.
        dir: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// Γm of a round spread of diameter `d` from the 100 mm cone \[mm\].
fn gamma(d: f64) -> f64 {
    crate::metrics::gamma_m(d, d, 100.0)
}

struct Ctx<'a> {
    runner: Runner<'a>,
    extra: Vec<Override>,
}

impl Ctx<'_> {
    fn job(&self, key: &str, scenario: &str, overrides: &[Override]) -> Job {
        Job::new(key, scenario)
            .with_all(self.extra.iter().cloned())
            .with_all(overrides.iter().cloned())
    }
    fn run(&self, jobs: &[Job]) -> Result<Vec<Cached>, ReproduceError> {
        Ok(self.runner.run(jobs)?)
    }
}

/// A scenario value given by its text in this study's tables (`stiffness=area`).
fn text(assignment: &str) -> Override {
    Override::parse(assignment).expect("a valid assignment")
}

/// Sections 1 and 2 run the paper's model as printed, without the plastic viscosity
/// (`effects.plastic_viscosity = 0`), whatever the built-in default.
fn no_viscosity() -> Override {
    Override::number("effects.plastic_viscosity", 0.0)
}

/// With f_s = 10 Pa the spread breaks up into elements that roll on without end; these runs stop
/// at a fixed simulated time: 5 s for the cone, 8 s for the pipes (lifting a 600 mm pipe takes 4 s).
fn paper_time(test: &str) -> Override {
    Override::number("max_time", if test == "mortar-cone" { 5.0 } else { 8.0 })
}

/// What the cone-only calibration gave.
#[derive(Clone, Debug, PartialEq)]
pub enum ConeCalibration {
    /// The calibrated f_s.
    Solved {
        /// f_s \[Pa\].
        f_s: f64,
        /// Γm of the run at f_s.
        gamma_m: f64,
        /// When a single run's Γm scattered more than the tolerance near the result: its RMS
        /// scatter (`crate::calibrate::Solved::scatter`; f_s is then where the trend through
        /// the trials near it meets the target).
        scatter: Option<f64>,
    },
    /// Why there is no f_s.
    Failed(String),
}

/// Calibrate f_s (h = 0.5) on the mortar cone alone, with the library's calibrator (the paper's
/// procedure without a funnel time: `crate::calibrate::calibrate`, a regula falsi on ln Γm + 1
/// against ln f_s over [5, 320] Pa), to within the Γm of a 1 % spread error, or, where one run's
/// spread scatters more than that, to the trend through the trials near the target. Each trial
/// is one cone run through the cache and is appended to `trials` as (f_s, Γm).
fn calibrate(
    ctx: &Ctx,
    target_d: f64,
    trials: &mut Vec<(f64, f64)>,
) -> Result<ConeCalibration, ReproduceError> {
    use crate::calibrate::{calibrate, CalibrationError, FunnelParameter, Targets};
    let target = gamma(target_d);
    let tol = 2.0 * target_d * 0.01 * target_d / 1.0e4; // Γm of a 1 % spread error
    let mut study_error = None;
    let cone = |f: f64, h: f64| -> Result<(f64, f64), CalibrationError> {
        let job = ctx.job(
            &format!("calibrate-fs-{f:.4}"),
            "mortar-cone",
            &[Override::Fs(f), Override::H(h), no_viscosity()],
        );
        let c = match ctx.run(std::slice::from_ref(&job)) {
            Ok(mut r) => r.remove(0),
            Err(e) => {
                let message = e.to_string();
                study_error = Some(e);
                return Err(CalibrationError::Run(message));
            }
        };
        let o = c
            .outcome
            .as_ref()
            .ok_or_else(|| CalibrationError::Run(c.error.clone().unwrap_or_default()))?;
        let g = o
            .gamma_m
            .ok_or_else(|| CalibrationError::Run(format!("{}: no spread", c.key)))?;
        trials.push((f, g));
        Ok((g, o.wall_time_s))
    };
    let no_funnel = |_: f64, _: f64| -> Result<(f64, f64), CalibrationError> {
        unreachable!("a cone-only calibration runs no funnel")
    };
    let targets = Targets {
        gamma_m: target,
        gamma_tol: tol,
        funnel_time: None,
        time_rel_tol: 0.0,
    };
    let solved = calibrate(
        cone,
        no_funnel,
        &targets,
        // No start value: the search evaluates both ends of the bracket first.
        (f64::NAN, 0.5),
        (5.0, 320.0),
        1,
        FunnelParameter::H,
    );
    if let Some(e) = study_error {
        // A run that could not be made (offline, planned) stops the reproduction.
        return Err(e);
    }
    match solved {
        Ok(c) => {
            if let Some(sd) = c.gamma_scatter {
                ctx.runner.progress.note(&format!(
                    "  the cone's Γm scatters by {sd:.2} (RMS) from run to run near the target, more than the \
                     tolerance {tol:.2}: f_s = {:.2} Pa is where the trend through those trials meets it",
                    c.f_s
                ));
            }
            Ok(ConeCalibration::Solved {
                f_s: c.f_s,
                gamma_m: c.gamma_m,
                scatter: c.gamma_scatter,
            })
        }
        Err(e) => {
            ctx.runner
                .progress
                .note(&format!("  calibration on the cone alone: {e}"));
            Ok(ConeCalibration::Failed(e.to_string()))
        }
    }
}

/// Run the reproduction (every run through `opts.runs`' cache) and write its report to
/// `opts.out`; returns the report (reproduction.json's content).
pub fn reproduce(
    a: &Options,
    progress: &dyn Progress,
) -> Result<serde_json::Value, ReproduceError> {
    let mut runner = Runner::new(&a.runs, a.jobs, progress);
    runner.offline = a.offline;
    runner.plan = a.plan.clone();
    let ctx = Ctx {
        runner,
        extra: a.extra.clone(),
    };
    let mut trials = Vec::new();
    let mut calibrated = None;
    let mut predicted = Vec::new();
    let mut validation = None;
    a.validate()?;
    if a.calibration && a.validation {
        let threads = crate::study::machine_cores();
        let mut trial_runner = Runner::new(&a.runs, 1, progress).with_threads(threads);
        trial_runner.offline = a.offline;
        trial_runner.plan = a.plan.clone();
        let spec = ValidationSpec {
            extra: ctx.extra.clone(),
            time_tolerance: a.time_tolerance,
            sensitivity: a.sensitivity.clone(),
            ..ValidationSpec::default()
        };
        let t0 = std::time::Instant::now();
        match crate::calibrate::validation::run(&trial_runner, &ctx.runner, &spec, &|l| {
            progress.note(l)
        }) {
            Ok(v) => validation = Some((v, t0.elapsed().as_secs_f64())),
            Err(e) => progress.note(&format!("Fig. 11 validation failed: {e}")),
        }
    }
    // The calibrated and the paper-parameter tables run as one batch, so the runner packs
    // both tables' pipes on the cores (longest first) instead of waiting twice for a pipe 2.
    let mut calibrated_jobs: Vec<Job> = Vec::new();
    if a.calibration {
        progress.note("Calibrating f_s on the mortar cone (measured 246 mm, h = 0.5):");
        calibrated = Some(calibrate(&ctx, 246.0, &mut trials)?);
        if let Some(ConeCalibration::Solved { f_s: fs, .. }) = calibrated {
            progress.note(&format!(
                "Pipe cones and funnel predicted with f_s = {fs:.2} Pa, and"
            ));
            calibrated_jobs = TABLE2
                .iter()
                .map(|(t, _, _)| {
                    ctx.job(
                        &format!("calibrated-{t}"),
                        t,
                        &[Override::Fs(fs), Override::H(0.5), no_viscosity()],
                    )
                })
                .collect();
            calibrated_jobs.push(ctx.job(
                "calibrated-mortar-funnel",
                "mortar-funnel",
                &[Override::Fs(fs), Override::H(0.5), no_viscosity()],
            ));
        }
    }

    progress.note("Table 2 with the paper's parameters (f_s = 10 Pa, h = 0.5):");
    let mut paper_jobs: Vec<Job> = TABLE2
        .iter()
        .map(|(t, _, _)| {
            ctx.job(
                &format!("paper-{t}"),
                t,
                &[
                    Override::Fs(10.0),
                    Override::H(0.5),
                    no_viscosity(),
                    paper_time(t),
                ],
            )
        })
        .collect();
    paper_jobs.push(ctx.job(
        "paper-mortar-funnel",
        "mortar-funnel",
        &[Override::Fs(10.0), Override::H(0.5), no_viscosity()],
    ));
    let n_calibrated = calibrated_jobs.len();
    let mut both = ctx.run(&[calibrated_jobs, paper_jobs].concat())?;
    let paper = both.split_off(n_calibrated);
    if n_calibrated > 0 {
        predicted = both;
    }

    let mut studies = serde_json::Map::new();
    if a.studies {
        let fs_c = match calibrated {
            Some(ConeCalibration::Solved { f_s, .. }) => f_s,
            _ => 10.0,
        };
        let mut jobs = Vec::new();
        for reading in ["parallel", "inside_cap"] {
            for f in [10.0, 40.0, 80.0, 160.0] {
                jobs.push(ctx.job(
                    &format!("reading-{reading}-fs-{f}"),
                    "mortar-cone",
                    &[
                        text(&format!("shear_dashpot={reading}")),
                        Override::Fs(f),
                        no_viscosity(),
                    ],
                ));
            }
        }
        // One-option variations of the mortar cone at the calibrated f_s.
        for (key, option) in [
            ("reading-tensile-dashpot", "tensile_dashpot=true"),
            ("reading-stiffness-area", "stiffness=area"),
            ("reading-stiffness-bar", "stiffness=bar"),
            ("symmetry-full", "symmetry=full"),
            ("symmetry-quarter", "symmetry=quarter"),
            ("dt-half", "dt_safety=0.05"),
        ] {
            jobs.push(ctx.job(
                key,
                "mortar-cone",
                &[text(option), Override::Fs(fs_c), no_viscosity()],
            ));
        }
        let trend_fs = [fs_c / 2.0, fs_c, fs_c * 2.0];
        let trend_h = [0.2, 0.5, 0.8];
        for f in trend_fs {
            for h in trend_h {
                jobs.push(ctx.job(
                    &format!("trend-cone-fs-{f:.3}-h-{h}"),
                    "mortar-cone",
                    &[Override::Fs(f), Override::H(h), no_viscosity()],
                ));
                jobs.push(ctx.job(
                    &format!("trend-funnel-fs-{f:.3}-h-{h}"),
                    "mortar-funnel",
                    &[Override::Fs(f), Override::H(h), no_viscosity()],
                ));
            }
        }
        let res = ctx.run(&jobs)?;
        // Under the job's key: a result the cache found under another job's key (the same
        // configuration, e.g. the quarter model at the calibrated f_s is that calibration's
        // last trial) still answers for this job.
        for (job, c) in jobs.iter().zip(res) {
            studies.insert(
                job.key.clone(),
                serde_json::to_value(&c.outcome).unwrap_or_default(),
            );
            if let Some(e) = &c.error {
                studies.insert(format!("{}-error", job.key), json!(e));
            }
        }
    }

    report::write(
        &a.out,
        &a.runs,
        &paper,
        calibrated,
        &trials,
        &predicted,
        &studies,
        validation.as_ref(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The options are checked before any run, naming the option and its value.
    #[test]
    fn bad_options_are_refused_naming_them() {
        assert!(Options::default().validate().is_ok());
        let o = Options {
            time_tolerance: 0.7,
            ..Options::default()
        };
        let e = o.validate().unwrap_err().to_string();
        assert!(e.contains("--time-tolerance") && e.contains("0.7"), "{e}");
        let o = Options {
            sensitivity: vec![1.25, f64::NAN],
            ..Options::default()
        };
        let e = o.validate().unwrap_err().to_string();
        assert!(e.contains("--sensitivity"), "{e}");
        // A refused reproduction runs nothing: its error comes first.
        let dir = std::env::temp_dir().join(format!("scmflow-repro-{}", std::process::id()));
        let o = Options {
            runs: dir.join("runs"),
            out: dir.join("out"),
            time_tolerance: 0.0,
            ..Options::default()
        };
        let r = reproduce(&o, &crate::study::Quiet);
        assert!(matches!(r, Err(ReproduceError::Param(_))), "{r:?}");
        assert!(!dir.exists());
    }
}
