//! The pool's second thread kept in one job for a batch of steps ([`World::steps`]): a pass's
//! second run is posted to it and taken up within a cache line's way, instead of being handed
//! over by `rayon::join` to a thread that looks for work between `sched_yield`s.
//!
//! Only for a pool of two threads and passes of two runs; anything else goes through
//! `rayon::join` as before. Which thread runs a run changes no bit.

use std::cell::Cell;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::Mutex;

/// A pass's second run as posted: the body (its lifetime erased; the poster waits until the
/// run is through before the body's frame ends) and the run.
type Body = *const (dyn Fn(usize, Range<usize>) + Sync);

/// Nothing posted, a run posted, taken by the helper, through.
const IDLE: u8 = 0;
const POSTED: u8 = 1;
const TAKEN: u8 = 2;
const THROUGH: u8 = 3;

/// One batch's helper and its mailbox.
pub(crate) struct Crew {
    state: AtomicU8,
    /// Set when the helper serves (it runs on another thread than the poster's).
    serving: AtomicBool,
    closed: AtomicBool,
    work: Mutex<Option<(SendBody, usize, Range<usize>)>>,
    panic: Mutex<Option<Box<dyn std::any::Any + Send>>>,
    /// The poster's thread in the pool.
    poster: Option<usize>,
}

struct SendBody(Body);
// SAFETY: the body is `Sync`, and the poster keeps it alive until the run is through.
unsafe impl Send for SendBody {}

thread_local! {
    /// The crew of the batch this thread is stepping, if any.
    static CREW: Cell<*const Crew> = const { Cell::new(std::ptr::null()) };
}

impl Crew {
    fn new() -> Self {
        Crew {
            state: AtomicU8::new(IDLE),
            serving: AtomicBool::new(false),
            closed: AtomicBool::new(false),
            work: Mutex::new(None),
            panic: Mutex::new(None),
            poster: rayon::current_thread_index(),
        }
    }

    /// The helper's loop: take each posted run, run it, say it is through; between runs, run
    /// the pool's other work (the rebuild's parallel parts) or spin, until the batch closes.
    fn serve(&self) {
        if rayon::current_thread_index() == self.poster {
            // Taken up by the poster's own thread while it waited inside the batch: serving
            // here would wait on itself. The passes stay with the poster.
            return;
        }
        self.serving.store(true, Ordering::Release);
        loop {
            if self.state.load(Ordering::Acquire) == POSTED
                && self
                    .state
                    .compare_exchange(POSTED, TAKEN, Ordering::Acquire, Ordering::Relaxed)
                    .is_ok()
            {
                let (body, k, run) = self.work.lock().unwrap().take().expect("a posted run");
                // SAFETY: the poster waits for THROUGH before the body's frame ends.
                let body = unsafe { &*body.0 };
                if let Err(e) =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| body(k, run)))
                {
                    *self.panic.lock().unwrap() = Some(e);
                }
                self.state.store(THROUGH, Ordering::Release);
                continue;
            }
            if self.closed.load(Ordering::Acquire) {
                self.serving.store(false, Ordering::Release);
                return;
            }
            // Mostly pause: on a host whose two threads share a core, the caller's serial
            // work between passes runs beside this loop. Now and then, the pool's other work.
            let mut looks = 0;
            while looks < 64
                && self.state.load(Ordering::Relaxed) != POSTED
                && !self.closed.load(Ordering::Relaxed)
            {
                std::hint::spin_loop();
                looks += 1;
            }
            if looks == 64 {
                rayon::yield_now();
            }
        }
    }
}

/// Run `steps` (a batch of steps) with the pool's other thread as its crew, where the pool
/// has two threads; otherwise just run it.
pub(crate) fn with_crew<R: Send>(steps: impl FnOnce() -> R + Send) -> R {
    if rayon::current_num_threads() != 2 || rayon::current_thread_index().is_none() {
        return steps();
    }
    let crew = Crew::new();
    let (r, ()) = rayon::join(
        || {
            struct Close<'a>(&'a Crew, *const Crew);
            impl Drop for Close<'_> {
                fn drop(&mut self) {
                    CREW.with(|c| c.set(self.1));
                    self.0.closed.store(true, Ordering::Release);
                }
            }
            let before = CREW.with(|c| c.replace(&crew));
            let _close = Close(&crew, before);
            steps()
        },
        || crew.serve(),
    );
    r
}

/// Run the two runs of `cuts` (run `first` is the first), the first on this thread and the
/// second by this batch's crew; false (nothing run) where there is no crew serving.
pub(crate) fn run_two_parts<B: Fn(usize, Range<usize>) + Sync>(
    cuts: &[usize],
    first: usize,
    body: &B,
) -> bool {
    let crew = CREW.with(|c| c.get());
    if crew.is_null() || cuts.len() != 3 {
        return false;
    }
    // SAFETY: set by `with_crew` on this thread for the batch's lifetime.
    let crew = unsafe { &*crew };
    if !crew.serving.load(Ordering::Acquire) {
        return false;
    }
    let dynbody: &(dyn Fn(usize, Range<usize>) + Sync) = body;
    // SAFETY (lifetime erased): this function returns only once the helper is through with
    // the run or never took it.
    let erased: Body = unsafe { std::mem::transmute(dynbody as *const _) };
    *crew.work.lock().unwrap() = Some((SendBody(erased), first + 1, cuts[1]..cuts[2]));
    crew.state.store(POSTED, Ordering::Release);
    let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        body(first, cuts[0]..cuts[1])
    }));
    // Take the run back if the helper has not (it stopped serving, or never looked).
    if crew
        .state
        .compare_exchange(POSTED, IDLE, Ordering::Acquire, Ordering::Relaxed)
        .is_ok()
    {
        let (_, k, run) = crew.work.lock().unwrap().take().expect("the posted run");
        if mine.is_ok() {
            body(k, run);
        }
    } else {
        while crew.state.load(Ordering::Acquire) != THROUGH {
            std::hint::spin_loop();
        }
        crew.state.store(IDLE, Ordering::Relaxed);
    }
    if let Err(e) = mine {
        std::panic::resume_unwind(e);
    }
    if let Some(e) = crew.panic.lock().unwrap().take() {
        std::panic::resume_unwind(e);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::super::team::Team;
    use super::*;
    use std::sync::atomic::AtomicU32;
    use std::time::{Duration, Instant};

    /// Spin for `us` microseconds.
    fn work(us: u64) {
        let t = Instant::now();
        while t.elapsed() < Duration::from_micros(us) {
            std::hint::spin_loop();
        }
    }

    #[test]
    fn a_crew_runs_every_block_once_and_takes_the_second_run() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let counts: Vec<AtomicU32> = (0..8).map(|_| AtomicU32::new(0)).collect();
        let (mut passes, mut served) = (0u32, false);
        let deadline = Instant::now() + Duration::from_secs(20);
        pool.install(|| {
            let mut team = Team::default();
            let me = rayon::current_thread_index();
            // Batches until the helper has taken a run (at once on an idle machine; the
            // deadline only bounds a machine that starves the pool's second thread).
            while !served && Instant::now() < deadline {
                with_crew(|| {
                    for _ in 0..50 {
                        let other = AtomicBool::new(false);
                        team.run(8, &|b| {
                            counts[b].fetch_add(1, Ordering::Relaxed);
                            if rayon::current_thread_index() != me {
                                other.store(true, Ordering::Relaxed);
                            }
                            work(20);
                        });
                        passes += 1;
                        served |= other.into_inner();
                    }
                });
            }
        });
        assert!(served, "the crew never took a run in {passes} passes");
        for c in &counts {
            assert_eq!(c.load(Ordering::Relaxed), passes);
        }
    }

    #[test]
    fn a_panic_on_either_side_of_a_crewed_pass_reaches_the_caller() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        for failing in [0usize, 7] {
            let got = pool.install(|| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    with_crew(|| {
                        let mut team = Team::default();
                        for _ in 0..20 {
                            team.run(8, &|b| {
                                work(20);
                                assert!(b != failing, "block {b} fails");
                            });
                        }
                    })
                }))
            });
            assert!(got.is_err(), "block {failing}'s panic was lost");
            // The pool is whole afterwards: a crewed batch still runs every block.
            let n = AtomicU32::new(0);
            pool.install(|| {
                with_crew(|| {
                    Team::default().run(8, &|_| {
                        n.fetch_add(1, Ordering::Relaxed);
                    })
                })
            });
            assert_eq!(n.into_inner(), 8);
        }
    }

    #[test]
    fn without_two_threads_a_batch_runs_as_it_is() {
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let n = AtomicU32::new(0);
            pool.install(|| {
                with_crew(|| {
                    assert!(CREW.with(|c| c.get()).is_null());
                    Team::default().run(8, &|_| {
                        n.fetch_add(1, Ordering::Relaxed);
                    })
                })
            });
            assert_eq!(n.into_inner(), 8);
        }
        // Outside any pool too.
        assert_eq!(with_crew(|| 5), 5);
    }
}
