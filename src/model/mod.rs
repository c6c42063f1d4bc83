//! The physics: elements, contact law, walls, neighbour search and the time step.
//!
//! Nothing here does I/O or knows about the command line, shared memory or recordings.
//! Extend it by adding a wall [`walls::Shape`] (geometry only) or a sub-model in [`law`]
//! (force only); the step in [`world`] composes them.

pub mod isa;
pub mod law;
pub mod neighbor;
pub mod params;
pub mod walls;
pub mod world;

pub use law::{evaluate, ContactOutcome};
pub use params::{ContactParams, MaterialParams, ShearDashpot, StiffnessReading};
pub use walls::{Shape, ShapeError, Wall, WallGeom};
pub use world::{
    auto_dt, Aabb, Body, Load, ModelError, StabilityLimits, StageTimes, ThreadTime, World,
    WorldParams, MAX_WALLS,
};

/// Run `f` on a worker thread of the current rayon pool (the global pool outside any
/// `install`); inside a pool, just call it.
///
/// A parallel pass started from a thread outside the pool hands its work to a worker and
/// sleeps until the work is done: a wake-up for each of the three passes of every step, and
/// between them the workers spin (`sched_yield`) on cores another run could use. A stepping
/// loop run through this pays one hand-off in all. The thread count, and so every result,
/// is the pool's as before.
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn on_pool_runs_on_a_worker_of_the_pool_in_use() {
        // Outside any pool: a worker of the global pool.
        assert!(super::on_pool(rayon::current_thread_index).is_some());
        // Inside one: that pool's worker, the calling thread itself.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let (outer, inner) = pool.install(|| {
            let outer = std::thread::current().id();
            (outer, super::on_pool(|| std::thread::current().id()))
        });
        assert_eq!(outer, inner);
    }
}
