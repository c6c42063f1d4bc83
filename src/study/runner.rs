//! Running a batch of jobs: parallel workers, threads per run, the cache, progress.

use super::{Cache, Cached, Job, StudyError, RESULTS_REVISION};
use crate::scenario::Scenario;
use crate::sim::RunOutcome;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// What a study reports as it goes; every method has a no-op default. `done` counts the jobs
/// finished before this one (so the first is 0), `total` the batch.
pub trait Progress: Sync {
    /// A job's result came from the cache.
    fn cached(&self, _done: usize, _total: usize, _key: &str) {}
    /// A job started running, `elapsed` seconds after the batch began.
    fn started(&self, _key: &str, _elapsed: f64) {}
    /// A job finished running in `seconds`.
    fn finished(&self, _done: usize, _total: usize, _result: &Cached, _seconds: f64) {}
    /// The same with an estimate of the batch's wall time left \[s\] (`None` before any run
    /// has finished). The default reports it through [`Progress::finished`] alone.
    fn finished_eta(
        &self,
        done: usize,
        total: usize,
        result: &Cached,
        seconds: f64,
        _remaining: Option<f64>,
    ) {
        self.finished(done, total, result, seconds);
    }
    /// A study's own line (a stage begins, a calibration trial, a warning).
    fn note(&self, _line: &str) {}
}

/// Reports nothing.
pub struct Quiet;
impl Progress for Quiet {}

/// Cores this process may use (`std::thread::available_parallelism`, 1 when unknown).
pub fn machine_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs batches of jobs with results cached in one folder.
///
/// Scheduling: the jobs that must run start longest first (by the configuration's estimate
/// of elements × steps, [`crate::scenario::ScenarioConfig::estimate`]), so that one long run
/// does not start last and leave the other cores idle while it finishes; each run gets
/// `threads` threads, and a run that starts when no job is left in the queue also takes the
/// cores no other run holds (never more threads in all than `cores`). Results come back in
/// job order, and since a run's bytes do not depend on its thread count, the schedule
/// changes no result.
pub struct Runner<'a> {
    cache: Cache,
    /// Runs at once.
    pub workers: usize,
    /// Threads per run (each run gets its own pool).
    pub threads: usize,
    /// Cores the batch may occupy ([`machine_cores`] by default).
    pub cores: usize,
    /// Never run: a job not in the cache is an error (a re-analysis that must not compute).
    pub offline: bool,
    /// Plan instead of run: jobs not in the cache are written to this folder as a manifest
    /// and a Slurm job array ([`super::plan`]), and the batch stops with
    /// [`StudyError::Planned`].
    pub plan: Option<std::path::PathBuf>,
    /// Where the batch reports.
    pub progress: &'a dyn Progress,
    /// Keys of every job asked of this runner (run or cached).
    seen: Mutex<std::collections::BTreeSet<String>>,
}

impl<'a> Runner<'a> {
    /// `workers` runs at once of one thread each, cached in `dir`.
    pub fn new(dir: &Path, workers: usize, progress: &'a dyn Progress) -> Runner<'a> {
        Runner {
            cache: Cache::new(dir),
            workers: workers.max(1),
            threads: 1,
            cores: machine_cores(),
            offline: false,
            plan: None,
            progress,
            seen: Mutex::default(),
        }
    }

    /// How many distinct jobs (by key) this runner has been asked for, run or from the cache:
    /// the DEM runs a study used, shared ones counted once.
    pub fn jobs_seen(&self) -> usize {
        self.seen.lock().expect("not poisoned").len()
    }

    /// The same with `threads` threads per run (a sequential search uses every core).
    pub fn with_threads(mut self, threads: usize) -> Runner<'a> {
        self.threads = threads.max(1);
        self
    }

    /// Its cache.
    pub fn cache(&self) -> &Cache {
        &self.cache
    }

    /// Run the jobs (those not cached) and return every result in job order. Every scenario
    /// is loaded and validated first: a typo fails before hours of work. A run that fails is
    /// a result too (its error is cached).
    pub fn run(&self, jobs: &[Job]) -> Result<Vec<Cached>, StudyError> {
        self.seen
            .lock()
            .expect("not poisoned")
            .extend(jobs.iter().map(|j| j.key.clone()));
        let scenarios: Vec<Scenario> = jobs
            .iter()
            .map(|j| {
                j.scenario().map_err(|error| StudyError::Scenario {
                    key: j.key.clone(),
                    error,
                })
            })
            .collect::<Result<_, _>>()?;
        if let Some(dir) = &self.plan {
            let missing: Vec<(String, String)> = jobs
                .iter()
                .zip(&scenarios)
                .filter_map(|(j, sc)| {
                    let toml = sc.to_toml();
                    self.cache
                        .lookup(&j.key, &toml)
                        .is_none()
                        .then(|| (j.key.clone(), toml))
                })
                .collect();
            if !missing.is_empty() {
                super::plan::write(dir, self.cache.dir(), &missing)?;
                return Err(StudyError::Planned {
                    runs: missing.len(),
                    dir: dir.clone(),
                });
            }
        }
        // Longest first; ties keep job order (the order is a pure function of the jobs).
        let cost: Vec<u64> = scenarios
            .iter()
            .map(|sc| {
                let e = sc.config().estimate();
                e.elements.saturating_mul(e.steps)
            })
            .collect();
        let order = longest_first(&cost);
        let next = AtomicUsize::new(0);
        let busy = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<Result<Cached, StudyError>>>> =
            Mutex::new((0..jobs.len()).map(|_| None).collect());
        let total = jobs.len();
        let batch = Batch {
            done: AtomicUsize::new(0),
            total,
            start: Instant::now(),
            eta: Mutex::new(Eta {
                left_cost: cost.iter().sum(),
                ..Eta::default()
            }),
        };
        std::thread::scope(|s| {
            for _ in 0..self.workers.min(total.max(1)) {
                s.spawn(|| loop {
                    let at = next.fetch_add(1, Ordering::SeqCst);
                    if at >= total {
                        break;
                    }
                    let k = order[at];
                    let slot = Slot::reserve(&busy, self.threads, at + 1 == total);
                    let r = self.one(&jobs[k], &scenarios[k], cost[k], &batch, slot);
                    batch.done.fetch_add(1, Ordering::SeqCst);
                    results.lock().expect("not poisoned")[k] = Some(r);
                });
            }
        });
        results
            .into_inner()
            .expect("not poisoned")
            .into_iter()
            .map(|c| c.expect("every job ran"))
            .collect()
    }

    fn one(
        &self,
        job: &Job,
        sc: &Scenario,
        cost: u64,
        batch: &Batch,
        mut slot: Slot<'_>,
    ) -> Result<Cached, StudyError> {
        let (done, total, eta) = (&batch.done, batch.total, &batch.eta);
        let toml = sc.to_toml();
        if let Some(c) = self.cache.lookup(&job.key, &toml) {
            eta.lock().expect("not poisoned").left_cost -= cost;
            self.progress
                .cached(done.load(Ordering::SeqCst), total, &job.key);
            return Ok(c);
        }
        if self.offline {
            return Err(StudyError::NotCached {
                key: job.key.clone(),
                dir: self.cache.dir().to_path_buf(),
            });
        }
        self.progress
            .started(&job.key, batch.start.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let threads = slot.take(self.cores);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        let r: Result<RunOutcome, crate::cosim::FmiError> =
            pool.install(|| crate::cosim::run_scenario(sc));
        drop(slot);
        let (outcome, error) = match r {
            Ok(o) => (Some(o), None),
            Err(e) => (None, Some(e.to_string())),
        };
        let c = Cached {
            key: job.key.clone(),
            revision: RESULTS_REVISION,
            version: env!("CARGO_PKG_VERSION").to_string(),
            scenario_toml: toml,
            outcome,
            error,
        };
        self.cache.write(&c)?;
        let seconds = t0.elapsed().as_secs_f64();
        let remaining = {
            let mut e = eta.lock().expect("not poisoned");
            e.left_cost -= cost;
            e.done_cost += cost;
            e.done_core_s += seconds * threads as f64;
            e.remaining((self.workers * self.threads).min(self.cores).max(1))
        };
        self.progress
            .finished_eta(done.load(Ordering::SeqCst), total, &c, seconds, remaining);
        Ok(c)
    }
}

/// What the workers of one batch share.
struct Batch {
    /// Jobs finished (run or from the cache).
    done: AtomicUsize,
    total: usize,
    start: Instant,
    eta: Mutex<Eta>,
}

/// What a batch knows of its own pace: the estimated cost (elements × steps) of the runs
/// finished and of those left (running ones included), and the core-seconds the finished
/// ones took.
#[derive(Default)]
struct Eta {
    done_cost: u64,
    done_core_s: f64,
    left_cost: u64,
}

impl Eta {
    /// Wall seconds left on `parallel` cores at the pace of the finished runs. The runs in
    /// progress count as not begun, so the estimate errs long; `None` before a run finished.
    fn remaining(&self, parallel: usize) -> Option<f64> {
        if self.done_cost == 0 || self.done_core_s <= 0.0 {
            return None;
        }
        let core_s_per_cost = self.done_core_s / self.done_cost as f64;
        Some(self.left_cost as f64 * core_s_per_cost / parallel.max(1) as f64)
    }
}

/// Job indices by decreasing cost; equal costs keep their order.
fn longest_first(cost: &[u64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..cost.len()).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(cost[k]));
    order
}

/// A run's claim on the batch's cores: `per_run` threads reserved when the job is dispatched
/// (before its cache lookup, so that two jobs starting together both count), grown by
/// [`Slot::take`] for the last run of a batch, released when dropped.
struct Slot<'a> {
    busy: &'a AtomicUsize,
    held: usize,
    /// No job is queued behind this one.
    last: bool,
}

impl<'a> Slot<'a> {
    fn reserve(busy: &'a AtomicUsize, per_run: usize, last: bool) -> Slot<'a> {
        busy.fetch_add(per_run, Ordering::SeqCst);
        Slot {
            busy,
            held: per_run,
            last,
        }
    }

    /// Threads of a run holding `held` of the `busy` threads out of `cores`: the last run
    /// also takes the idle cores.
    fn threads(held: usize, cores: usize, busy: usize, last: bool) -> usize {
        if last {
            held + cores.saturating_sub(busy)
        } else {
            held
        }
    }

    /// The run's threads, growing the claim to them.
    fn take(&mut self, cores: usize) -> usize {
        let busy = self.busy.load(Ordering::SeqCst);
        let n = Self::threads(self.held, cores, busy, self.last);
        self.busy.fetch_add(n - self.held, Ordering::SeqCst);
        self.held = n;
        n
    }
}

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        self.busy.fetch_sub(self.held, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Time left: the cost left at the finished runs' core-seconds per unit of cost, shared
    /// by the cores; nothing to say before a run finished.
    #[test]
    fn the_time_left_follows_the_pace_of_the_finished_runs() {
        let mut e = Eta {
            left_cost: 1000,
            ..Eta::default()
        };
        assert_eq!(e.remaining(2), None);
        // 200 units took 40 core-seconds: 0.2 s per unit; 800 left on 2 cores = 80 s.
        e.done_cost = 200;
        e.done_core_s = 40.0;
        e.left_cost = 800;
        assert_eq!(e.remaining(2), Some(80.0));
        assert_eq!(e.remaining(1), Some(160.0));
        e.left_cost = 0;
        assert_eq!(e.remaining(2), Some(0.0));
    }

    #[test]
    fn longest_runs_start_first() {
        assert_eq!(longest_first(&[5, 90, 5, 40]), vec![1, 3, 0, 2]);
        assert!(longest_first(&[]).is_empty());
    }

    /// The last run of a batch takes the idle cores; the others keep their share; the total
    /// never exceeds the cores, also when a job was dispatched but has not started yet.
    #[test]
    fn the_last_run_takes_the_idle_cores() {
        // (held, cores, busy including the run's own reservation, last)
        assert_eq!(Slot::threads(1, 2, 1, true), 2);
        assert_eq!(Slot::threads(1, 2, 2, true), 1);
        assert_eq!(Slot::threads(1, 8, 4, true), 5);
        assert_eq!(Slot::threads(1, 8, 4, false), 1);
        // A sequential search that asked for every core keeps them.
        assert_eq!(Slot::threads(4, 4, 4, false), 4);
        assert_eq!(Slot::threads(2, 2, 4, true), 2);
        let busy = AtomicUsize::new(0);
        {
            // Another job is dispatched (reserved) before the last one takes its threads.
            let _other = Slot::reserve(&busy, 1, false);
            let mut last = Slot::reserve(&busy, 1, true);
            assert_eq!(last.take(2), 1);
            assert_eq!(busy.load(Ordering::SeqCst), 2);
        }
        assert_eq!(busy.load(Ordering::SeqCst), 0);
        let mut alone = Slot::reserve(&busy, 1, true);
        assert_eq!(alone.take(2), 2);
        drop(alone);
        assert_eq!(busy.load(Ordering::SeqCst), 0);
    }
}
