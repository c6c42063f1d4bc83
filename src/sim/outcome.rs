//! What a run reports: its outcome (the JSON of `scmflow run --json`, what a study caches) and
//! its course after release.

use super::{Phase, Sample};
use crate::math::Real;
use serde::Serialize;

/// Why a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The front arrested.
    Arrested,
    /// The funnel emptied.
    Empty,
    /// The funnel jammed.
    Jammed,
    /// `max_time` (or `--until`) reached.
    TimeLimit,
}

impl std::fmt::Display for EndReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            EndReason::Arrested => "front arrested",
            EndReason::Empty => "funnel empty",
            EndReason::Jammed => "funnel jammed",
            EndReason::TimeLimit => "time limit",
        })
    }
}

/// Summary of a finished run (the JSON of `scmflow run --json`). It round-trips through serde:
/// a study's cache stores it and the analyses read it back typed (fields added after a run was
/// cached default to None).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct RunOutcome {
    /// Scenario name.
    pub scenario: String,
    /// Symmetry of the model.
    pub symmetry: String,
    /// Elements after levelling.
    pub elements: usize,
    /// Steps taken.
    pub steps: u64,
    /// Time step \[s\].
    pub dt_s: Real,
    /// Simulated time \[s\].
    pub sim_time_s: Real,
    /// Wall-clock time of the stepping \[s\].
    pub wall_time_s: Real,
    /// Steps per wall-clock second.
    pub steps_per_s: Real,
    /// Largest overlap seen / r.
    pub max_overlap_ratio: Real,
    /// Largest overlap / r before release (the static load of the fill).
    pub max_overlap_ratio_before_release: Real,
    /// Final spread \[mm\]: d1, d2 (cone and pipe tests).
    pub spread_mm: Option<[Real; 2]>,
    /// Final mean diameter over all directions, 2 × the mean front radius \[mm\] (cone and
    /// pipe tests): the same quantity as (d1 + d2) / 2 for an axisymmetric spread, with far
    /// less scatter from run to run (every direction counts, not two rays).
    #[serde(default)]
    pub mean_diameter_mm: Option<Real>,
    /// Γm.
    pub gamma_m: Option<Real>,
    /// Funnel time \[s\].
    pub funnel_time_s: Option<Real>,
    /// R_m = 10 / t.
    pub r_m: Option<Real>,
    /// Whether the funnel jammed.
    pub jammed: Option<bool>,
    /// Fraction of the elements in the largest connected cluster at the end (spread tests).
    pub main_body_fraction: Option<Real>,
    /// The spread broke up into loose elements (no cluster holds half of them).
    pub disintegrated: Option<bool>,
    /// Why the run ended.
    pub end_reason: EndReason,
    /// Levelled fill mass, full-apparatus equivalent \[kg\].
    pub fill_mass_kg: Real,
    /// Fill mass over the nominal mass of the mould volume at the paper's bulk density.
    pub fill_ratio: Real,
    /// Elements removed from the domain (left the plate or fell out of the funnel).
    pub removed: usize,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
    /// Joined contacts lost at rebuilds (should be 0).
    pub lost_bonds: u64,
    /// f_s \[Pa\] and h at the end.
    pub f_s: Real,
    /// h at the end.
    pub h: Real,
    /// Stiffness reading.
    pub stiffness: String,
    /// Shear dashpot reading.
    pub shear_dashpot: String,
    /// Plastic viscosity of the viscous term \[Pa·s\] (0 = the paper's model; absent in
    /// results cached before it existed).
    #[serde(default)]
    pub plastic_viscosity: f64,
    /// k_n \[N/m\].
    pub k_n: Real,
    /// Threads used.
    pub threads: usize,
    /// The run's course after release, decimated (none before release).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub history: Option<History>,
}

/// A run's course after release: the mean spread diameter (cone and pipe tests) or the
/// discharged mass (funnels) every [`History::INTERVAL`] seconds, and when the flow phases
/// began, so that measured time series can be compared with it and residuals told apart by
/// phase (release: the mould is being lifted or the gate opening; free flow; after the end).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct History {
    /// `mean_diameter_mm` or `discharged_mass_kg`.
    pub quantity: String,
    /// Times after release \[s\] (ms resolution).
    pub t_s: Vec<Real>,
    /// The quantity at those times (0.1 mm or 1 g resolution).
    pub value: Vec<Real>,
    /// Time after release at which the flow became free (the mould clear of the mortar; 0 for
    /// a funnel, whose gate opens at release) \[s\].
    pub free_at_s: Option<Real>,
    /// Time after release at which the test ended \[s\].
    pub end_at_s: Real,
}

impl History {
    /// Sampling interval of the history \[s\].
    pub const INTERVAL: Real = 0.05;

    pub(super) fn from_samples(samples: &[Sample], released_at: Real, funnel: bool) -> History {
        let mut h = History {
            quantity: if funnel {
                "discharged_mass_kg"
            } else {
                "mean_diameter_mm"
            }
            .into(),
            t_s: vec![],
            value: vec![],
            free_at_s: funnel.then_some(0.0),
            end_at_s: 0.0,
        };
        let mut next = 0.0;
        let after: Vec<&Sample> = samples
            .iter()
            .filter(|s| s.t >= released_at - 1e-9)
            .collect();
        for (k, s) in after.iter().enumerate() {
            let t = s.t - released_at;
            // (A sample at the release instant itself still reports the resting phase.)
            if h.free_at_s.is_none() && (s.phase == Phase::Flowing || s.phase.is_final()) {
                h.free_at_s = Some((t * 1000.0).round() / 1000.0);
            }
            h.end_at_s = (t * 1000.0).round() / 1000.0;
            // Every INTERVAL, and the last sample (the end state).
            if t + 1e-9 >= next || k + 1 == after.len() {
                h.t_s.push((t * 1000.0).round() / 1000.0);
                h.value.push(if funnel {
                    (s.discharged_mass * 1000.0).round() / 1000.0
                } else {
                    (s.front_radius * 20000.0).round() / 10.0
                });
                while next <= t + 1e-9 {
                    next += Self::INTERVAL;
                }
            }
        }
        h
    }

    /// The value at `t` after release, linear between samples; the last value after the end,
    /// None before the first sample.
    pub fn at(&self, t: Real) -> Option<Real> {
        let Some(k) = self.t_s.iter().position(|&x| x >= t) else {
            return self.value.last().copied();
        };
        if k == 0 {
            return (t >= self.t_s[0] - 1e-9).then(|| self.value[0]);
        }
        let (t0, t1) = (self.t_s[k - 1], self.t_s[k]);
        let u = (t - t0) / (t1 - t0);
        Some(self.value[k - 1] * (1.0 - u) + self.value[k] * u)
    }
}

#[cfg(test)]
mod tests {
    use super::History;

    #[test]
    fn history_interpolates_and_holds_the_end_value() {
        let h = History {
            quantity: "mean_diameter_mm".into(),
            t_s: vec![0.01, 0.06, 0.11],
            value: vec![100.0, 150.0, 160.0],
            free_at_s: Some(0.05),
            end_at_s: 0.11,
        };
        assert_eq!(h.at(0.0), None);
        assert_eq!(h.at(0.01), Some(100.0));
        assert!((h.at(0.035).unwrap() - 125.0).abs() < 1e-9);
        assert_eq!(h.at(0.11), Some(160.0));
        assert_eq!(h.at(3.0), Some(160.0));
    }
}
