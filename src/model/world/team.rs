//! Which thread runs which blocks: one contiguous run of blocks per thread of the pool, the
//! same run pass after pass, its ends moved a block at a time toward equal times.
//!
//! It replaced one block per task handed out by rayon as threads came free. On this machine's
//! two virtual cores a cache line takes 40–50 ns from one core to the other in some hours and
//! 200–230 ns in others, as the host places them (`scmflow bench` measures it,
//! [`crate::bench::core_round_trip_ns`]). Blocks that change threads from one pass to the next
//! carry their lines across each time; blocks that stay do not. With the runs kept, bench A and
//! B at two threads ran 1.03–1.07× faster at the far placement and 1.02× (B) at the near one,
//! and the kick-drift, whose blocks are alike, 1.2× shorter at the far placement
//! (docs/performance.md, "Where the host puts the two cores").
//!
//! Which thread runs a block changes no bit of the results: every block writes its own memory.

use super::SharedMut;

/// The runs of a pass's blocks, one per thread, and how long each took.
#[derive(Clone, Debug, Default)]
pub(crate) struct Team {
    /// Thread k runs blocks `cuts[k]..cuts[k + 1]`.
    cuts: Vec<usize>,
    /// Smoothed seconds of each run (what the cuts are balanced on).
    secs: Vec<f64>,
    /// Seconds each thread spent in its run, summed over the passes, and the passes' wall
    /// seconds (from the first run's start to the last one's end): their ratio is how well
    /// the threads were kept busy.
    pub busy_s: Vec<f64>,
    pub wall_s: f64,
}

/// Weight of the newest pass in the smoothed times.
const SMOOTH: f64 = 0.1;

impl Team {
    /// Run `f(b)` for each of `nblocks` blocks on the threads of the current pool (in block
    /// order on one thread).
    pub fn run<F: Fn(usize) + Sync>(&mut self, nblocks: usize, f: &F) {
        let t = self.plan(nblocks).len() - 1;
        if t == 1 {
            (0..nblocks).for_each(f);
            return;
        }
        if self.busy_s.len() != t {
            // Busy times of another thread count say nothing of this one.
            self.busy_s = vec![0.0; t];
            self.wall_s = 0.0;
        }
        let mut took = vec![0.0; t];
        let start = std::time::Instant::now();
        run_parts(&self.cuts, 0, f, SharedMut(took.as_mut_ptr()));
        self.wall_s += start.elapsed().as_secs_f64();
        for ((s, b), x) in self.secs.iter_mut().zip(&mut self.busy_s).zip(took.iter()) {
            *b += x;
            *s = if *s == 0.0 {
                *x
            } else {
                (1.0 - SMOOTH) * *s + SMOOTH * x
            };
        }
        balance(&mut self.cuts, &mut self.secs);
    }

    /// The runs the next [`Team::run`] of `nblocks` blocks gives the threads: thread k runs
    /// blocks `cuts[k]..cuts[k + 1]` (`[0, nblocks]` on one thread). A pass whose blocks
    /// write memory of later blocks reads its runs here first (the pair pass's reverse sums,
    /// `World::pair_pass`).
    pub fn plan(&mut self, nblocks: usize) -> &[usize] {
        let t = rayon::current_num_threads().min(nblocks).max(1);
        if self.cuts.len() != t + 1 || self.cuts[t] != nblocks {
            // A new thread count or block count (a rebuild removed elements): even runs.
            self.cuts = (0..=t).map(|k| k * nblocks / t).collect();
            self.secs = vec![0.0; t];
        }
        &self.cuts
    }
}

/// Move each cut by one block where that lowers the larger of its two runs' times, a block's
/// time taken as its run's mean (and the times moved with it, so that the next pass does not
/// move it again on the old figures).
fn balance(cuts: &mut [usize], secs: &mut [f64]) {
    for k in 1..secs.len() {
        let (a, b) = (secs[k - 1], secs[k]);
        let (na, nb) = (cuts[k] - cuts[k - 1], cuts[k + 1] - cuts[k]);
        if a > b && na > 1 {
            let c = a / na as f64;
            if b + c < a {
                cuts[k] -= 1;
                secs[k - 1] -= c;
                secs[k] += c;
            }
        } else if b > a && nb > 1 {
            let c = b / nb as f64;
            if a + c < b {
                cuts[k] += 1;
                secs[k - 1] += c;
                secs[k] -= c;
            }
        }
    }
}

/// Runs the runs of `cuts` (run `first` is the first of them), the first on the calling
/// thread and the others handed to `rayon::join`; writes each run's seconds into `out`.
fn run_parts<F: Fn(usize) + Sync>(cuts: &[usize], first: usize, f: &F, out: SharedMut<f64>) {
    match cuts.len() {
        0 | 1 => {}
        2 => {
            let t = std::time::Instant::now();
            (cuts[0]..cuts[1]).for_each(f);
            // SAFETY: each run writes its own slot.
            unsafe { *out.at(first) = t.elapsed().as_secs_f64() };
        }
        k => {
            let h = (k - 1) / 2;
            rayon::join(
                || run_parts(&cuts[..=h], first, f, out),
                || run_parts(&cuts[h..], first + h, f, out),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};

    #[test]
    fn every_block_runs_once_on_any_pool() {
        for threads in [1, 2, 3, 5] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for nblocks in [0, 1, 2, 3, 7, 19, 64] {
                let hits: Vec<AtomicU32> = (0..nblocks).map(|_| AtomicU32::new(0)).collect();
                let mut team = Team::default();
                pool.install(|| {
                    for _ in 0..4 {
                        team.run(nblocks, &|b| {
                            hits[b].fetch_add(1, Ordering::Relaxed);
                        });
                    }
                });
                for (b, h) in hits.iter().enumerate() {
                    assert_eq!(
                        h.load(Ordering::Relaxed),
                        4,
                        "block {b} of {nblocks}, {threads} threads"
                    );
                }
                let used = threads.min(nblocks).max(1);
                if used > 1 {
                    assert_eq!(team.busy_s.len(), used);
                    assert!(team.wall_s > 0.0);
                }
            }
        }
    }

    #[test]
    fn busy_times_start_again_on_another_thread_count() {
        let mut team = Team::default();
        for threads in [2, 3, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| team.run(8, &|_| {}));
            assert_eq!(team.busy_s.len(), threads);
            assert_eq!(team.cuts.len(), threads + 1);
        }
    }

    #[test]
    fn the_cuts_move_toward_equal_times_and_stay() {
        // Ten blocks; blocks 0..4 cost 3 each, the rest 1. From the cut at 5 (13 against 5)
        // it moves to 4 (12 | 6), then 3 (9 | 7), and stays: at 2 it would be 6 | 10.
        let cost = |b: usize| if b < 4 { 3.0 } else { 1.0 };
        let run_time = |r: std::ops::Range<usize>| r.map(cost).sum::<f64>();
        let mut cuts = vec![0, 5, 10];
        let mut secs = vec![run_time(0..5), run_time(5..10)];
        let mut seen = Vec::new();
        for _ in 0..10 {
            balance(&mut cuts, &mut secs);
            seen.push(cuts[1]);
            // The next pass measures the new runs exactly.
            secs = vec![run_time(cuts[0]..cuts[1]), run_time(cuts[1]..cuts[2])];
        }
        assert_eq!(seen[0], 4);
        assert_eq!(seen[1], 3);
        assert!(seen[2..].iter().all(|&c| c == 3), "{seen:?}");
        // Equal times: no move.
        let (mut c, mut s) = (vec![0, 2, 4], vec![1.0, 1.0]);
        balance(&mut c, &mut s);
        assert_eq!(c, vec![0, 2, 4]);
        // A run is never emptied.
        let (mut c, mut s) = (vec![0, 1, 4], vec![10.0, 0.1]);
        balance(&mut c, &mut s);
        assert_eq!(c, vec![0, 1, 4]);
    }
}
