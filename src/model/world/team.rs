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

use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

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
    /// Where else the threads' time in the passes went, summed over the passes and the
    /// threads [s]: before a run started (`late_s`, the pass handed to the pool), after a run
    /// ended while another went on (`idle_s`, the imbalance), and after the last one ended
    /// until the pass returned (`tail_s`, for every thread: the hand-back). With the busy
    /// times and the waits inside the runs (`Team::run_two`'s) they make threads × `wall_s`
    /// ([`Team::thread_time`]).
    pub late_s: f64,
    pub idle_s: f64,
    pub tail_s: f64,
    /// Passes run on more than one thread since the timers were reset, and how many of them
    /// moved a cut afterwards (each move hands a block's lines to another thread).
    pub passes: u64,
    pub moves: u64,
}

/// Where the threads' time in one team's passes went, as shares of threads × the passes' wall
/// time (they add up to 1), and how often a cut moved.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ThreadTime {
    /// In their blocks.
    pub busy: f64,
    /// Inside a run, waiting for an earlier run's pairs (`Team::run_two`).
    pub waiting: f64,
    /// Before a run started: the hand-off of the pass to the pool's threads.
    pub late: f64,
    /// Through with a run while another went on: the imbalance of the cuts.
    pub idle: f64,
    /// After the last run until the pass returned: the hand-back.
    pub tail: f64,
    /// Passes after which a cut moved, over the passes.
    pub moves_per_pass: f64,
}

/// Weight of the newest pass in the smoothed times.
const SMOOTH: f64 = 0.1;

impl Team {
    /// Run `f(b)` for each of `nblocks` blocks on the threads of the current pool (in block
    /// order on one thread).
    pub fn run<F: Fn(usize) + Sync>(&mut self, nblocks: usize, f: &F) {
        if self.plan(nblocks).len() == 2 {
            (0..nblocks).for_each(f);
            return;
        }
        self.run_runs(nblocks, &|_, run: Range<usize>| {
            let t = Instant::now();
            run.for_each(f);
            t.elapsed().as_secs_f64()
        });
    }

    /// Two passes over the same runs of blocks with no barrier between them: each thread
    /// runs `first(b)` for each block of its run, then `second(b)` for each, except that a
    /// block marked in `waits` (one that `first` of an earlier thread's run may read or
    /// write, `World::pair_element_pass`) has its `second` made only after `first` has run
    /// on every block of every earlier run. On one thread: `first` on every block, then
    /// `second` on every block, in block order. Returns the seconds spent in `first` and in
    /// `second`, summed over the threads (waits excluded).
    ///
    /// The runs are balanced on the two passes' time together. A thread waiting runs other
    /// work of the pool meanwhile (`rayon::yield_now`), so runs handed out in any order
    /// finish: a run waits only on earlier ones, and the earliest unfinished one waits on
    /// none.
    pub fn run_two<F, G>(
        &mut self,
        nblocks: usize,
        first: &F,
        second: &G,
        waits: &[bool],
    ) -> [f64; 2]
    where
        F: Fn(usize) + Sync,
        G: Fn(usize) + Sync,
    {
        let cuts = self.plan(nblocks);
        if cuts.len() == 2 {
            let t = Instant::now();
            (0..nblocks).for_each(first);
            let t1 = Instant::now();
            (0..nblocks).for_each(second);
            return [(t1 - t).as_secs_f64(), t1.elapsed().as_secs_f64()];
        }
        let done: Vec<AtomicBool> = (1..cuts.len()).map(|_| AtomicBool::new(false)).collect();
        let parts: Vec<[AtomicU64; 2]> = (1..cuts.len()).map(|_| Default::default()).collect();
        self.run_runs(nblocks, &|k, run: Range<usize>| {
            let t0 = Instant::now();
            // Set when `first` is through, or unwinding from it: a panic reaches the caller
            // through the join, and no later run is left waiting for this one.
            let through = Through(&done[k]);
            run.clone().for_each(first);
            drop(through);
            let t1 = Instant::now();
            let mut later = false;
            for b in run.clone() {
                if waits[b] {
                    later = true;
                } else {
                    second(b);
                }
            }
            let t2 = Instant::now();
            if later {
                for d in &done[..k] {
                    while !d.load(Ordering::Acquire) {
                        if rayon::yield_now() != Some(rayon::Yield::Executed) {
                            std::hint::spin_loop();
                        }
                    }
                }
            }
            let t3 = Instant::now();
            if later {
                run.filter(|&b| waits[b]).for_each(second);
            }
            let (a, b) = (
                (t1 - t0).as_secs_f64(),
                (t2 - t1 + t3.elapsed()).as_secs_f64(),
            );
            parts[k][0].store(a.to_bits(), Ordering::Relaxed);
            parts[k][1].store(b.to_bits(), Ordering::Relaxed);
            a + b
        });
        let sum = |i: usize| {
            parts
                .iter()
                .map(|p| f64::from_bits(p[i].load(Ordering::Relaxed)))
                .sum()
        };
        [sum(0), sum(1)]
    }

    /// Run `body(k, run)` for each thread's run k of blocks (more than one), each returning
    /// the seconds it was busy; keep the busy times and move the cuts toward equal times.
    fn run_runs<B: Fn(usize, Range<usize>) -> f64 + Sync>(&mut self, nblocks: usize, body: &B) {
        let t = self.plan(nblocks).len() - 1;
        if self.busy_s.len() != t {
            // Busy times of another thread count say nothing of this one.
            self.reset_times();
            self.busy_s = vec![0.0; t];
        }
        // Each run's start and end [ns after `start`] and its busy seconds (as bits).
        let spans: Vec<[AtomicU64; 3]> = (0..t).map(|_| Default::default()).collect();
        let start = Instant::now();
        let timed = |k: usize, run: Range<usize>| {
            let from = start.elapsed().as_nanos() as u64;
            let busy = body(k, run);
            spans[k][0].store(from, Ordering::Relaxed);
            spans[k][1].store(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
            spans[k][2].store(busy.to_bits(), Ordering::Relaxed);
        };
        run_parts(&self.cuts, 0, self.spin_for(), &timed);
        let wall = start.elapsed().as_nanos() as u64;
        // Read after the join, which orders the runs' stores before it.
        let spans: Vec<[u64; 3]> = spans
            .iter()
            .map(|s| s.each_ref().map(|x| x.load(Ordering::Relaxed)))
            .collect();
        let took: Vec<f64> = spans.iter().map(|s| f64::from_bits(s[2])).collect();
        let last = spans.iter().map(|s| s[1]).max().unwrap_or(0).min(wall);
        self.wall_s += wall as f64 * 1e-9;
        self.late_s += spans.iter().map(|s| s[0] as f64 * 1e-9).sum::<f64>();
        self.idle_s += spans
            .iter()
            .map(|s| (last - s[1].min(last)) as f64 * 1e-9)
            .sum::<f64>();
        self.tail_s += t as f64 * (wall - last) as f64 * 1e-9;
        self.passes += 1;
        for ((s, b), x) in self.secs.iter_mut().zip(&mut self.busy_s).zip(took.iter()) {
            *b += x;
            *s = if *s == 0.0 {
                *x
            } else {
                (1.0 - SMOOTH) * *s + SMOOTH * x
            };
        }
        if balance(&mut self.cuts, &mut self.secs) {
            self.moves += 1;
        }
    }

    /// Zero the busy, wall and lost times and the counts of passes and moves (the cuts and
    /// their smoothed times stay).
    pub fn reset_times(&mut self) {
        self.busy_s.clear();
        self.wall_s = 0.0;
        self.late_s = 0.0;
        self.idle_s = 0.0;
        self.tail_s = 0.0;
        self.passes = 0;
        self.moves = 0;
    }

    /// Where the threads' time went since the times were reset; None before a pass on more
    /// than one thread.
    pub fn thread_time(&self) -> Option<ThreadTime> {
        let t = self.busy_s.len();
        if t < 2 || self.wall_s <= 0.0 {
            return None;
        }
        let all = t as f64 * self.wall_s;
        let busy = self.busy_s.iter().sum::<f64>() / all;
        let (late, idle, tail) = (self.late_s / all, self.idle_s / all, self.tail_s / all);
        Some(ThreadTime {
            busy,
            // What is left of each run's span besides its blocks (the timers' own reads
            // included, a few tens of nanoseconds a run).
            waiting: (1.0 - busy - late - idle - tail).max(0.0),
            late,
            idle,
            tail,
            moves_per_pass: self.moves as f64 / self.passes.max(1) as f64,
        })
    }

    /// How long the caller of a pass spins for the other runs at most ([`join_spinning`]):
    /// a quarter of the longest run's smoothed time, at least [`SPIN_LEAST`] and at most
    /// [`SPIN_MOST`]. That covers the imbalance left at the end of a pass (A's 5–15 µs of a
    /// ≈ 100 µs pass at two threads, B's ≈ 50 µs of ≈ 1.1 ms) and bounds what a thread the
    /// host has taken off its core costs before rayon's own wait, which gives the core up,
    /// takes over.
    fn spin_for(&self) -> Duration {
        let longest = self.secs.iter().copied().fold(0.0, f64::max);
        Duration::from_secs_f64(0.25 * longest).clamp(SPIN_LEAST, SPIN_MOST)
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

/// Sets its flag when dropped (`Team::run_two`, [`join_spinning`]).
struct Through<'a>(&'a AtomicBool);

impl Drop for Through<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Move each cut where that lowers the larger of its two runs' times, a block's time taken as
/// its run's mean (and the times moved with it, so that the next pass does not move it again
/// on the old figures); whether a cut moved.
///
/// A cut moves by one block where one block's move lowers the larger time, and by as many as
/// even the two times out where that is more ([`blocks_to_even`]), each thread at its own
/// pace. One block a pass was enough for A's 19 blocks, but not for a formwork-scale block:
/// C's 2,031 blocks at two threads, with the host's two cores at different speeds (one pinned
/// run of C went at 25 and 40 M particle-steps/s minutes apart), took hundreds of passes to
/// follow a change, and its threads stood idle for 4–17 % of their time (docs/performance.md,
/// "Formwork scale, and a cut that follows the host").
fn balance(cuts: &mut [usize], secs: &mut [f64]) -> bool {
    let mut moved = false;
    for k in 1..secs.len() {
        let (a, b) = (secs[k - 1], secs[k]);
        let (na, nb) = (cuts[k] - cuts[k - 1], cuts[k + 1] - cuts[k]);
        let (ca, cb) = (a / na as f64, b / nb as f64);
        if a > b && na > 1 && b + ca < a {
            let m = blocks_to_even(a - b, ca, cb, na);
            cuts[k] -= m;
            secs[k - 1] -= m as f64 * ca;
            secs[k] += m as f64 * cb;
            moved = true;
        } else if b > a && nb > 1 && a + cb < b {
            let m = blocks_to_even(b - a, cb, ca, nb);
            cuts[k] += m;
            secs[k - 1] += m as f64 * ca;
            secs[k] -= m as f64 * cb;
            moved = true;
        }
    }
    moved
}

/// How many blocks to move from a run of `n` blocks, `from` seconds each, to its neighbour,
/// whose blocks take `to` seconds each, to close the `gap` between their times: the whole
/// blocks that close it, each block taking its neighbour's time there (so that a thread the
/// host runs slower gets fewer, and the cut does not go past even), at least one and never
/// the run's last.
fn blocks_to_even(gap: f64, from: f64, to: f64, n: usize) -> usize {
    ((gap / (from + to)).floor() as usize).clamp(1, n - 1)
}

/// Runs the runs of `cuts` (run `first` is the first of them), the first on the calling
/// thread and the others handed to [`join_spinning`] (spinning for up to `spin`).
fn run_parts<B: Fn(usize, Range<usize>) + Sync>(
    cuts: &[usize],
    first: usize,
    spin: Duration,
    body: &B,
) {
    match cuts.len() {
        0 | 1 => {}
        2 => body(first, cuts[0]..cuts[1]),
        k => {
            let h = (k - 1) / 2;
            join_spinning(
                spin,
                || run_parts(&cuts[..=h], first, spin, body),
                || run_parts(&cuts[h..], first + h, spin, body),
            );
        }
    }
}

/// The shortest and the longest spin of [`Team::spin_for`].
const SPIN_LEAST: Duration = Duration::from_micros(50);
const SPIN_MOST: Duration = Duration::from_millis(2);

/// `rayon::join(a, b)`, except that where another thread took `b` and is still in it when `a`
/// is through, the caller spins on a flag that `b` sets when through (for up to `spin`)
/// before it waits inside rayon.
///
/// Rayon's waiting thread calls `sched_yield` between its looks for `b`'s latch, and the
/// system call, not the line's way from the other core, was what the hand-back of a pass
/// cost: at A on two threads with the cores near, 1.3–3.2 % of the threads' time in the
/// pair and element passes went to it, and 0.1–0.2 % with the spin. In-process alternation
/// of the two, the cores near: A's passes 1.018× faster (median of 28 runs, 0.994–1.070,
/// most where rayon's hand-back was dearest), B's 1.02× (12 runs, 0.992–1.037), C's 1.00–1.02×
/// (docs/performance.md, "The hand-back of a pass").
fn join_spinning<A: FnOnce() + Send, B: FnOnce() + Send>(spin: Duration, a: A, b: B) {
    // `b` started, and through (or unwinding: a panic reaches the caller through the
    // join), set by the same guard as `Team::run_two`'s runs.
    let (started, through) = (AtomicBool::new(false), AtomicBool::new(false));
    rayon::join(
        || {
            a();
            // Started and not through: on another thread. (Had this thread taken `b` up
            // while it waited inside `a`, `b` would be through; not started, it is this
            // thread's to run, and the join runs it.)
            if started.load(Ordering::Acquire) {
                let t = Instant::now();
                let mut looks = 0u32;
                while !through.load(Ordering::Acquire) {
                    std::hint::spin_loop();
                    looks = looks.wrapping_add(1);
                    if looks % 256 == 0 && t.elapsed() > spin {
                        break;
                    }
                }
            }
        },
        || {
            started.store(true, Ordering::Relaxed);
            let _through = Through(&through);
            b();
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};

    #[test]
    fn the_threads_time_adds_up_and_an_unbalanced_run_shows_as_idle() {
        // Two blocks on two threads (a run of one block cannot give one away): block 1 takes
        // 2 ms, block 0 nothing, so the first thread is idle for about half the threads'
        // time, whenever the second one starts.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let mut team = Team::default();
        assert_eq!(team.thread_time(), None);
        pool.install(|| {
            for _ in 0..5 {
                team.run(2, &|b| {
                    if b == 1 {
                        let t = Instant::now();
                        while t.elapsed().as_micros() < 2_000 {
                            std::hint::spin_loop();
                        }
                    }
                });
            }
        });
        let t = team.thread_time().unwrap();
        let sum = t.busy + t.waiting + t.late + t.idle + t.tail;
        assert!((sum - 1.0).abs() < 1e-9, "{t:?}");
        assert!(t.idle > 0.3 && t.busy < 0.7, "{t:?}");
        assert!(
            [t.waiting, t.late, t.tail].iter().all(|&x| x >= 0.0),
            "{t:?}"
        );
        assert_eq!((team.passes, team.moves, t.moves_per_pass), (5, 0, 0.0));
        team.reset_times();
        assert_eq!(team.thread_time(), None);
    }

    #[test]
    fn both_halves_of_a_spinning_join_run_once_whoever_takes_the_second() {
        // The second half short, long (past the spin, so that rayon's wait takes over) or
        // none, on pools where it is stolen, run by the caller, or either.
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for us in [0u64, 5, 3 * SPIN_LEAST.as_micros() as u64] {
                let (ran_a, ran_b) = (AtomicU32::new(0), AtomicU32::new(0));
                let seen = std::sync::Mutex::new(Vec::new());
                pool.install(|| {
                    for k in 0..40 {
                        join_spinning(
                            SPIN_LEAST,
                            || {
                                ran_a.fetch_add(1, Ordering::Relaxed);
                            },
                            || {
                                let t = Instant::now();
                                while t.elapsed().as_micros() < u128::from(us) {
                                    std::hint::spin_loop();
                                }
                                seen.lock().unwrap().push(k);
                                ran_b.fetch_add(1, Ordering::Relaxed);
                            },
                        );
                        // What the second half did is there when the join returns.
                        assert_eq!(seen.lock().unwrap().last(), Some(&k));
                    }
                });
                let counts = (ran_a.into_inner(), ran_b.into_inner());
                assert_eq!(counts, (40, 40), "{threads} threads, {us} µs");
            }
        }
    }

    #[test]
    fn a_panic_in_the_second_half_of_a_spinning_join_reaches_the_caller() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        for _ in 0..20 {
            let got = pool.install(|| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    join_spinning(SPIN_LEAST, || {}, || panic!("the second half fails"))
                }))
            });
            assert!(got.is_err());
        }
    }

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
    fn the_second_pass_of_a_waiting_block_follows_every_earlier_runs_first() {
        // A logical clock: each call takes the next tick. Every block's `second` must come
        // after its own `first`, and a waiting block's after the `first` of every block of
        // the runs before its own.
        for threads in [1, 2, 3, 5] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for nblocks in [1, 2, 7, 19, 64] {
                let clock = AtomicU64::new(1);
                let tick = || clock.fetch_add(1, Ordering::SeqCst);
                let firsts: Vec<AtomicU64> = (0..nblocks).map(|_| AtomicU64::new(0)).collect();
                let seconds: Vec<AtomicU64> = (0..nblocks).map(|_| AtomicU64::new(0)).collect();
                // Every third block waits, and the last.
                let waits: Vec<bool> = (0..nblocks)
                    .map(|b| b % 3 == 1 || b + 1 == nblocks)
                    .collect();
                let mut team = Team::default();
                for pass in 0..6 {
                    let cuts = team.plan(nblocks).to_vec();
                    pool.install(|| {
                        team.run_two(
                            nblocks,
                            &|b| {
                                // The earlier blocks slow, so that a later run would
                                // overtake them; and uneven, so that the cuts move.
                                if 2 * b < nblocks {
                                    std::thread::sleep(std::time::Duration::from_micros(
                                        50 + 20 * (b % 3) as u64,
                                    ));
                                }
                                assert_eq!(firsts[b].swap(tick(), Ordering::SeqCst), 0);
                            },
                            &|b| assert_eq!(seconds[b].swap(tick(), Ordering::SeqCst), 0),
                            &waits,
                        )
                    });
                    let run_of = |b: usize| cuts.partition_point(|&c| c <= b) - 1;
                    for c in 0..nblocks {
                        let s = seconds[c].swap(0, Ordering::SeqCst);
                        assert!(s > firsts[c].load(Ordering::SeqCst), "block {c}");
                        if waits[c] {
                            let start = cuts[run_of(c)];
                            for (b, f) in firsts[..start].iter().enumerate() {
                                assert!(
                                    s > f.load(Ordering::SeqCst),
                                    "{threads} threads, pass {pass}: block {c} before {b}'s first"
                                );
                            }
                        }
                    }
                    for f in &firsts {
                        assert_ne!(f.swap(0, Ordering::SeqCst), 0, "a first not run");
                    }
                }
            }
        }
    }

    #[test]
    fn a_panic_in_the_first_pass_reaches_the_caller_and_leaves_no_run_waiting() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let waits = vec![true; 8];
        let mut team = Team::default();
        let got = pool.install(|| {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                team.run_two(8, &|b| assert!(b != 1, "block 1 fails"), &|_| {}, &waits)
            }))
        });
        assert!(got.is_err());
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
        // Ten blocks; blocks 0..4 cost 3 each, the rest 1. From the cut at 5 (13 against 5,
        // blocks of 2.6 and 1 on average) it moves by the two blocks that close the gap of 8
        // to 3 (9 | 7), and stays: at 2 it would be 6 | 10.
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
        assert!(seen.iter().all(|&c| c == 3), "{seen:?}");
        // Equal times: no move.
        let (mut c, mut s) = (vec![0, 2, 4], vec![1.0, 1.0]);
        balance(&mut c, &mut s);
        assert_eq!(c, vec![0, 2, 4]);
        // A run is never emptied.
        let (mut c, mut s) = (vec![0, 1, 4], vec![10.0, 0.1]);
        balance(&mut c, &mut s);
        assert_eq!(c, vec![0, 1, 4]);
    }

    /// Two thousand like blocks, the first thread at half the second's speed: the cut goes
    /// from the even 1000 to where the times are even (667, a third of the blocks on the slow
    /// thread) within a few passes, not the 333 of one block a pass, and stays.
    #[test]
    fn a_cut_far_from_even_times_gets_there_in_a_few_passes() {
        let run_times = |cuts: &[usize]| vec![2.0 * cuts[1] as f64, (cuts[2] - cuts[1]) as f64];
        let mut cuts = vec![0, 1000, 2000];
        let mut seen = Vec::new();
        for _ in 0..40 {
            let mut secs = run_times(&cuts);
            balance(&mut cuts, &mut secs);
            seen.push(cuts[1]);
        }
        let settled = seen.iter().position(|c| c.abs_diff(667) <= 1).unwrap();
        assert!(settled <= 12, "{seen:?}");
        assert!(
            seen[settled..].iter().all(|c| c.abs_diff(667) <= 1),
            "{seen:?}"
        );
        // From far below even too, and never past it on the way.
        let mut cuts = vec![0, 100, 2000];
        for _ in 0..12 {
            let mut secs = run_times(&cuts);
            balance(&mut cuts, &mut secs);
            assert!(cuts[1] <= 667, "{cuts:?}");
        }
        assert!(cuts[1].abs_diff(667) <= 1, "{cuts:?}");
    }
}
