//! Where the host put this process's cores, as the time a cache line takes from one thread to
//! another and back.
//!
//! On a virtual machine the cores a guest sees are placed by the host and moved by it. On the
//! two-core machine this project is measured on, the round trip was 75–110 ns in some minutes
//! and 360–500 ns in others (cores sharing a cache, or not), and bench A at two threads ran at
//! ≈ 39 or ≈ 48 ns per particle-step accordingly, while one thread ran the same in both. A
//! two-thread figure means little without the round trip it ran under, so `scmflow bench`
//! measures it before and after every run of more than one thread.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Round trips in one burst.
const TRIPS: u64 = 20_000;
/// Bursts; the figure is their median.
const BURSTS: usize = 5;
/// Longest a probe may take (a loaded machine, or one core): it then gives up.
const GIVE_UP: Duration = Duration::from_secs(2);

/// The median time \[ns\] of a round trip of one cache line between two threads spinning on it
/// (one writes, the other answers), or None on a machine with one core, or when the two could
/// not run at once (a loaded machine: a spinning thread then waits for the scheduler, and the
/// figure would say nothing of the caches).
pub fn core_round_trip_ns() -> Option<f64> {
    if crate::study::machine_cores() < 2 {
        return None;
    }
    // The line both threads write: 2k + 1 is a ping, 2k + 2 its answer.
    let line = CacheLine(AtomicU64::new(0));
    let stop = AtomicBool::new(false);
    let start = Instant::now();
    let mut bursts = Vec::with_capacity(BURSTS);
    std::thread::scope(|s| {
        s.spawn(|| {
            let mut next = 1;
            loop {
                let mut spins = 0u32;
                while line.0.load(Ordering::Acquire) != next {
                    spins = spins.wrapping_add(1);
                    if spins % 4096 == 0 && stop.load(Ordering::Relaxed) {
                        return;
                    }
                    std::hint::spin_loop();
                }
                line.0.store(next + 1, Ordering::Release);
                next += 2;
            }
        });
        let mut value = 0;
        'bursts: for _ in 0..BURSTS {
            let t = Instant::now();
            for _ in 0..TRIPS {
                line.0.store(value + 1, Ordering::Release);
                let mut spins = 0u32;
                while line.0.load(Ordering::Acquire) != value + 2 {
                    spins = spins.wrapping_add(1);
                    if spins % 4096 == 0 && start.elapsed() > GIVE_UP {
                        break 'bursts;
                    }
                    std::hint::spin_loop();
                }
                value += 2;
            }
            bursts.push(t.elapsed().as_secs_f64() * 1e9 / TRIPS as f64);
        }
        stop.store(true, Ordering::Relaxed);
    });
    (bursts.len() == BURSTS).then(|| super::median(bursts))
}

/// A round trip \[ns\] at or above which the two cores do not share a cache (on the machine
/// measured: 75–110 ns near, 360–500 ns far).
pub const FAR_ROUND_TRIP_NS: f64 = 250.0;

/// Where the cores stood during one or more runs of several threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// Every round trip below [`FAR_ROUND_TRIP_NS`]: the cores share a cache.
    Near,
    /// Every round trip at or above it.
    Far,
    /// Some of each: the host moved the cores during the runs.
    Moved,
}

impl Placement {
    /// Its name in a report.
    pub fn name(self) -> &'static str {
        match self {
            Placement::Near => "near",
            Placement::Far => "far",
            Placement::Moved => "moved",
        }
    }
}

/// The placement that runs ran under, from the round trips measured around them (before and
/// after each); None when there are none (one thread, or one core).
pub fn placement_of(round_trips: impl IntoIterator<Item = [f64; 2]>) -> Option<Placement> {
    let (mut near, mut far) = (false, false);
    for x in round_trips.into_iter().flatten() {
        if x >= FAR_ROUND_TRIP_NS {
            far = true;
        } else {
            near = true;
        }
    }
    match (near, far) {
        (false, false) => None,
        (true, false) => Some(Placement::Near),
        (false, true) => Some(Placement::Far),
        (true, true) => Some(Placement::Moved),
    }
}

/// An atomic alone on its cache line (no neighbour's writes on it).
#[repr(align(128))]
struct CacheLine(AtomicU64);

#[cfg(test)]
mod tests {
    use super::{placement_of, Placement};

    #[test]
    fn runs_are_near_far_or_moved_by_every_round_trip_around_them() {
        assert_eq!(placement_of([]), None);
        assert_eq!(placement_of([[92.0, 101.0]]), Some(Placement::Near));
        assert_eq!(
            placement_of([[455.0, 430.0], [448.0, 460.0]]),
            Some(Placement::Far)
        );
        // Moved during a run, or between two runs that are each steady.
        assert_eq!(placement_of([[451.0, 75.0]]), Some(Placement::Moved));
        assert_eq!(
            placement_of([[90.0, 95.0], [450.0, 455.0]]),
            Some(Placement::Moved)
        );
        // The threshold itself counts as far.
        assert_eq!(
            placement_of([[super::FAR_ROUND_TRIP_NS; 2]]),
            Some(Placement::Far)
        );
    }

    #[test]
    fn a_round_trip_is_a_positive_time_or_none() {
        // The figure depends on the machine; what holds everywhere is that it is a finite
        // positive time (or none, on one core).
        if let Some(ns) = super::core_round_trip_ns() {
            assert!(ns.is_finite() && ns > 0.0, "{ns}");
        }
    }
}
