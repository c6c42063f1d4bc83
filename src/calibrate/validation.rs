//! The paper's validation end to end: the Fig. 11 procedure (f_s on the measured mortar cone,
//! the funnel's parameter on the funnel) and the four pipe cones of Table 2 predicted with the
//! result, beside the Roussel–Coussot continuum prediction and the paper's own DEM.
//!
//! Table 2 gives no funnel time. The assumption, stated in every report: Rm = 1 (t = 10 s, the
//! middle of Okamura's self-compacting box 0.75 ≤ Rm ≤ 1.25), with the sensitivity of every
//! pipe prediction to Rm = 0.75 and 1.25 (a calibration and a set of pipes for each).

use super::dem::{self, DemCalibration};
use super::{Calibrated, CalibrationError, FunnelParameter};
use crate::math::Real;
use crate::scenario::{ApparatusConfig, Scenario};
use crate::study::{Job, Override, Runner};
use serde::Serialize;

/// Table 2 of the paper: test, measured spread, the paper's simulated spread \[mm\].
pub const TABLE2: &[(&str, Real, Real)] = &[
    ("mortar-cone", 246.0, 247.0),
    ("pipe-1", 563.0, 576.0),
    ("pipe-2", 806.0, 790.0),
    ("pipe-3", 317.5, 325.0),
    ("pipe-4", 412.0, 432.0),
];

/// The pipes predicted from the cone.
pub const PIPES: [&str; 4] = ["pipe-1", "pipe-2", "pipe-3", "pipe-4"];

/// Volume of a built-in test's mould \[m³\] (a frustum; a pipe has equal diameters).
pub fn mould_volume(test: &str) -> Option<Real> {
    let sc = Scenario::builtin(test).ok()?;
    match &sc.config().apparatus {
        ApparatusConfig::Cone(c) => {
            let (a, b) = (c.bottom_diameter, c.top_diameter);
            Some(std::f64::consts::PI * c.height / 12.0 * (a * a + a * b + b * b))
        }
        _ => None,
    }
}

/// Roussel & Coussot's spreading limit of a yield-stress fluid (J. Rheol. 49, 2005):
/// τ0 = 225 ρ g V² / (128 π² R⁵), so at one τ0 the final diameter scales as V^(2/5). Calibrated
/// on the measured cone, the diameter of `test` \[mm\].
pub fn continuum_mm(test: &str) -> Option<Real> {
    let v = mould_volume(test)?;
    let v0 = mould_volume("mortar-cone")?;
    Some(TABLE2[0].1 * (v / v0).powf(0.4))
}

/// The yield stress the continuum formula reads from a spread `d_mm` of volume `v` \[m³\] at
/// bulk density `rho` \[kg/m³\] \[Pa\].
pub fn continuum_tau0(d_mm: Real, v: Real, rho: Real) -> Real {
    let r = 0.5e-3 * d_mm;
    225.0 * rho * crate::units::STANDARD_GRAVITY * v * v
        / (128.0 * std::f64::consts::PI.powi(2) * r.powi(5))
}

/// What to run.
#[derive(Clone, Debug)]
pub struct ValidationSpec {
    /// Overrides for every run (`--set`).
    pub extra: Vec<Override>,
    /// The funnel's parameter.
    pub second: FunnelParameter,
    /// Where the calibration starts: (f_s \[Pa\], second).
    pub start: (Real, Real),
    /// Rm of the headline calibration (1: t = 10 s) and of the sensitivity calibrations.
    pub rm: Real,
    /// Rm values of the sensitivity study (0.75 and 1.25).
    pub sensitivity: Vec<Real>,
    /// Accepted spread error of the cone, relative \[-\].
    pub tolerance: Real,
    /// Accepted funnel-time error, relative \[-\].
    pub time_tolerance: Real,
}

impl Default for ValidationSpec {
    fn default() -> Self {
        Self {
            extra: Vec::new(),
            second: FunnelParameter::PlasticViscosity,
            start: (10.0, 10.0),
            rm: 1.0,
            sensitivity: vec![0.75, 1.25],
            tolerance: 0.015,
            time_tolerance: 0.04,
        }
    }
}

/// One predicted test.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Test.
    pub test: &'static str,
    /// √(d1 d2) of the DEM run \[mm\] (None if it failed).
    pub mean_diameter_mm: Option<Real>,
    /// d1 × d2 \[mm\].
    pub spread_mm: Option<[Real; 2]>,
    /// Measured (Table 2) \[mm\].
    pub measured_mm: Real,
    /// Roussel–Coussot, calibrated on the measured cone \[mm\].
    pub continuum_mm: Option<Real>,
    /// The paper's DEM (Table 2) \[mm\].
    pub paper_dem_mm: Real,
    /// mean / measured − 1 \[-\].
    pub error: Option<Real>,
    /// The run's error, if it failed.
    pub run_error: Option<String>,
    /// Wall-clock time of the run \[s\].
    pub wall_time_s: Option<Real>,
}

/// A calibration and the pipes predicted from it.
#[derive(Clone, Debug, Serialize)]
pub struct Predicted {
    /// Rm assumed (funnel time 10 / Rm s).
    pub rm: Real,
    /// The calibration.
    pub calibration: Calibrated,
    /// h of the runs (the material's, or the calibrated one).
    pub h: Real,
    /// η_p of the runs \[Pa·s\].
    pub plastic_viscosity_pa_s: Real,
    /// The four pipes, and the cone at the calibrated values first.
    pub rows: Vec<Row>,
    /// Wall-clock time of calibration and pipes \[s\].
    pub wall_time_s: Real,
}

/// The validation: the headline and the sensitivity.
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    /// Rm = 1 (None when its calibration failed: the reason is in `failed`).
    pub headline: Option<Predicted>,
    /// Rm = 0.75 and 1.25 (those that calibrated; failures are in `failed`).
    pub sensitivity: Vec<Predicted>,
    /// Rm values whose calibration failed, with the reason.
    pub failed: Vec<(Real, String)>,
}

fn base_values(extra: &[Override]) -> (Real, Real) {
    let mut sc = Scenario::builtin("mortar-cone").expect("built in");
    for o in extra {
        let _ = o.apply(&mut sc);
    }
    let c = sc.config();
    (c.material.h, c.effects.plastic_viscosity)
}

/// Calibrate at `rm` (trials one at a time on `trials`, give it every core) and predict the
/// pipes (in parallel on `runs`).
pub fn predict(
    trials: &Runner,
    runner: &Runner,
    spec: &ValidationSpec,
    rm: Real,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Predicted, CalibrationError> {
    let t0 = std::time::Instant::now();
    let cal = DemCalibration {
        cone: "mortar-cone".into(),
        funnel: "mortar-funnel".into(),
        extra: spec.extra.clone(),
        targets: DemCalibration::targets(
            TABLE2[0].1,
            TABLE2[0].1,
            spec.tolerance,
            Some(10.0 / rm),
            spec.time_tolerance,
        ),
        start_fs: spec.start.0,
        start_second: spec.start.1,
        second: spec.second,
        ensemble: 1,
        fs_range: (1.0, 500.0),
        max_rounds: 4,
    };
    log(&format!(
        "Fig. 11 at Rm = {rm} (funnel time {:.2} s): f_s on the cone's 246 mm, {} on the funnel",
        10.0 / rm,
        spec.second.name()
    ));
    let c = dem::run(trials, &cal, log)?;
    let second = match spec.second {
        FunnelParameter::H => Override::H(c.second),
        FunnelParameter::PlasticViscosity => Override::number(spec.second.path(), c.second),
    };
    let jobs: Vec<Job> = TABLE2
        .iter()
        .map(|(t, _, _)| {
            Job::new(
                format!(
                    "validation-{t}-fs-{:.5}-{}-{:.5}",
                    c.f_s, c.second_name, c.second
                ),
                *t,
            )
            .with_all(spec.extra.iter().cloned())
            .with(Override::Fs(c.f_s))
            .with(second.clone())
        })
        .collect();
    log(&format!(
        "Table 2 predicted with f_s = {:.3} Pa, {} = {:.3}:",
        c.f_s, c.second_name, c.second
    ));
    let runs = runner
        .run(&jobs)
        .map_err(|e| CalibrationError::Run(e.to_string()))?;
    let rows = TABLE2
        .iter()
        .zip(&runs)
        .map(|((t, meas, paper), r)| {
            let o = r.outcome.as_ref();
            let mean = o.and_then(|o| o.spread_mm).map(|[a, b]| (a * b).sqrt());
            Row {
                test: t,
                mean_diameter_mm: mean,
                spread_mm: o.and_then(|o| o.spread_mm),
                measured_mm: *meas,
                continuum_mm: continuum_mm(t),
                paper_dem_mm: *paper,
                error: mean.map(|m| m / meas - 1.0),
                run_error: r.error.clone(),
                wall_time_s: o.map(|o| o.wall_time_s),
            }
        })
        .collect();
    let (h0, eta0) = base_values(&spec.extra);
    let (h, eta) = match spec.second {
        FunnelParameter::H => (c.second, eta0),
        FunnelParameter::PlasticViscosity => (h0, c.second),
    };
    Ok(Predicted {
        rm,
        calibration: c,
        h,
        plastic_viscosity_pa_s: eta,
        rows,
        wall_time_s: t0.elapsed().as_secs_f64(),
    })
}

/// The headline (Rm = `spec.rm`) and the sensitivity calibrations.
pub fn run(
    trials: &Runner,
    runner: &Runner,
    spec: &ValidationSpec,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Validation, CalibrationError> {
    let mut failed = Vec::new();
    let headline = match predict(trials, runner, spec, spec.rm, log) {
        Ok(p) => Some(p),
        // A target the model cannot reach is a result, not a crash: report it, go on.
        Err(e @ CalibrationError::OutOfRange { .. })
        | Err(e @ CalibrationError::NoConvergence(_)) => {
            log(&format!("Rm = {}: {e}", spec.rm));
            failed.push((spec.rm, e.to_string()));
            None
        }
        Err(e) => return Err(e),
    };
    let mut sensitivity = Vec::new();
    for &rm in &spec.sensitivity {
        // Start where the headline landed: the neighbouring calibrations are close.
        let start = headline
            .as_ref()
            .map_or(spec.start, |h| (h.calibration.f_s, h.calibration.second));
        let s = ValidationSpec {
            start,
            ..spec.clone()
        };
        match predict(trials, runner, &s, rm, log) {
            Ok(p) => sensitivity.push(p),
            Err(e) => failed.push((rm, e.to_string())),
        }
    }
    Ok(Validation {
        headline,
        sensitivity,
        failed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The continuum column of issue 14: 561 / 740 / 334 / 441 mm from the cone's 246 mm,
    /// and τ0 ≈ 17.7 Pa at the paper's bulk density.
    #[test]
    fn continuum_prediction_matches_the_closed_form() {
        let want = [561.0, 740.0, 334.0, 441.0];
        for (t, w) in PIPES.iter().zip(want) {
            let d = continuum_mm(t).unwrap();
            assert!((d - w).abs() < 1.5, "{t}: {d}");
        }
        let rho = 3670.0 * (1.0 - 0.3424);
        let tau0 = continuum_tau0(246.0, mould_volume("mortar-cone").unwrap(), rho);
        assert!((tau0 - 17.7).abs() < 0.3, "{tau0}");
    }
}
