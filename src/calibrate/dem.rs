//! The Fig. 11 procedure on the DEM: [`super::calibrate`] with trial runs made by a study
//! [`Runner`] (cached, resumable, `ensemble` seeds per trial), so `scmflow calibrate`,
//! `scmflow reproduce` and any other program run the same calibration.

use super::{calibrate, gamma_of, Calibrated, CalibrationError, FunnelParameter, Targets};
use crate::math::Real;
use crate::sim::RunOutcome;
use crate::study::{Job, Override, Runner};

/// What to calibrate, on which scenarios, from where.
#[derive(Clone, Debug)]
pub struct DemCalibration {
    /// Cone scenario (built-in name or file).
    pub cone: String,
    /// Funnel scenario (built-in name or file).
    pub funnel: String,
    /// Overrides for every trial (`--set`).
    pub extra: Vec<Override>,
    /// Targets.
    pub targets: Targets,
    /// Starting f_s \[Pa\].
    pub start_fs: Real,
    /// Starting (and, without a funnel time, fixed) value of the funnel's parameter.
    pub start_second: Real,
    /// The funnel's parameter.
    pub second: FunnelParameter,
    /// Seeds per trial (their mean is the response).
    pub ensemble: usize,
    /// Bracket of f_s \[Pa\].
    pub fs_range: (Real, Real),
    /// Most rounds of the alternation.
    pub max_rounds: usize,
}

impl DemCalibration {
    /// Targets from a measured spread d1 × d2 \[mm\] (relative tolerance `tol`) and an optional
    /// funnel time \[s\] (relative tolerance `time_tol`), on the 100 mm cone.
    pub fn targets(d1: Real, d2: Real, tol: Real, funnel: Option<Real>, time_tol: Real) -> Targets {
        let g = gamma_of(d1, d2, 100.0);
        Targets {
            gamma_m: g,
            gamma_tol: gamma_of(d1 * (1.0 + tol), d2 * (1.0 + tol), 100.0) - g,
            funnel_time: funnel,
            time_rel_tol: time_tol,
        }
    }

    fn second_override(&self, x: Real) -> Override {
        match self.second {
            FunnelParameter::H => Override::H(x),
            FunnelParameter::PlasticViscosity => Override::number(self.second.path(), x),
        }
    }

    /// The jobs of one trial: `ensemble` seeds of `scenario` at (f_s, x).
    pub fn trial_jobs(&self, scenario: &str, kind: &str, fs: Real, x: Real) -> Vec<Job> {
        (1..=self.ensemble.max(1) as u64)
            .map(|seed| {
                Job::new(
                    format!(
                        "{kind}-fs-{fs:.5}-{}-{x:.5}-seed-{seed}",
                        self.second.name()
                    ),
                    scenario,
                )
                .with_all(self.extra.iter().cloned())
                .with(Override::Fs(fs))
                .with(self.second_override(x))
                .with(Override::Seed(seed))
            })
            .collect()
    }
}

fn mean_sd(v: &[Real]) -> (Real, Real) {
    let n = v.len() as Real;
    let m = v.iter().sum::<Real>() / n;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<Real>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, sd)
}

/// Run the procedure; `log` gets one line per trial.
pub fn run(
    runner: &Runner,
    spec: &DemCalibration,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Calibrated, CalibrationError> {
    let run_one = |scenario: &str,
                   kind: &str,
                   fs: Real,
                   x: Real|
     -> Result<(Vec<RunOutcome>, f64), CalibrationError> {
        let jobs = spec.trial_jobs(scenario, kind, fs, x);
        let t0 = std::time::Instant::now();
        let r = runner
            .run(&jobs)
            .map_err(|e| CalibrationError::Run(e.to_string()))?;
        let mut outs = Vec::new();
        for c in r {
            if let Some(e) = &c.error {
                return Err(CalibrationError::Run(e.clone()));
            }
            outs.extend(c.outcome);
        }
        Ok((outs, t0.elapsed().as_secs_f64()))
    };
    let name = spec.second.name();
    let cone = |fs: Real, x: Real| {
        let (outs, w) = run_one(&spec.cone, "cone", fs, x)?;
        let g: Vec<Real> = outs.iter().filter_map(|o| o.gamma_m).collect();
        if g.len() != outs.len() {
            return Err(CalibrationError::Run("a cone run gave no Γm".into()));
        }
        let (m, sd) = mean_sd(&g);
        let spread = if g.len() > 1 {
            format!(" ± {sd:.3} (n = {})", g.len())
        } else {
            String::new()
        };
        log(&format!(
            "  trial  cone    f_s = {fs:9.3} Pa  {name} = {x:.3}  Γm = {m:7.3}{spread}  ({w:.0} s)"
        ));
        Ok((m, w))
    };
    let funnel = |fs: Real, x: Real| {
        let (outs, w) = run_one(&spec.funnel, "funnel", fs, x)?;
        let mut t = Vec::new();
        for o in &outs {
            if o.jammed == Some(true) {
                return Err(CalibrationError::Run(format!(
                    "the funnel jammed at f_s = {fs}, {name} = {x}: no funnel time"
                )));
            }
            t.push(o.funnel_time_s.ok_or_else(|| {
                CalibrationError::Run(format!(
                    "the funnel did not empty at f_s = {fs}, {name} = {x}"
                ))
            })?);
        }
        let (m, sd) = mean_sd(&t);
        let spread = if t.len() > 1 {
            format!(" ± {sd:.3}")
        } else {
            String::new()
        };
        log(&format!(
            "  trial  funnel  f_s = {fs:9.3} Pa  {name} = {x:.3}  t = {m:7.3}{spread} s  Rm = {:.3}  ({w:.0} s)",
            10.0 / m
        ));
        Ok((m, w))
    };
    calibrate(
        cone,
        funnel,
        &spec.targets,
        (spec.start_fs, spec.start_second),
        spec.fs_range,
        spec.max_rounds,
        spec.second,
    )
}
