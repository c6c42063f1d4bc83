//! Arrest of the flow front: the test has ended when the front has moved less than
//! `speed · time` over the last `time` (the operator waits for the flow to stop, then
//! measures).
//!
//! The front radius is measured over the main body, which gains or loses an edge element now
//! and then: the radius jitters by about a millimetre between 10 ms samples with the mortar at
//! rest. A hold on every sample's speed (|Δr/Δt| < `speed` at each sample for `time`) restarts
//! at each jitter: by an estimate from the runs' mean-diameter series it cost the gap study 12 %
//! of its core-seconds. The range of the radius over the window is the same threshold on the
//! mean speed, blind to jitter that comes back.

use crate::math::Real;
use std::collections::VecDeque;

/// Arrest detector, fed one (time, front radius) sample at a time.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Arrest {
    /// Threshold speed \[m/s\].
    pub speed: Real,
    /// The window the front must stay still over \[s\].
    pub time: Real,
    /// The samples of the window, oldest first: (t, front radius).
    #[serde(default)]
    window: VecDeque<(Real, Real)>,
}

impl Arrest {
    /// A detector for a mean speed below `speed` \[m/s\] over `time` \[s\].
    pub fn new(speed: Real, time: Real) -> Self {
        Self {
            speed,
            time,
            window: VecDeque::new(),
        }
    }

    /// Feed a sample; true once the front radius has stayed within `speed · time` over the
    /// last `time` (the first `time` of samples only fills the window).
    pub fn sample(&mut self, t: Real, front_radius: Real) -> bool {
        let eps = 1e-9;
        self.window.push_back((t, front_radius));
        while self.window.len() >= 2 && self.window[1].0 <= t - self.time + eps {
            self.window.pop_front();
        }
        if t - self.window[0].0 < self.time - eps {
            return false;
        }
        let (lo, hi) = self
            .window
            .iter()
            .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), &(_, r)| {
                (lo.min(r), hi.max(r))
            });
        hi - lo < self.speed * self.time
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A front decelerating as v = 0.5 e^{-t/0.2} m/s, r = 0.1 (1 − e^{-t/0.2}) m, moves
    /// 0.1 e^{-t/0.2} (e^{1.5} − 1) over the last 0.3 s: below 5 mm/s × 0.3 s = 1.5 mm from
    /// t = 0.2 ln(0.1 (e^{1.5} − 1) / 0.0015) = 1.089 s (±one 10 ms sample).
    #[test]
    fn decelerating_front_arrests_when_its_mean_speed_falls_below() {
        let mut a = Arrest::new(0.005, 0.3);
        let mut at = None;
        for k in 1..500 {
            let t = k as Real * 0.01;
            if a.sample(t, 0.1 * (1.0 - (-t / 0.2f64).exp())) {
                at = Some(t);
                break;
            }
        }
        let at = at.expect("never arrested");
        let want = 0.2 * (0.1 * (1.5f64.exp() - 1.0) / 0.0015).ln();
        assert!((at - want).abs() < 0.011, "{at} against {want}");
    }

    /// A front at rest whose radius jitters by ±1 mm from sample to sample (an edge element
    /// joining and leaving the main body) has arrested after the window; one that creeps at
    /// 6 mm/s never does, and a pause shorter than the window does not end the test.
    #[test]
    fn jitter_that_comes_back_is_no_motion_and_a_creep_is() {
        let mut still = Arrest::new(0.005, 0.3);
        let mut creep = Arrest::new(0.005, 0.3);
        let mut at = None;
        for k in 0..200 {
            let t = k as Real * 0.01;
            let jitter = if k % 3 == 0 { 0.0007 } else { 0.0 };
            if still.sample(t, 0.1 + jitter) && at.is_none() {
                at = Some(t);
            }
            assert!(!creep.sample(t, 0.1 + 0.006 * t), "creep at {t} s");
        }
        assert!((at.unwrap() - 0.3).abs() < 0.011, "{at:?}");
        let mut a = Arrest::new(0.005, 0.3);
        for k in 0..20 {
            assert!(!a.sample(k as Real * 0.01, 0.1));
        }
        assert!(!a.sample(0.2, 0.11));
        assert!(!a.sample(0.45, 0.11));
        assert!(a.sample(0.55, 0.11));
    }
}
