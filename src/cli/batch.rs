//! Independent runs in parallel, with results cached on disk so a long study can be resumed:
//! a job whose result file exists (same scenario text) is not run again.

use scmflow::scenario::Scenario;
use scmflow::sim::RunOutcome;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// One run: a key (file name), a scenario (built-in or file) and `--set`s.
#[derive(Clone, Debug)]
pub struct Job {
    pub key: String,
    pub scenario: String,
    pub sets: Vec<String>,
}

/// A cached run of exactly this scenario under another key (the cache is content-addressed
/// in effect: `gap` reuses what `reproduce` ran).
fn same_configuration(dir: &Path, toml: &str) -> Option<Cached> {
    std::fs::read_dir(dir).ok()?.flatten().find_map(|e| {
        let t = std::fs::read_to_string(e.path()).ok()?;
        serde_json::from_str::<Cached>(&t)
            .ok()
            .filter(|c| c.scenario_toml == toml && c.revision == RESULTS_REVISION)
    })
}

/// Read the cached result of one job, if present (without running it).
pub fn read_cached(dir: &Path, key: &str) -> Option<Cached> {
    std::fs::read_to_string(path_of(dir, key))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
}

/// Revision of the engine's results: bumped whenever a change alters what a run computes
/// (a cached result of another revision is run again).
pub const RESULTS_REVISION: u32 = 2;

/// A cached result: the outcome, or the error of a run that failed (an honest result too).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cached {
    pub key: String,
    #[serde(default)]
    pub revision: u32,
    #[serde(default)]
    pub version: String,
    pub scenario_toml: String,
    pub outcome: Option<serde_json::Value>,
    pub error: Option<String>,
}

impl Cached {
    pub fn get(&self, field: &str) -> Option<&serde_json::Value> {
        self.outcome.as_ref().and_then(|o| o.get(field))
    }
    pub fn f64(&self, field: &str) -> Option<f64> {
        self.get(field).and_then(|v| v.as_f64())
    }
    pub fn spread(&self) -> Option<[f64; 2]> {
        let a = self.get("spread_mm")?.as_array()?;
        Some([a.first()?.as_f64()?, a.get(1)?.as_f64()?])
    }
}

fn path_of(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("{key}.json"))
}

/// Run the jobs with `workers` parallel runs of one thread each; results in `dir`.
pub fn run_all(jobs: &[Job], workers: usize, dir: &Path) -> anyhow::Result<Vec<Cached>> {
    run_all_threads(jobs, workers, 1, dir)
}

/// As [`run_all`] with `threads` threads per run (a sequential search uses every core).
pub fn run_all_threads(
    jobs: &[Job],
    workers: usize,
    threads: usize,
    dir: &Path,
) -> anyhow::Result<Vec<Cached>> {
    std::fs::create_dir_all(dir)?;
    // Validate every scenario first: a typo fails before hours of work.
    let scenarios: Vec<Scenario> = jobs
        .iter()
        .map(|j| {
            super::run::load(&j.scenario, &j.sets)
                .map_err(|e| anyhow::anyhow!("job `{}`: {e}", j.key))
        })
        .collect::<Result<_, _>>()?;
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Cached>>> = Mutex::new(vec![None; jobs.len()]);
    let start = Instant::now();
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..workers.max(1) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                if k >= jobs.len() {
                    break;
                }
                let job = &jobs[k];
                let sc = &scenarios[k];
                let toml = sc.to_toml();
                let p = path_of(dir, &job.key);
                let cached = std::fs::read_to_string(&p)
                    .ok()
                    .and_then(|t| serde_json::from_str::<Cached>(&t).ok())
                    .filter(|c| c.scenario_toml == toml && c.revision == RESULTS_REVISION)
                    .or_else(|| same_configuration(dir, &toml));
                let c = match cached {
                    Some(c) => {
                        eprintln!(
                            "  [{:>3}/{total}] {:<28} cached",
                            done.load(Ordering::SeqCst) + 1,
                            job.key
                        );
                        c
                    }
                    None => {
                        eprintln!(
                            "  [start] {:<28} ({:.0} s elapsed)",
                            job.key,
                            start.elapsed().as_secs_f64()
                        );
                        let t0 = Instant::now();
                        let pool = rayon::ThreadPoolBuilder::new()
                            .num_threads(threads.max(1))
                            .build()
                            .expect("a pool");
                        let r: Result<RunOutcome, String> = pool.install(|| {
                            scmflow::cosim::run_scenario(sc).map_err(|e| e.to_string())
                        });
                        let c = Cached {
                            key: job.key.clone(),
                            revision: RESULTS_REVISION,
                            version: env!("CARGO_PKG_VERSION").to_string(),
                            scenario_toml: toml,
                            outcome: r
                                .as_ref()
                                .ok()
                                .map(|o| serde_json::to_value(o).expect("serialises")),
                            error: r.err(),
                        };
                        if let Ok(text) = serde_json::to_string_pretty(&c) {
                            let _ = std::fs::write(&p, text);
                        }
                        eprintln!(
                            "  [{:>3}/{total}] {:<28} {} in {:.0} s",
                            done.load(Ordering::SeqCst) + 1,
                            job.key,
                            match (&c.error, c.spread(), c.f64("funnel_time_s")) {
                                (Some(e), _, _) => format!("FAILED: {e}"),
                                (_, Some([a, b]), _) => format!("spread {a:.0} x {b:.0} mm"),
                                (_, _, Some(t)) => format!("funnel t = {t:.2} s"),
                                _ => "done".into(),
                            },
                            t0.elapsed().as_secs_f64()
                        );
                        c
                    }
                };
                done.fetch_add(1, Ordering::SeqCst);
                results.lock().expect("not poisoned")[k] = Some(c);
            });
        }
    });
    Ok(results
        .into_inner()
        .expect("not poisoned")
        .into_iter()
        .map(|c| c.expect("every job ran"))
        .collect())
}
