//! The whole diagnosis of one lab file, stage by stage: calibrate (or take f_s), where, which
//! and how far. [`diagnose`] is what `scmflow gap DATA` calls; [`super::report`] writes it.

use super::calibrate::{calibrate, Trial};
use super::lab::{LabData, LabTest};
use super::residuals::{by_phase, correlations, residuals, Correlation, PhaseSummary, Residual};
use super::which::{default_candidates, job, which, which_recalibrated, GridDesign, Which};
use super::GapError;
use crate::gap::catalogue::Candidate;
use crate::study::{Override, Runner};
use std::path::PathBuf;

/// Fidelity of the runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fidelity {
    /// The scenarios as they are.
    Full,
    /// 10 mm elements: about 16× cheaper; calibrate and diagnose at it, confirm at full.
    Screening,
}

impl Fidelity {
    /// Its name in the report.
    pub fn name(self) -> &'static str {
        match self {
            Fidelity::Full => "full",
            Fidelity::Screening => "screening",
        }
    }
}

/// How the which stage fits the candidates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Every candidate fitted with f_s on a grid of runs of every test, by
    /// leave-one-test-out; model noise from two fills ([`which`]).
    Grid,
    /// f_s calibrated on the calibration tests for each candidate, the others predicted; far
    /// fewer runs of the expensive tests ([`which_recalibrated`]).
    Recalibrate,
}

/// Which candidates the which stage tries.
#[derive(Clone, Debug)]
pub enum Candidates {
    /// The physical effects of the library (thixotropy only when some test rests).
    Default,
    /// Skip the stage.
    None,
    /// These.
    List(Vec<&'static Candidate>),
}

impl Candidates {
    /// From names (`none` alone skips the stage; no names = the default); an unknown name is
    /// refused with the library's names.
    pub fn from_names(names: &[String]) -> Result<Candidates, GapError> {
        if names.is_empty() {
            return Ok(Candidates::Default);
        }
        if names == ["none"] {
            return Ok(Candidates::None);
        }
        names
            .iter()
            .map(|n| {
                crate::gap::catalogue::candidate(n).ok_or_else(|| GapError::UnknownCandidate {
                    name: n.clone(),
                    known: crate::gap::catalogue::CANDIDATES
                        .iter()
                        .map(|c| c.name)
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            })
            .collect::<Result<_, _>>()
            .map(Candidates::List)
    }
}

/// What a diagnosis is asked to do.
#[derive(Clone, Debug)]
pub struct Options {
    /// Use this f_s \[Pa\] instead of calibrating.
    pub f_s: Option<f64>,
    /// Damping coefficient h of the base model \[-\].
    pub h: f64,
    /// Applied to every test after its own overrides (e.g. a fidelity setting).
    pub extra: Vec<Override>,
    /// The which stage's candidates.
    pub candidates: Candidates,
    /// Fidelity.
    pub fidelity: Fidelity,
    /// The which stage's method.
    pub method: Method,
    /// The grid method's runs (f_s values and strengths per candidate).
    pub design: GridDesign,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            f_s: None,
            h: 0.5,
            extra: vec![],
            candidates: Candidates::Default,
            fidelity: Fidelity::Full,
            method: Method::Grid,
            design: GridDesign::default(),
        }
    }
}

impl Options {
    /// The overrides every run gets: the fidelity's, then `extra`.
    pub fn overrides(&self) -> Vec<Override> {
        let mut v = Vec::new();
        if self.fidelity == Fidelity::Screening {
            v.push(Override::number("material.radius", 0.005));
        }
        v.extend(self.extra.iter().cloned());
        v
    }
}

/// A finished diagnosis.
#[derive(Debug)]
pub struct Diagnosis {
    /// The lab file.
    pub data: PathBuf,
    /// Its name.
    pub lab_name: String,
    /// The calibration tests' ids.
    pub calibration_tests: Vec<String>,
    /// The base model's f_s \[Pa\] (calibrated or given).
    pub f_s: f64,
    /// Its h.
    pub h: f64,
    /// The calibration's trials (empty when f_s was given).
    pub calibration_trials: Vec<Trial>,
    /// Stage 2: every residual of the base model (end values, then series points).
    pub residuals: Vec<Residual>,
    /// The residuals by test, quantity and flow phase.
    pub phases: Vec<PhaseSummary>,
    /// Correlations of the spread residuals with the tests' descriptors.
    pub correlations: Vec<Correlation>,
    /// RMS z of the withheld tests' residuals.
    pub rms_z_withheld: f64,
    /// Fidelity used.
    pub fidelity: Fidelity,
    /// The overrides every run got, as text (for the report).
    pub sets: Vec<String>,
    /// Stages 3 and 4, unless skipped.
    pub which: Option<Which>,
    /// Why stages 3 and 4 were skipped.
    pub skipped: Option<String>,
}

/// Diagnose `lab`: every DEM run through `runner` (cached, resumable).
pub fn diagnose(lab: &LabData, o: &Options, runner: &Runner) -> Result<Diagnosis, GapError> {
    if o.method == Method::Grid {
        // Before any run: a bad window would otherwise surface after the calibration.
        o.design.check()?;
    }
    let extra = o.overrides();
    let cal: Vec<&LabTest> = lab.tests.iter().filter(|t| t.calibration).collect();
    let all: Vec<&LabTest> = lab.tests.iter().collect();
    runner.progress.note(&format!(
        "gap: {} tests ({} for calibration) from {}",
        all.len(),
        cal.len(),
        lab.origin.display()
    ));
    let mut trials = Vec::new();
    let f_s = match o.f_s {
        Some(f) => f,
        None => calibrate(&cal, o.h, &extra, runner, &mut trials)?,
    };
    runner
        .progress
        .note(&format!("gap: base model f_s = {f_s:.4} Pa, h = {}", o.h));
    let jobs: Vec<_> = all
        .iter()
        .map(|t| job(t, f_s, o.h, 1, &extra, None))
        .collect();
    let runs = runner.run(&jobs)?;
    let mut res: Vec<Residual> = Vec::new();
    let mut durations = Vec::new();
    for (t, c) in all.iter().zip(&runs) {
        let out = c.outcome().map_err(|_| {
            GapError::Data(format!(
                "test `{}` failed: {}",
                t.id,
                c.error.as_deref().unwrap_or("no result")
            ))
        })?;
        durations.push(out.sim_time_s);
        res.extend(residuals(t, out));
    }
    let corr = correlations(&all, &res, &durations);
    let phases = by_phase(&res);
    let cands: Vec<&'static Candidate> = match &o.candidates {
        Candidates::Default => default_candidates(&all),
        Candidates::None => vec![],
        Candidates::List(v) => v.clone(),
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
        Some(match o.method {
            Method::Grid => which(&all, &cands, f_s, o.h, o.design, &extra, runner)?,
            Method::Recalibrate => which_recalibrated(&all, &cands, f_s, o.h, &extra, runner)?,
        })
    };
    let withheld: Vec<&Residual> = res.iter().filter(|r| !r.calibration).collect();
    let rms_z_withheld =
        (withheld.iter().map(|r| r.z * r.z).sum::<f64>() / withheld.len().max(1) as f64).sqrt();
    Ok(Diagnosis {
        data: lab.origin.clone(),
        lab_name: lab.name.clone(),
        calibration_tests: cal.iter().map(|t| t.id.clone()).collect(),
        f_s,
        h: o.h,
        calibration_trials: trials,
        residuals: res,
        phases,
        correlations: corr,
        rms_z_withheld,
        fidelity: o.fidelity,
        sets: extra.iter().map(|x| x.to_string()).collect(),
        which,
        skipped,
    })
}
