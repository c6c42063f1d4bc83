//! Where the gap lies: residuals per test and metric in units of σ, and their correlation with
//! the tests' descriptors.

use super::lab::{LabTest, Measured};
use crate::sim::{History, RunOutcome};
use serde::Serialize;

/// One residual.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Residual {
    /// Test id.
    pub test: String,
    /// Quantity (`spread_mm`, …).
    pub quantity: String,
    /// Measured value.
    pub measured: f64,
    /// Its 1σ.
    pub sigma: f64,
    /// Simulated value.
    pub simulated: f64,
    /// (simulated − measured) / σ.
    pub z: f64,
    /// simulated / measured − 1.
    pub relative: f64,
    /// The test was used for calibration.
    pub calibration: bool,
    /// Time after release \[s\] of a series point; None for a test's end value.
    pub t_s: Option<f64>,
    /// Flow phase: `final` for an end value; for a series point `release` (the mould being
    /// lifted or the gate opening, in the simulation), `flow` (free flow until the simulated
    /// test ended) or `at_rest` (after it ended).
    pub phase: &'static str,
}

/// Residuals of one test, quantity and flow phase taken together.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PhaseSummary {
    /// Test id.
    pub test: String,
    /// Quantity.
    pub quantity: String,
    /// Flow phase (as [`Residual::phase`]).
    pub phase: &'static str,
    /// Number of residuals.
    pub n: usize,
    /// Their mean z.
    pub mean_z: f64,
    /// Their RMS z.
    pub rms_z: f64,
}

/// The residuals grouped by test, quantity and flow phase, in the order they first appear.
pub fn by_phase(res: &[Residual]) -> Vec<PhaseSummary> {
    let mut out: Vec<(PhaseSummary, f64)> = Vec::new();
    for r in res {
        let k = match out
            .iter()
            .position(|(p, _)| p.test == r.test && p.quantity == r.quantity && p.phase == r.phase)
        {
            Some(k) => k,
            None => {
                out.push((
                    PhaseSummary {
                        test: r.test.clone(),
                        quantity: r.quantity.clone(),
                        phase: r.phase,
                        n: 0,
                        mean_z: 0.0,
                        rms_z: 0.0,
                    },
                    0.0,
                ));
                out.len() - 1
            }
        };
        let (p, ss) = &mut out[k];
        p.n += 1;
        p.mean_z += r.z;
        *ss += r.z * r.z;
    }
    out.into_iter()
        .map(|(mut p, ss)| {
            p.mean_z /= p.n as f64;
            p.rms_z = (ss / p.n as f64).sqrt();
            p
        })
        .collect()
}

/// The simulated value of `quantity` from a run's outcome.
///
/// A measured `spread_mm` (the operator's (d1 + d2) / 2) is compared with the run's mean
/// diameter over all directions, the same quantity in expectation with far less scatter from
/// run to run (a quarter model's d1 and d2 are two rays); runs cached before the mean
/// diameter was reported fall back to (d1 + d2) / 2.
pub fn simulated(outcome: &RunOutcome, quantity: &str) -> Option<f64> {
    let spread = outcome.spread_mm;
    match quantity {
        "spread_mm" => outcome
            .mean_diameter_mm
            .or_else(|| spread.map(|[a, b]| 0.5 * (a + b))),
        "d1_mm" => spread.map(|s| s[0]),
        "d2_mm" => spread.map(|s| s[1]),
        "mean_diameter_mm" => outcome.mean_diameter_mm,
        "funnel_time_s" => outcome.funnel_time_s,
        "r_m" => outcome.r_m,
        _ => None,
    }
}

/// The simulated value of a measured series of `quantity` at `t` after release: a spread
/// series is compared with the mean diameter, as a measured spread is. None when the history
/// holds another quantity or does not reach back to `t`.
pub fn series_at(h: &History, quantity: &str, t: f64) -> Option<f64> {
    let wanted = match quantity {
        "spread_mm" => "mean_diameter_mm",
        q => q,
    };
    if h.quantity == wanted {
        h.at(t)
    } else {
        None
    }
}

/// Residuals of one test: its end values, then the points of its time series that the run's
/// history covers (a spread series is compared with the mean diameter; runs without a history,
/// cached by older versions, give end values only).
pub fn residuals(t: &LabTest, outcome: &RunOutcome) -> Vec<Residual> {
    let one = |quantity: &str, value: f64, sigma: f64, s: f64, t_s, phase| Residual {
        test: t.id.clone(),
        quantity: quantity.into(),
        measured: value,
        sigma,
        simulated: s,
        z: (s - value) / sigma,
        relative: s / value - 1.0,
        calibration: t.calibration,
        t_s,
        phase,
    };
    let mut out: Vec<Residual> = t
        .measured
        .iter()
        .filter_map(|(q, &Measured { value, sigma })| {
            Some(one(q, value, sigma, simulated(outcome, q)?, None, "final"))
        })
        .collect();
    if let Some(h) = &outcome.history {
        for s in &t.series {
            for (k, (&ts, &v)) in s.t_s.iter().zip(&s.value).enumerate() {
                let Some(sim) = series_at(h, &s.quantity, ts) else {
                    continue;
                };
                let phase = if ts < h.free_at_s.unwrap_or(f64::INFINITY) {
                    "release"
                } else if ts <= h.end_at_s {
                    "flow"
                } else {
                    "at_rest"
                };
                out.push(one(&s.quantity, v, s.sigma.at(k), sim, Some(ts), phase));
            }
        }
    }
    out
}

/// Pearson correlation; None for fewer than 3 points or no spread.
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len();
    if n < 3 || n != y.len() {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// A correlation of the residuals (z) with one descriptor.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Correlation {
    /// Descriptor name.
    pub descriptor: &'static str,
    /// Pearson r of z against it.
    pub r: f64,
}

/// Correlations of the spread residuals with height, diameter, H/D, volume, final thickness in
/// element diameters (from the measured spread) and duration (simulated time to arrest).
pub fn correlations(tests: &[&LabTest], res: &[Residual], durations: &[f64]) -> Vec<Correlation> {
    let mut rows = Vec::new();
    for (t, d) in tests.iter().zip(durations) {
        if let Some(r) = res
            .iter()
            .find(|r| r.test == t.id && r.quantity == "spread_mm" && r.phase == "final")
        {
            let dd = &t.descriptors;
            let radius = 0.5 * r.measured / 1000.0;
            let thickness =
                dd.volume_m3 / (std::f64::consts::PI * radius * radius) / dd.element_diameter_m;
            rows.push((
                r.z,
                [
                    dd.height_m,
                    dd.diameter_m,
                    dd.aspect,
                    dd.volume_m3,
                    thickness,
                    *d,
                ],
            ));
        }
    }
    let names = [
        "height_m",
        "diameter_m",
        "aspect_h_over_d",
        "volume_m3",
        "final_thickness_elements",
        "duration_s",
    ];
    let z: Vec<f64> = rows.iter().map(|r| r.0).collect();
    names
        .iter()
        .enumerate()
        .filter_map(|(k, n)| {
            let x: Vec<f64> = rows.iter().map(|r| r.1[k]).collect();
            pearson(&x, &z).map(|r| Correlation { descriptor: n, r })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pearson_of_a_line_is_one() {
        assert!((pearson(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).unwrap() - 1.0).abs() < 1e-12);
        assert!((pearson(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(pearson(&[1.0, 2.0], &[1.0, 2.0]), None);
        assert_eq!(pearson(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), None);
    }

    #[test]
    fn simulated_values_come_from_the_outcome() {
        let o: RunOutcome = serde_json::from_value(serde_json::json!({
            "scenario": "t", "symmetry": "quarter", "elements": 1, "steps": 1, "dt_s": 1e-5,
            "sim_time_s": 1.0, "wall_time_s": 1.0, "steps_per_s": 1.0, "max_overlap_ratio": 0.0,
            "max_overlap_ratio_before_release": 0.0, "end_reason": "arrested",
            "fill_mass_kg": 1.0, "fill_ratio": 1.0, "removed": 0, "rebuilds": 0, "lost_bonds": 0,
            "f_s": 10.0, "h": 0.5, "stiffness": "mm", "shear_dashpot": "inside_cap", "k_n": 1.0,
            "threads": 1, "spread_mm": [250.0, 240.0], "funnel_time_s": 1.6
        }))
        .unwrap();
        assert_eq!(simulated(&o, "spread_mm"), Some(245.0));
        assert_eq!(simulated(&o, "d2_mm"), Some(240.0));
        assert_eq!(simulated(&o, "funnel_time_s"), Some(1.6));
        assert_eq!(simulated(&o, "r_m"), None);
    }
}
