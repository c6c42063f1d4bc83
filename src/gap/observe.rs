//! What the candidate stage compares, test by test: each test's primary end value (its spread,
//! else its funnel time) and the points of its time series, which a run's history gives.
//!
//! A final spread alone cannot tell a weaker mortar from an effect that widens every spread
//! alike (the fit of f_s absorbs it); the course of the flow often can — a slow lift, adhesion
//! to the mould and slip on the plate each change how fast the spread grows differently from
//! a change of f_s. The observations of one test are left out together in the
//! leave-one-test-out fits ([`crate::gap::candidates::loo_grouped`]).

use super::lab::LabTest;
use super::residuals::{series_at, simulated};
use crate::sim::RunOutcome;

/// One observation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Observation {
    /// Index of its test.
    pub test: usize,
    /// Quantity (`spread_mm`, `funnel_time_s`, …; a series' quantity for a series point).
    pub quantity: String,
    /// Time after release \[s\] of a series point; None for the end value.
    pub t_s: Option<f64>,
    /// Measured value.
    pub value: f64,
    /// Its 1σ.
    pub sigma: f64,
}

/// The quantity a test is scored on at its end: its spread, else its funnel time.
pub fn primary(t: &LabTest) -> Option<(&'static str, f64, f64)> {
    [
        "spread_mm",
        "mean_diameter_mm",
        "d1_mm",
        "funnel_time_s",
        "r_m",
    ]
    .into_iter()
    .find_map(|q| t.measured.get(q).map(|m| (q, m.value, m.sigma)))
}

/// Every test's observations, test by test: the primary end value, then its series points in
/// file order. A test without a measured end value is refused by name.
pub fn observations(tests: &[&LabTest]) -> Result<Vec<Observation>, super::GapError> {
    let mut out = Vec::new();
    for (k, t) in tests.iter().enumerate() {
        let (q, value, sigma) =
            primary(t).ok_or_else(|| super::GapError::NoPrimary { test: t.id.clone() })?;
        out.push(Observation {
            test: k,
            quantity: q.into(),
            t_s: None,
            value,
            sigma,
        });
        for s in &t.series {
            for (i, (&ts, &v)) in s.t_s.iter().zip(&s.value).enumerate() {
                out.push(Observation {
                    test: k,
                    quantity: s.quantity.clone(),
                    t_s: Some(ts),
                    value: v,
                    sigma: s.sigma.at(i),
                });
            }
        }
    }
    Ok(out)
}

impl Observation {
    /// The simulated counterpart from a run's outcome; None when the run does not give it (a
    /// series point from a run without a history).
    pub fn simulate(&self, outcome: &RunOutcome) -> Option<f64> {
        let Some(t) = self.t_s else {
            return simulated(outcome, &self.quantity);
        };
        series_at(outcome.history.as_ref()?, &self.quantity, t)
    }

    /// A short label: the test's id, with the time for a series point.
    pub fn label(&self, tests: &[&LabTest]) -> String {
        match self.t_s {
            None => tests[self.test].id.clone(),
            Some(t) => format!("{} {} at {t:.2} s", tests[self.test].id, self.quantity),
        }
    }
}
