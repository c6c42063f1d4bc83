//! The sim-to-real gap diagnosis: one pipeline, from a lab file to a verdict, callable from
//! tests and other programs (the binary's `scmflow gap` only parses, calls and prints).
//!
//! | stage | module |
//! |---|---|
//! | lab data: tests, procedure, measured values with σ, series | [`lab`] |
//! | 1. calibrate the base model's f_s on the calibration tests | [`calibrate`] |
//! | 2. where the gap lies: residuals by test, quantity and flow phase, correlations | [`residuals`] |
//! | the observations the candidate stage scores (end values, series points) | [`observe`] |
//! | 3. which candidate effect, 4. how far the gap shrinks (left-out residuals before/after) | [`which`] (grids, fits and verdict in [`candidates`]) |
//! | the whole diagnosis, stage by stage | [`pipeline`] |
//! | report: `report.json`, `report.md`, charts | [`report`] |
//! | the blind benchmark on synthetic lab data | [`benchmark`] |
//!
//! The candidates are the effect library's (`crate::effects`). Every DEM run goes through a
//! [`crate::study::Runner`], cached and resumable. See `docs/gap.md`.

pub mod benchmark;
pub mod calibrate;
pub mod candidates;
pub mod catalogue;
pub mod lab;
pub mod observe;
pub mod pipeline;
pub mod report;
pub mod residuals;
pub mod which;

pub use pipeline::{diagnose, Diagnosis, Fidelity, Method, Options};

/// Why a diagnosis stopped.
#[derive(Debug, thiserror::Error)]
pub enum GapError {
    /// A run could not be made or its result is missing.
    #[error(transparent)]
    Study(#[from] crate::study::StudyError),
    /// The lab file was refused.
    #[error(transparent)]
    Lab(#[from] lab::LabError),
    /// A report file could not be written.
    #[error("{path}: {error}")]
    Io {
        /// The file or folder.
        path: std::path::PathBuf,
        /// The I/O error (in the message).
        error: std::io::Error,
    },
    /// A test has nothing the candidate stage can score.
    #[error("test `{test}` has no measured spread or funnel time")]
    NoPrimary {
        /// The test's id.
        test: String,
    },
    /// A candidate name not in the effect library.
    #[error("--candidates: unknown effect `{name}` (known: {known})")]
    UnknownCandidate {
        /// The name given.
        name: String,
        /// The library's names.
        known: String,
    },
    /// A run gives no value for an observation (it failed, or has no history).
    #[error("run {key} gives no {what}: {error:?}")]
    NoValue {
        /// The run's key.
        key: String,
        /// The observation.
        what: String,
        /// The run's error, if it failed.
        error: Option<String>,
    },
    /// The calibration cannot find f_s.
    #[error("calibration: {0}")]
    Calibration(String),
    /// The data cannot support a stage (too few tests for a leave-one-out fit, …).
    #[error("{0}")]
    Data(String),
}

impl GapError {
    fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> GapError + '_ {
        move |error| GapError::Io {
            path: path.to_path_buf(),
            error,
        }
    }
}
