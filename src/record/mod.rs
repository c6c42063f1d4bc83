//! MCAP recordings: writing ([`Recorder`]) and reading ([`Recording`]).
//!
//! Channels (log time = simulated time in ns):
//! - `/metrics` — JSON with a jsonschema schema (`scmflow.Metrics`): every field plottable in
//!   Foxglove's Plot panel. f64 values are written in shortest round-trip form and read back
//!   exactly, so a re-simulation can be compared bit for bit.
//! - `/frames` — `foxglove.PointCloud` (protobuf), fields x, y, z, vx, vy, vz (f32, stride 24),
//!   decimated to the recording's frame interval: Foxglove's 3D panel shows the elements.
//! - `/controls` — JSON: the command, its answer, the step it took effect.
//! - `/events` — JSON status and event lines.
//!
//! A metadata record `scmflow` holds the version, the full scenario (TOML), the model options,
//! the seed, the stop time and the frame interval. Chunks are zstd-compressed and closed at
//! least every [`FLUSH_EVERY_S`] of simulated time, so a killed writer loses at most that.

use crate::output::Observer;
use crate::scenario::Scenario;
use foxglove::Encode;
use scmflow_interface::catalogue;
use scmflow_interface::ipc::{command, Answer, Command, Element, FrameHeader, Metrics};
pub use scmflow_interface::record::{
    command_name, metrics_schema, topic, ControlRecord, MetricsRecord, METADATA,
};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

/// Simulated seconds between chunk flushes.
pub const FLUSH_EVERY_S: f64 = 0.25;
/// Errors reading or writing a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// I/O.
    #[error("{path}: {err}")]
    Io {
        /// File.
        path: String,
        /// Error.
        err: std::io::Error,
    },
    /// MCAP writer.
    #[error("{path}: MCAP: {err}")]
    Mcap {
        /// File.
        path: String,
        /// Error.
        err: String,
    },
    /// The file is not a readable scmflow recording.
    #[error("{path}: {why}")]
    Bad {
        /// File.
        path: String,
        /// Why.
        why: String,
    },
    /// The recording has no scenario metadata.
    #[error("the recording has no scenario")]
    NoScenario,
    /// The recorded scenario does not load (a damaged or an older, now invalid scenario).
    #[error("the recorded scenario: {0}")]
    Scenario(#[from] crate::scenario::ScenarioError),
}

fn ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// Compressed bytes of one element in one frame, as estimated for the disk check (measured
/// 6.1, docs/recordings.md).
pub const FRAME_BYTES_PER_ELEMENT: u64 = 8;

/// Why frames cannot be recorded as asked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FrameError {
    /// Not a time.
    #[error("the frame interval must be a non-negative number of seconds, got {0}")]
    NotATime(f64),
    /// Shorter than one step.
    #[error("the frame interval {interval:e} s is shorter than the time step {dt:.4e} s; record at most one frame a step (or 0 for none)")]
    BelowStep {
        /// The interval asked for \[s\].
        interval: f64,
        /// The time step \[s\].
        dt: f64,
    },
    /// More than the disk holds.
    #[error("≈ {frames} frames of ≈ {elements} elements need ≈ {} on disk, and {} is free there; record frames less often (--frame-interval) or elsewhere", crate::scenario::human_bytes(*.need), crate::scenario::human_bytes(*.free))]
    Disk {
        /// Frames to record.
        frames: u64,
        /// Elements per frame (estimated).
        elements: u64,
        /// Bytes needed (estimated).
        need: u64,
        /// Bytes free.
        free: u64,
    },
}

/// Check a frame interval before recording: 0 (no frames) or at least one time step, and the
/// frames' estimated size (elements × frames × [`FRAME_BYTES_PER_ELEMENT`]) within the free
/// space of the file's disk. The message states the estimate.
pub fn check_frame_budget(
    path: &Path,
    cfg: &crate::scenario::ScenarioConfig,
    frame_interval: f64,
    until: Option<f64>,
) -> Result<(), FrameError> {
    check_frame_interval(cfg, frame_interval)?;
    if frame_interval == 0.0 {
        return Ok(());
    }
    let end = until
        .unwrap_or(cfg.procedure.max_time)
        .min(cfg.procedure.max_time);
    let frames = (end / frame_interval).ceil() + 1.0;
    let elements = cfg.estimate().elements;
    let bytes = frames * elements as f64 * FRAME_BYTES_PER_ELEMENT as f64;
    if let Some(free) = free_space(path) {
        if bytes > free as f64 {
            return Err(FrameError::Disk {
                frames: frames as u64,
                elements,
                need: bytes as u64,
                free,
            });
        }
    }
    Ok(())
}

/// A frame interval must be 0 (no frames) or a finite time of at least one step.
pub fn check_frame_interval(
    cfg: &crate::scenario::ScenarioConfig,
    frame_interval: f64,
) -> Result<(), FrameError> {
    if !(frame_interval.is_finite() && frame_interval >= 0.0) {
        return Err(FrameError::NotATime(frame_interval));
    }
    let dt = cfg.time_step();
    if frame_interval > 0.0 && frame_interval < dt {
        return Err(FrameError::BelowStep {
            interval: frame_interval,
            dt,
        });
    }
    Ok(())
}

/// Free bytes on the file system that holds `path` (its directory), if known.
fn free_space(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a NUL-terminated path and `st` a properly sized, writable struct.
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut st) };
    (rc == 0).then(|| st.f_bavail as u64 * st.f_frsize as u64)
}

mod frame;
mod reader;
mod resim;
mod writer;

pub use frame::{decode_frame, encode_frame, DecodeError};
pub use reader::{recover, recover_bytes, Damage, Recording};
pub use resim::{resim, Resim, ResimError};
pub use writer::Recorder;
