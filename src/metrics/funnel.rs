//! Funnel discharge: discharged mass against time, the funnel time and jamming.
//!
//! Definition used here: the funnel time t runs from the moment the gate starts to open until
//! the mass left above the gate plane (z > 0) first falls to `empty_fraction` of the levelled
//! fill (default 1 %) — the DEM counterpart of "until light is seen through the outlet". R_m = 10/t
//! (paper eq. 11, t in seconds). The funnel is *jammed* when no mass has left for `jam_time`
//! while more than `empty_fraction` remains: then t is not defined and the run reports the jam
//! instead of a huge time.

use crate::math::Real;

/// State of the discharge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DischargeState {
    /// Gate closed.
    Closed,
    /// Flowing out.
    Flowing,
    /// Empty: the funnel time is known.
    Empty,
    /// Flow stopped with mass left.
    Jammed,
}

/// Discharge tracker, fed one sample at a time.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Discharge {
    /// Levelled fill mass \[kg\].
    pub initial_mass: Real,
    /// Empty threshold as a fraction of the fill \[-\].
    pub empty_fraction: Real,
    /// Jam detection window \[s\].
    pub jam_time: Real,
    /// Time the gate started to open \[s\].
    pub opened_at: Option<Real>,
    /// Funnel time once known \[s\].
    pub funnel_time: Option<Real>,
    /// Current state.
    pub state: DischargeState,
    last_mass: Real,
    last_change: Real,
}

impl Discharge {
    /// A tracker for a fill of `initial_mass` \[kg\].
    pub fn new(initial_mass: Real, empty_fraction: Real, jam_time: Real) -> Self {
        Self {
            initial_mass,
            empty_fraction,
            jam_time,
            opened_at: None,
            funnel_time: None,
            state: DischargeState::Closed,
            last_mass: 0.0,
            last_change: 0.0,
        }
    }

    /// The gate starts to open at `t` \[s\].
    pub fn open(&mut self, t: Real) {
        if self.opened_at.is_none() {
            self.opened_at = Some(t);
            self.state = DischargeState::Flowing;
            self.last_change = t;
        }
    }

    /// Feed the discharged mass \[kg\] at time `t` \[s\]; returns the state.
    pub fn sample(&mut self, t: Real, discharged: Real) -> DischargeState {
        if self.state != DischargeState::Flowing {
            return self.state;
        }
        let remaining = self.initial_mass - discharged;
        if remaining <= self.empty_fraction * self.initial_mass {
            self.state = DischargeState::Empty;
            self.funnel_time = Some(t - self.opened_at.unwrap_or(0.0));
        } else if discharged > self.last_mass {
            self.last_mass = discharged;
            self.last_change = t;
        } else if t - self.last_change >= self.jam_time {
            self.state = DischargeState::Jammed;
        }
        self.state
    }

    /// R_m = 10 / t once the funnel time is known.
    pub fn r_m(&self) -> Option<Real> {
        self.funnel_time.map(|t| 10.0 / t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known linear discharge of 1 kg over 8 s, opened at t = 1 s: t = 8 s (to 1 % left).
    #[test]
    fn known_discharge_gives_stated_time() {
        let mut d = Discharge::new(1.0, 0.01, 2.0);
        d.open(1.0);
        let mut t = 1.0;
        while d.state == DischargeState::Flowing {
            t += 0.01;
            d.sample(t, ((t - 1.0) / 8.0).min(1.0));
        }
        assert_eq!(d.state, DischargeState::Empty);
        let ft = d.funnel_time.unwrap();
        assert!((ft - 0.99 * 8.0).abs() < 0.011, "{ft}");
        assert!((d.r_m().unwrap() - 10.0 / ft).abs() < 1e-12);
    }

    /// Flow that stops with mass left is reported as a jam, not as a huge time.
    #[test]
    fn stalled_flow_is_a_jam() {
        let mut d = Discharge::new(1.0, 0.01, 2.0);
        d.open(0.0);
        let mut t = 0.0;
        while d.state == DischargeState::Flowing && t < 100.0 {
            t += 0.01;
            d.sample(t, (t / 8.0).min(0.4));
        }
        assert_eq!(d.state, DischargeState::Jammed);
        assert!(d.funnel_time.is_none());
        assert!((t - (3.2 + 2.0)).abs() < 0.05, "{t}");
    }
}
