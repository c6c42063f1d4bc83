//! Arrest of the flow front: the test has ended when the front speed stays below a threshold
//! for a stated time (the operator waits for the flow to stop, then measures).

use crate::math::Real;

/// Arrest detector, fed one (time, front speed) sample at a time.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Arrest {
    /// Threshold speed \[m/s\].
    pub speed: Real,
    /// How long the front must stay below it \[s\].
    pub time: Real,
    since: Option<Real>,
}

impl Arrest {
    /// A detector for `speed` \[m/s\] held for `time` \[s\].
    pub fn new(speed: Real, time: Real) -> Self {
        Self {
            speed,
            time,
            since: None,
        }
    }

    /// Feed a sample; true once the front has been slower than `speed` for `time`.
    pub fn sample(&mut self, t: Real, front_speed: Real) -> bool {
        if front_speed.abs() < self.speed {
            let since = *self.since.get_or_insert(t);
            t - since >= self.time
        } else {
            self.since = None;
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A front decelerating as v = 0.5 e^{-t/0.2} m/s falls below 5 mm/s at t = 0.2 ln 100
    /// = 0.921 s; with a 0.3 s hold the arrest is declared at 1.22 s (±one 10 ms sample).
    #[test]
    fn decelerating_front_arrests_after_the_hold() {
        let mut a = Arrest::new(0.005, 0.3);
        let mut t = 0.0;
        let mut at = None;
        while t < 5.0 {
            t += 0.01;
            if a.sample(t, 0.5 * (-t / 0.2f64).exp()) {
                at = Some(t);
                break;
            }
        }
        let at = at.expect("never arrested");
        assert!((at - (0.2 * 100f64.ln() + 0.3)).abs() < 0.011, "{at}");
    }

    /// A pause shorter than the hold does not end the test; motion resets the clock.
    #[test]
    fn short_pause_is_not_an_arrest() {
        let mut a = Arrest::new(0.005, 0.3);
        for k in 0..20 {
            assert!(!a.sample(k as Real * 0.01, 0.0));
        }
        assert!(!a.sample(0.2, 0.1));
        assert!(!a.sample(0.45, 0.0));
        assert!(a.sample(0.75, 0.0));
    }
}
