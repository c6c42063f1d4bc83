//! Calibration of f_s and the funnel's parameter from lab tests (the paper's Fig. 11).
//!
//! The paper's procedure: h = 0.5; adjust f_s until the simulated mortar flow test matches the
//! measured Γm; with that f_s adjust h until the simulated funnel matches Rm; repeat until both
//! hold. Under the viscous reading (`crate::effects::plastic_viscosity`) the funnel's parameter
//! is the plastic viscosity η_p instead of h ([`FunnelParameter`]): h then only damps
//! collisions and no longer moves the funnel time (`docs/rheology.md`). Each adjustment is a one-dimensional root find on a monotone response — Γm falls with
//! f_s, the funnel time is monotone in h — solved by [`solve_monotone`], a bracketing
//! (Illinois regula falsi) search in log-parameter space. The simulations are behind closures,
//! so the procedure is tested on fast synthetic responses and run on the DEM by the CLI.

pub mod dem;
pub mod validation;

use crate::math::Real;

/// The parameter the funnel calibrates (the second of Fig. 11).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FunnelParameter {
    /// The damping coefficient h \[-\] (the paper's reading), in (0.01, 0.99).
    H,
    /// The plastic viscosity η_p \[Pa·s\] of the viscous term, in (0.1, 300).
    PlasticViscosity,
}

impl FunnelParameter {
    /// Its name in messages and reports.
    pub fn name(self) -> &'static str {
        match self {
            FunnelParameter::H => "h",
            FunnelParameter::PlasticViscosity => "plastic_viscosity",
        }
    }

    /// The bracket the funnel solve searches.
    pub fn bracket(self) -> (Real, Real) {
        match self {
            FunnelParameter::H => (0.01, 0.99),
            FunnelParameter::PlasticViscosity => (0.1, 300.0),
        }
    }

    /// Its scenario path.
    pub fn path(self) -> &'static str {
        match self {
            FunnelParameter::H => "material.h",
            FunnelParameter::PlasticViscosity => "effects.plastic_viscosity",
        }
    }
}

/// What a trial run measured.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Trial {
    /// f_s \[Pa\].
    pub f_s: Real,
    /// The funnel's parameter (h or η_p, [`Calibrated::second_name`]).
    pub second: Real,
    /// Measured quantity (Γm for the cone, funnel time \[s\] for the funnel).
    pub value: Real,
    /// Which test.
    pub test: &'static str,
    /// Wall-clock time of the run \[s\].
    pub wall_time_s: Real,
}

/// Why a calibration stopped without a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// The target lies outside what the model reaches over the allowed parameter range.
    #[error(
        "the target {what} = {target:.4} is outside what the model reaches: {what} goes from {at_lo:.4} \
         at {param} = {lo} to {at_hi:.4} at {param} = {hi} (the search reached a bound of the allowed range). {advice}"
    )]
    OutOfRange {
        /// Measured quantity.
        what: &'static str,
        /// Parameter name.
        param: &'static str,
        /// Target value.
        target: Real,
        /// Lower parameter bound and the response there.
        lo: Real,
        /// Response at `lo`.
        at_lo: Real,
        /// Upper parameter bound.
        hi: Real,
        /// Response at `hi`.
        at_hi: Real,
        /// What to do.
        advice: String,
    },
    /// A trial run failed.
    #[error("trial run failed: {0}")]
    Run(String),
    /// No convergence within the allowed trials.
    #[error("no convergence after {0} trials")]
    NoConvergence(usize),
}

/// Result of a one-dimensional solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solved {
    /// Parameter value.
    pub x: Real,
    /// Response there.
    pub y: Real,
    /// Evaluations used.
    pub evaluations: usize,
    /// `None` when |y − target| ≤ tol. Otherwise the response did not resolve the tolerance:
    /// the search's bracket shrank below [`X_RESOLUTION`] (or its trials ran out) with every
    /// trial off by more than tol, and `x` is where the trend through the trials near it meets
    /// the target ([`trend_fit`]); this is the RMS scatter of those trials about the trend, in
    /// the response's units, and `y` the response of one more run at `x`.
    pub scatter: Option<Real>,
}

impl Solved {
    /// A result within the tolerance.
    fn met(x: Real, y: Real, evaluations: usize) -> Self {
        Solved {
            x,
            y,
            evaluations,
            scatter: None,
        }
    }
}

/// The narrowest bracket the search splits, relative to the parameter (0.5 %). A response that
/// is smooth on this scale meets any tolerance the callers set before it (Γm of the cone moves by
/// ≈ 0.4 % for 0.5 % of f_s); one that jumps by more than its tolerance across it is scattering
/// from run to run (a single realisation of a collapse), and the search ends with a fit
/// instead of chasing a step of the noise.
pub const X_RESOLUTION: Real = 0.005;

/// Settings of a one-dimensional solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solve {
    /// Target response.
    pub target: Real,
    /// Parameter bracket (lo, hi), both > 0.
    pub bracket: (Real, Real),
    /// Accepted |response − target|.
    pub tol: Real,
    /// First trial (inside the bracket), if any.
    pub start: Option<Real>,
    /// Most trials.
    pub max_evaluations: usize,
    /// Names for messages: (response, parameter).
    pub names: (&'static str, &'static str),
    /// Interpolate on ln(response + offset) instead of the response (a power-law response
    /// becomes a straight line in ln–ln: Γm + 1 = d1 d2 / d0², funnel time t).
    pub log_offset: Option<Real>,
}

/// Find x in the bracket with |f(x) − target| ≤ tol for a monotone f (either direction), by
/// Illinois regula falsi on ln x (and on ln(f + offset) with `log_offset`), starting from `start`
/// if given. A target outside what the bracket reaches is reported with both end values
/// (`OutOfRange`), never chased.
pub fn solve_monotone(
    mut f: impl FnMut(Real) -> Result<Real, CalibrationError>,
    s: &Solve,
) -> Result<Solved, CalibrationError> {
    let Solve {
        target,
        bracket: (lo, hi),
        tol,
        start,
        max_evaluations,
        names,
        log_offset,
    } = *s;
    let tr = |y: Real| match log_offset {
        Some(c) if y + c > 0.0 => (y + c).ln(),
        Some(_) => Real::NEG_INFINITY,
        None => y,
    };
    assert!(
        lo > 0.0 && hi > lo,
        "the bracket must be positive and ordered"
    );
    let mut evals = 0;
    let seen = std::cell::RefCell::new(Vec::<(Real, Real)>::new());
    let mut eval = |x: Real, evals: &mut usize| -> Result<Real, CalibrationError> {
        *evals += 1;
        let y = f(x)?;
        seen.borrow_mut().push((x, y));
        Ok(y)
    };
    // A start point first: when it is already within tolerance, one trial suffices.
    let (a, fa, b, fb);
    if let Some(s) = start.filter(|s| *s > lo && *s < hi) {
        let fs = eval(s, &mut evals)?;
        if (fs - target).abs() <= tol {
            return Ok(Solved::met(s, fs, evals));
        }
        // Probe outward geometrically towards the target until it is bracketed.
        let f_lo_side = {
            let probe = (s * 0.5).max(lo);
            (probe, eval(probe, &mut evals)?)
        };
        if (f_lo_side.1 - target).abs() <= tol {
            return Ok(Solved::met(f_lo_side.0, f_lo_side.1, evals));
        }
        let increasing = f_lo_side.1 < fs;
        let up = (target > fs) == increasing;
        // Start from the evaluated point nearest the target's side.
        let (mut p, mut fp) = if up { (s, fs) } else { f_lo_side };
        let mut bracket = None;
        if !up && (f_lo_side.1 - target) * (fs - target) <= 0.0 {
            bracket = Some(((s, fs), f_lo_side));
        }
        let mut factor: Real = if up { 2.0 } else { 0.5 };
        while bracket.is_none() {
            let q = if up {
                (p * factor).min(hi)
            } else {
                (p * factor).max(lo)
            };
            let fq = eval(q, &mut evals)?;
            if (fq - target).abs() <= tol {
                return Ok(Solved::met(q, fq, evals));
            }
            if (fq - target) * (fp - target) <= 0.0 {
                bracket = Some(((p, fp), (q, fq)));
                break;
            }
            if q >= hi || q <= lo {
                // Report the evaluated points that span the range reached.
                let ((x0, f0), (x1, f1)) = if up {
                    (f_lo_side, (q, fq))
                } else {
                    ((q, fq), (s, fs))
                };
                return Err(out_of_range(names, target, x0, f0, x1, f1));
            }
            p = q;
            fp = fq;
            factor *= if up { 2.0 } else { 0.5 };
            if evals >= max_evaluations {
                return Err(CalibrationError::NoConvergence(evals));
            }
        }
        let ((p, fp), other) = bracket.expect("bracketed");
        (a, fa, b, fb) = (p, fp, other.0, other.1);
    } else {
        a = lo;
        fa = eval(lo, &mut evals)?;
        b = hi;
        fb = eval(hi, &mut evals)?;
        for (x, y) in [(a, fa), (b, fb)] {
            if (y - target).abs() <= tol {
                return Ok(Solved::met(x, y, evals));
            }
        }
        if (fa - target) * (fb - target) > 0.0 {
            return Err(out_of_range(names, target, lo, fa, hi, fb));
        }
    }
    // Illinois regula falsi on u = ln x, g = tr(f) − tr(target).
    let tt = tr(target);
    let (mut ua, mut ga, mut ub, mut gb) = (a.ln(), tr(fa) - tt, b.ln(), tr(fb) - tt);
    // The trend the search was launched on: the secant across the first bracket.
    let slope = (gb - ga) / (ub - ua);
    let mut side = 0i8;
    loop {
        if evals >= max_evaluations || (ub - ua).abs() < X_RESOLUTION.ln_1p() {
            // Out of trials, or the bracket is narrower than the response resolves: the
            // trend through the trials near the bracket, with one run at its root.
            let centre = 0.5 * (ua + ub);
            let Some((x, scatter)) = trend_fit(&seen.borrow(), centre, slope, tt, &tr, log_offset)
            else {
                return Err(CalibrationError::NoConvergence(evals));
            };
            let y = eval(x, &mut evals)?;
            return Ok(Solved {
                x,
                y,
                evaluations: evals,
                scatter: Some(scatter),
            });
        }
        let mut u = (ua * gb - ub * ga) / (gb - ga);
        if !u.is_finite() || u <= ua.min(ub) || u >= ua.max(ub) {
            u = 0.5 * (ua + ub);
        }
        let x = u.exp();
        let y = eval(x, &mut evals)?;
        if (y - target).abs() <= tol {
            return Ok(Solved::met(x, y, evals));
        }
        let g = tr(y) - tt;
        if g * gb < 0.0 {
            // The root is between u and b: a takes b's place.
            ua = ub;
            ga = gb;
            side = 0;
        } else if side == 1 {
            // b is replaced twice in a row: halve a's weight (Illinois).
            ga *= 0.5;
        } else {
            side = 1;
        }
        ub = u;
        gb = g;
    }
}

/// The root of the trend through the trials near a bracket whose response scatters more than
/// the tolerance: the trials `seen` (x, y) with ln x within ln 1.25 of `centre` (at least
/// three), the slope in (ln x, tr y) fixed at `slope` (the first bracket's secant, the
/// monotone trend; the local trials are too noisy to give their own), the intercept their
/// mean. Returns x where the trend meets the transformed target `tt`, and the trials' RMS
/// scatter about the trend in the response's units; `None` with fewer than three trials, a
/// flat trend or a trial whose response has no logarithm.
fn trend_fit(
    seen: &[(Real, Real)],
    centre: Real,
    slope: Real,
    tt: Real,
    tr: &impl Fn(Real) -> Real,
    log_offset: Option<Real>,
) -> Option<(Real, Real)> {
    let near: Vec<(Real, Real)> = seen
        .iter()
        .filter(|(x, _)| (x.ln() - centre).abs() <= (1.25 as Real).ln())
        .map(|&(x, y)| (x.ln(), tr(y)))
        .collect();
    if near.len() < 3
        || !(slope.is_finite() && slope != 0.0)
        || near.iter().any(|p| !p.1.is_finite())
    {
        return None;
    }
    let n = near.len() as Real;
    let intercept = near.iter().map(|(u, v)| v - slope * u).sum::<Real>() / n;
    let root = (tt - intercept) / slope;
    let back = |v: Real| match log_offset {
        Some(c) => v.exp() - c,
        None => v,
    };
    let scatter = (near
        .iter()
        .map(|(u, v)| (back(*v) - back(intercept + slope * u)).powi(2))
        .sum::<Real>()
        / n)
        .sqrt();
    // The root stays within the trials it was fitted on.
    let (lo, hi) = near
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), p| {
            (l.min(p.0), h.max(p.0))
        });
    Some((root.clamp(lo, hi).exp(), scatter))
}

fn out_of_range(
    names: (&'static str, &'static str),
    target: Real,
    lo: Real,
    at_lo: Real,
    hi: Real,
    at_hi: Real,
) -> CalibrationError {
    CalibrationError::OutOfRange {
        what: names.0,
        param: names.1,
        target,
        lo,
        at_lo,
        hi,
        at_hi,
        advice: "Check the measurement and units, or widen the parameter range.".into(),
    }
}

/// Γm of a spread: (d1 d2 − d0²) / d0² (all in the same unit); the metric's own formula.
pub use crate::metrics::gamma_m as gamma_of;

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic cone response in the DEM's shape: Γm falls as a power of f_s.
    fn gamma_of_fs(fs: Real) -> Real {
        60.0 * fs.powf(-0.55) - 1.0
    }

    fn cone(target: Real, tol: Real, start: Option<Real>) -> Solve {
        Solve {
            target,
            bracket: (1.0, 1000.0),
            tol,
            start,
            max_evaluations: 40,
            names: ("Γm", "f_s"),
            log_offset: Some(1.0),
        }
    }

    #[test]
    fn finds_root_of_decreasing_response_in_few_evaluations() {
        let target = 5.05;
        let exact = ((target + 1.0) / 60.0 as Real).powf(-1.0 / 0.55);
        let mut n = 0;
        let r = solve_monotone(
            |x| {
                n += 1;
                Ok(gamma_of_fs(x))
            },
            &cone(target, 0.05, None),
        )
        .unwrap();
        assert!((r.y - target).abs() <= 0.05);
        assert!((r.x / exact - 1.0).abs() < 0.02, "{} vs {exact}", r.x);
        assert!(r.evaluations <= 5, "{} evaluations", r.evaluations);
        assert_eq!(n, r.evaluations);
    }

    /// A response that scatters from run to run by more than the tolerance (a single collapse's
    /// spread): the search does not chase the noise into a bracket of a step of it, it stops at
    /// [`X_RESOLUTION`] and returns the trend's root, near the smooth response's, with the
    /// scatter. The smooth response says it met the tolerance.
    #[test]
    fn a_scattering_response_ends_with_the_trend_and_its_scatter() {
        let target = 5.05;
        let exact = ((target + 1.0) / 60.0 as Real).powf(-1.0 / 0.55);
        // ±6 % of Γm, a different draw for every f_s (as a changed f_s reshuffles a collapse).
        let noise = |x: Real| {
            let v = (x * 12.9898).sin() * 43_758.545_3;
            2.0 * (v - v.floor()) - 1.0
        };
        let noisy = |x: Real| Ok(gamma_of_fs(x) * (1.0 + 0.06 * noise(x)));
        let mut s = cone(target, 0.01, None);
        s.max_evaluations = 12;
        let r = solve_monotone(noisy, &s).unwrap();
        let sd = r
            .scatter
            .expect("the noise is 6 % of Γm, the tolerance 0.2 %");
        assert!(sd > 0.03 && sd < 0.5, "scatter {sd}");
        assert!((r.x / exact - 1.0).abs() < 0.1, "{} vs {exact}", r.x);
        assert!(r.evaluations <= s.max_evaluations + 1, "{}", r.evaluations);
        assert!((r.y - gamma_of_fs(r.x) * (1.0 + 0.06 * noise(r.x))).abs() < 1e-12);
        let smooth = solve_monotone(|x| Ok(gamma_of_fs(x)), &cone(target, 0.01, None)).unwrap();
        assert_eq!(smooth.scatter, None);
        // Too few trials near the bracket for a trend: no result.
        s.max_evaluations = 3;
        assert!(matches!(
            solve_monotone(noisy, &s),
            Err(CalibrationError::NoConvergence(_))
        ));
    }

    /// From two different starting points the same root is found within the tolerance.
    #[test]
    fn different_starts_agree() {
        let target = 5.05;
        let solve = |start| {
            solve_monotone(|x| Ok(gamma_of_fs(x)), &cone(target, 0.02, Some(start))).unwrap()
        };
        let (a, b) = (solve(10.0), solve(400.0));
        assert!((a.x / b.x - 1.0).abs() < 0.01, "{} vs {}", a.x, b.x);
    }

    /// An increasing response (funnel time against h) works the same way.
    #[test]
    fn increasing_response() {
        let s = Solve {
            target: 10.0,
            bracket: (0.01, 0.99),
            tol: 0.05,
            start: Some(0.5),
            max_evaluations: 30,
            names: ("t", "h"),
            log_offset: Some(0.0),
        };
        let r = solve_monotone(|h| Ok(2.0 + 20.0 * h * h), &s).unwrap();
        assert!((r.y - 10.0).abs() <= 0.05);
        assert!((r.x - (0.4f64).sqrt()).abs() < 0.01);
    }

    /// A target the model cannot reach is reported with the range it does reach.
    #[test]
    fn out_of_range_target_is_reported() {
        let e = solve_monotone(|x| Ok(gamma_of_fs(x)), &cone(80.0, 0.05, None)).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, CalibrationError::OutOfRange { .. }));
        assert!(
            msg.contains("outside what the model reaches") && msg.contains("f_s = 1"),
            "{msg}"
        );
        let e = solve_monotone(|x| Ok(gamma_of_fs(x)), &cone(80.0, 0.05, Some(20.0))).unwrap_err();
        assert!(matches!(e, CalibrationError::OutOfRange { .. }), "{e}");
    }
}

/// Measured targets of a calibration.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Targets {
    /// Γm of the measured mortar flow.
    pub gamma_m: Real,
    /// Accepted |Γm − target|.
    pub gamma_tol: Real,
    /// Measured funnel time \[s\], if any (then h is calibrated too).
    pub funnel_time: Option<Real>,
    /// Accepted relative error of the funnel time \[-\].
    pub time_rel_tol: Real,
}

/// Result of a calibration.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Calibrated {
    /// f_s \[Pa\].
    pub f_s: Real,
    /// The funnel's parameter: h \[-\] or η_p \[Pa·s\].
    pub second: Real,
    /// Which one.
    pub second_name: &'static str,
    /// Γm at the result.
    pub gamma_m: Real,
    /// Funnel time at the result \[s\].
    pub funnel_time: Option<Real>,
    /// Every trial, in order.
    pub trials: Vec<Trial>,
    /// Rounds of the alternation (1 when h is fixed).
    pub rounds: usize,
    /// When the cone's Γm did not resolve its tolerance (a single run's spread scatters more
    /// than it): the RMS scatter of Γm about the trend near the result ([`Solved::scatter`]).
    pub gamma_scatter: Option<Real>,
    /// The same for the funnel time \[s\].
    pub funnel_scatter: Option<Real>,
}

/// The paper's procedure (Fig. 11): the funnel's parameter x (h, or η_p: `second`) fixed at
/// `start.1`, f_s solved on the cone's Γm; then, with a funnel time, x solved on the funnel
/// with that f_s; repeated until both targets hold at the same (f_s, x) (at most
/// `max_rounds`). `cone(f_s, x)` returns (Γm, wall seconds), `funnel(f_s, x)` the funnel time
/// and wall seconds.
#[allow(clippy::too_many_arguments)]
pub fn calibrate(
    mut cone: impl FnMut(Real, Real) -> Result<(Real, Real), CalibrationError>,
    mut funnel: impl FnMut(Real, Real) -> Result<(Real, Real), CalibrationError>,
    targets: &Targets,
    start: (Real, Real),
    fs_range: (Real, Real),
    max_rounds: usize,
    second: FunnelParameter,
) -> Result<Calibrated, CalibrationError> {
    let mut trials: Vec<Trial> = Vec::new();
    let (mut f_s, mut h) = start;
    for round in 1..=max_rounds.max(1) {
        let hh = h;
        let solved = solve_monotone(
            |fs| {
                let (g, w) = cone(fs, hh)?;
                trials.push(Trial {
                    f_s: fs,
                    second: hh,
                    value: g,
                    test: "mortar-cone",
                    wall_time_s: w,
                });
                Ok(g)
            },
            &Solve {
                target: targets.gamma_m,
                bracket: fs_range,
                tol: targets.gamma_tol,
                start: Some(f_s),
                max_evaluations: 12,
                names: ("Γm", "f_s"),
                log_offset: Some(1.0),
            },
        )?;
        f_s = solved.x;
        let gamma = solved.y;
        let gamma_scatter = solved.scatter;
        let Some(t_target) = targets.funnel_time else {
            return Ok(Calibrated {
                f_s,
                second: h,
                second_name: second.name(),
                gamma_m: gamma,
                funnel_time: None,
                trials,
                rounds: round,
                gamma_scatter,
                funnel_scatter: None,
            });
        };
        let fs_now = f_s;
        let solved_h = solve_monotone(
            |hv| {
                let (t, w) = funnel(fs_now, hv)?;
                trials.push(Trial {
                    f_s: fs_now,
                    second: hv,
                    value: t,
                    test: "mortar-funnel",
                    wall_time_s: w,
                });
                Ok(t)
            },
            &Solve {
                target: t_target,
                bracket: second.bracket(),
                tol: targets.time_rel_tol * t_target,
                start: Some(h),
                max_evaluations: 12,
                names: ("funnel time", second.name()),
                log_offset: Some(0.0),
            },
        )?;
        let h_new = solved_h.x;
        // Both hold when h did not move the cone off its target.
        let (g_check, w) = if (h_new - h).abs() < 1e-12 {
            (gamma, 0.0)
        } else {
            let r = cone(f_s, h_new)?;
            trials.push(Trial {
                f_s,
                second: h_new,
                value: r.0,
                test: "mortar-cone",
                wall_time_s: r.1,
            });
            r
        };
        let _ = w;
        h = h_new;
        // Where the cone's Γm scatters more than its tolerance, within twice the scatter holds.
        let band = targets.gamma_tol.max(2.0 * gamma_scatter.unwrap_or(0.0));
        if (g_check - targets.gamma_m).abs() <= band {
            return Ok(Calibrated {
                f_s,
                second: h,
                second_name: second.name(),
                gamma_m: g_check,
                funnel_time: Some(solved_h.y),
                trials,
                rounds: round,
                gamma_scatter,
                funnel_scatter: solved_h.scatter,
            });
        }
    }
    Err(CalibrationError::NoConvergence(trials.len()))
}

#[cfg(test)]
mod procedure_tests {
    use super::*;

    /// Synthetic responses shaped like the paper's Figs. 9–10: Γm set by f_s (weakly by h), the
    /// funnel time by both. The alternation converges in a few rounds, and a second calibration
    /// from a different start lands on the same parameters within tolerance.
    #[test]
    fn alternation_converges_from_different_starts() {
        let cone = |fs: Real, h: Real| Ok((60.0 * fs.powf(-0.55) * (1.1 - 0.2 * h) - 1.0, 0.0));
        let funnel = |fs: Real, h: Real| Ok((2.0 + 0.05 * fs + 12.0 * h, 0.0));
        let targets = Targets {
            gamma_m: 5.05,
            gamma_tol: 0.02,
            funnel_time: Some(10.0),
            time_rel_tol: 0.01,
        };
        let a = calibrate(
            cone,
            funnel,
            &targets,
            (10.0, 0.5),
            (1.0, 1000.0),
            6,
            FunnelParameter::H,
        )
        .unwrap();
        let b = calibrate(
            cone,
            funnel,
            &targets,
            (200.0, 0.2),
            (1.0, 1000.0),
            6,
            FunnelParameter::H,
        )
        .unwrap();
        assert!((a.f_s / b.f_s - 1.0).abs() < 0.02, "{} vs {}", a.f_s, b.f_s);
        assert!(
            (a.second - b.second).abs() < 0.02,
            "{} vs {}",
            a.second,
            b.second
        );
        assert!(
            a.rounds <= 4 && a.trials.len() <= 24,
            "{} rounds, {} trials",
            a.rounds,
            a.trials.len()
        );
        // Without a funnel time h stays where it started.
        let c = calibrate(
            cone,
            funnel,
            &Targets {
                funnel_time: None,
                ..targets
            },
            (10.0, 0.5),
            (1.0, 1000.0),
            6,
            FunnelParameter::H,
        )
        .unwrap();
        assert_eq!(c.second, 0.5);
    }
}
