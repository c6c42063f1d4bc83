//! Studies: many independent DEM runs of typed jobs, run in parallel and cached on disk so a
//! long study resumes where it stopped.
//!
//! A [`Job`] names a scenario (built-in or file) and a list of typed [`Override`]s (f_s, h, the
//! fill's seed, any scenario value such as an effect's parameter); nothing travels as
//! `"f_s=93"` text. A [`Runner`] runs a batch of jobs with a number of parallel workers and
//! threads per run, and keeps every result ([`Cached`]: the typed [`RunOutcome`] or the
//! error of a run that failed) in its folder: a job whose result is there (same scenario, same
//! results revision) is not run again, and a configuration already run under another key is
//! reused. What a batch does is reported to a [`Progress`]; the library prints nothing.
//!
//! A study too big for one machine runs on a cluster unchanged: with a runner's `plan` set,
//! each batch of runs that is not cached is written as a manifest and a Slurm job array
//! ([`plan`]) instead of run, and the study, run again, goes on from the cache.
//!
//! Every study of the crate (the gap diagnosis and its benchmark, the reproduction, the
//! calibration, the sweeps) runs through this module.
//!
//! [`RunOutcome`]: crate::sim::RunOutcome

mod cache;
mod job;
pub mod plan;
mod runner;

pub use cache::{Cache, Cached, RESULTS_REVISION};
pub use job::{Job, Override};
pub use runner::{machine_cores, Progress, Quiet, Runner};

/// Errors of a study's runs.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A job's scenario or an override does not load or validate.
    #[error("job `{key}`: {error}")]
    Scenario {
        /// The job's key.
        key: String,
        /// What is wrong with it (in the message, so not also a `source()`).
        error: crate::scenario::ScenarioError,
    },
    /// The cache folder cannot be made or written.
    #[error("run cache `{path}`: {error}")]
    Io {
        /// The folder or file.
        path: std::path::PathBuf,
        /// The I/O error (in the message).
        error: std::io::Error,
    },
    /// A run's result is needed and the run failed (its error is cached too).
    #[error("run `{key}` failed: {message}")]
    Failed {
        /// The job's key.
        key: String,
        /// The run's error.
        message: String,
    },
    /// A runner that plans (`plan`) met jobs that are not in its cache: it wrote them as a
    /// manifest and a Slurm job array instead of running them.
    #[error(
        "planned {runs} run(s) in {}: submit `sbatch {}` (or run `scmflow job {} --index K` \
         for K = 0..{}), then run this command again; it goes on from the cache",
        dir.display(),
        dir.join("study.slurm").display(),
        dir.join("manifest.tsv").display(),
        runs.saturating_sub(1)
    )]
    Planned {
        /// Runs written to the manifest.
        runs: usize,
        /// The plan folder.
        dir: std::path::PathBuf,
    },
    /// A manifest line that cannot be read.
    #[error("{path}: {message}")]
    Manifest {
        /// The manifest.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A runner that may not run (`offline`) met a job that is not in its cache.
    #[error("run `{key}` is not in the cache {dir} (offline re-analysis)")]
    NotCached {
        /// The job's key.
        key: String,
        /// The cache folder.
        dir: std::path::PathBuf,
    },
}
