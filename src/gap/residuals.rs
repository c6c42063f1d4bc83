//! Where the gap lies: residuals per test and metric in units of σ, and their correlation with
//! the tests' descriptors.

use super::lab::{LabTest, Measured};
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
}

/// The simulated value of `quantity` from a run's outcome (JSON as `scmflow run --json`).
///
/// A measured `spread_mm` (the operator's (d1 + d2) / 2) is compared with the run's mean
/// diameter over all directions, the same quantity in expectation with far less scatter from
/// run to run (a quarter model's d1 and d2 are two rays); runs cached before the mean
/// diameter was reported fall back to (d1 + d2) / 2.
pub fn simulated(outcome: &serde_json::Value, quantity: &str) -> Option<f64> {
    let spread = |k: usize| outcome["spread_mm"].get(k).and_then(|v| v.as_f64());
    match quantity {
        "spread_mm" => outcome["mean_diameter_mm"]
            .as_f64()
            .or_else(|| Some(0.5 * (spread(0)? + spread(1)?))),
        "d1_mm" => spread(0),
        "d2_mm" => spread(1),
        "mean_diameter_mm" => outcome["mean_diameter_mm"].as_f64(),
        "funnel_time_s" => outcome["funnel_time_s"].as_f64(),
        "r_m" => outcome["r_m"].as_f64(),
        _ => None,
    }
}

/// Residuals of one test.
pub fn residuals(t: &LabTest, outcome: &serde_json::Value) -> Vec<Residual> {
    t.measured
        .iter()
        .filter_map(|(q, &Measured { value, sigma })| {
            let s = simulated(outcome, q)?;
            Some(Residual {
                test: t.id.clone(),
                quantity: q.clone(),
                measured: value,
                sigma,
                simulated: s,
                z: (s - value) / sigma,
                relative: s / value - 1.0,
                calibration: t.calibration,
            })
        })
        .collect()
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
            .find(|r| r.test == t.id && r.quantity == "spread_mm")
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
        let o = serde_json::json!({"spread_mm": [250.0, 240.0], "funnel_time_s": 1.6});
        assert_eq!(simulated(&o, "spread_mm"), Some(245.0));
        assert_eq!(simulated(&o, "d2_mm"), Some(240.0));
        assert_eq!(simulated(&o, "funnel_time_s"), Some(1.6));
        assert_eq!(simulated(&o, "r_m"), None);
    }
}
