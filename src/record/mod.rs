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

/// Why a re-simulation could not be carried out (a negative verdict is not an error: it is
/// [`Resim::reproduced`] false).
#[derive(Debug, thiserror::Error)]
pub enum ResimError {
    /// Nothing to compare.
    #[error("the recording holds no readable metric sample: nothing to compare")]
    NoSamples,
    /// The component refused a call.
    #[error(transparent)]
    Component(#[from] crate::cosim::FmiError),
    /// A recorded set of a variable the catalogue does not know.
    #[error("recorded set of an unknown variable (value reference {0})")]
    UnknownVariable(u32),
    /// A recorded set of a variable that is not a Float64 input.
    #[error("recorded set of {0}, which is not a Float64 input")]
    NotSettable(&'static str),
    /// A chunk of stepping took no step.
    #[error("re-simulation made no progress at step {0}")]
    NoProgress(u64),
    /// Stepping went past the step of a control or of the last sample.
    #[error("stepping passed step {target} of a control or the last sample (at {at})")]
    Passed {
        /// The step to stop at.
        target: u64,
        /// The step reached.
        at: u64,
    },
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

/// Writes a recording as a run goes.
pub struct Recorder {
    /// The writer; `None` once finished.
    w: Option<mcap::Writer<BufWriter<std::fs::File>>>,
    path: PathBuf,
    metrics: u16,
    frames: u16,
    controls: u16,
    events: u16,
    seq: u32,
    frames_clock: crate::output::FrameClock,
    dt: f64,
    next_flush: f64,
    controls_recorded: u64,
    last_time: f64,
    /// Bytes of encoded frames and elements recorded (for the overhead figure).
    pub frame_bytes: u64,
    /// Elements recorded over all frames.
    pub frame_elements: u64,
    /// Wall seconds spent in the recorder.
    pub wall_s: f64,
    error: Option<String>,
}

impl Recorder {
    /// Create `path`, write the metadata and declare the channels. Frames are recorded no
    /// more often than every `frame_interval` simulated seconds (0: none).
    pub fn create(path: &Path, sc: &Scenario, frame_interval: f64) -> Result<Self, RecordError> {
        Self::create_with(path, sc, frame_interval, None)
    }

    /// As [`Recorder::create`], with the run's stop time (`--until`) for re-simulation.
    pub fn create_with(
        path: &Path,
        sc: &Scenario,
        frame_interval: f64,
        until: Option<f64>,
    ) -> Result<Self, RecordError> {
        let p = path.display().to_string();
        check_frame_budget(path, sc.config(), frame_interval, until).map_err(|e| {
            RecordError::Bad {
                path: p.clone(),
                why: e.to_string(),
            }
        })?;
        let io = |err| RecordError::Io {
            path: p.clone(),
            err,
        };
        let me = |e: mcap::McapError| RecordError::Mcap {
            path: p.clone(),
            err: e.to_string(),
        };
        let f = std::fs::File::create(path).map_err(io)?;
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(4 << 20))
            .profile("")
            .library(format!("scmflow {}", env!("CARGO_PKG_VERSION")));
        let mut w = opts.create(BufWriter::new(f)).map_err(me)?;
        let cfg = sc.config();
        let mut md = BTreeMap::new();
        md.insert(
            "scmflow_version".into(),
            env!("CARGO_PKG_VERSION").to_string(),
        );
        md.insert(
            "scenario".into(),
            toml::to_string(cfg).map_err(|e| RecordError::Bad {
                path: p.clone(),
                why: e.to_string(),
            })?,
        );
        md.insert("scenario_name".into(), cfg.name.clone());
        md.insert("seed".into(), cfg.procedure.seed.to_string());
        md.insert(
            "model".into(),
            serde_json::to_string(&cfg.model).unwrap_or_default(),
        );
        md.insert("frame_interval".into(), format!("{frame_interval:?}"));
        md.insert(
            "until".into(),
            until.map(|u| format!("{u:?}")).unwrap_or_default(),
        );
        w.write_metadata(&mcap::records::Metadata {
            name: METADATA.into(),
            metadata: md,
        })
        .map_err(me)?;
        let ms = w
            .add_schema("scmflow.Metrics", "jsonschema", metrics_schema().as_bytes())
            .map_err(me)?;
        let pc = foxglove::schemas::PointCloud::get_schema().expect("PointCloud has a schema");
        let ps = w.add_schema(&pc.name, &pc.encoding, &pc.data).map_err(me)?;
        let none = BTreeMap::new();
        let metrics = w
            .add_channel(ms, topic::METRICS, "json", &none)
            .map_err(me)?;
        let frames = w
            .add_channel(ps, topic::FRAMES, "protobuf", &none)
            .map_err(me)?;
        let controls = w
            .add_channel(0, topic::CONTROLS, "json", &none)
            .map_err(me)?;
        let events = w.add_channel(0, topic::EVENTS, "json", &none).map_err(me)?;
        w.flush().map_err(me)?;
        Ok(Self {
            w: Some(w),
            path: path.to_path_buf(),
            metrics,
            frames,
            controls,
            events,
            seq: 0,
            frames_clock: crate::output::FrameClock::new(frame_interval),
            dt: sc.config().time_step(),
            next_flush: FLUSH_EVERY_S,
            controls_recorded: 0,
            last_time: 0.0,
            frame_bytes: 0,
            frame_elements: 0,
            wall_s: 0.0,
            error: None,
        })
    }

    fn write(&mut self, channel: u16, t: f64, data: &[u8]) {
        self.seq += 1;
        self.last_time = self.last_time.max(t);
        let h = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.seq,
            log_time: ns(t),
            publish_time: ns(t),
        };
        let Some(w) = self.w.as_mut() else {
            self.error
                .get_or_insert("a message after the recording was finished".into());
            return;
        };
        if let Err(e) = w.write_to_known_channel(&h, data) {
            self.error.get_or_insert(e.to_string());
        }
        if self.last_time >= self.next_flush {
            self.next_flush =
                (self.last_time / FLUSH_EVERY_S).floor() * FLUSH_EVERY_S + FLUSH_EVERY_S;
            if let Err(e) = w.flush() {
                self.error.get_or_insert(e.to_string());
            }
        }
    }

    /// Finish the file (summary and index); returns its path.
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        self.finalise()?;
        Ok(self.path)
    }

    /// Write the summary and index and flush the file; later calls do nothing.
    pub fn finalise(&mut self) -> Result<(), RecordError> {
        let p = self.path.display().to_string();
        if let Some(e) = self.error.take() {
            return Err(RecordError::Mcap { path: p, err: e });
        }
        let Some(mut w) = self.w.take() else {
            return Ok(());
        };
        w.finish().map_err(|e| RecordError::Mcap {
            path: p.clone(),
            err: e.to_string(),
        })?;
        let mut inner = w.into_inner();
        inner
            .flush()
            .map_err(|err| RecordError::Io { path: p, err })
    }
}

/// Encode a frame as a `foxglove.PointCloud`.
pub fn encode_frame(h: &FrameHeader, elements: &[Element]) -> Vec<u8> {
    use foxglove::schemas::{
        packed_element_field::NumericType, PackedElementField, PointCloud, Pose, Quaternion,
        Timestamp, Vector3,
    };
    let mut data = Vec::with_capacity(elements.len() * 24);
    for e in elements {
        for x in e.pos.iter().chain(&e.vel) {
            data.extend_from_slice(&x.to_le_bytes());
        }
    }
    let fields = ["x", "y", "z", "vx", "vy", "vz"]
        .iter()
        .enumerate()
        .map(|(k, n)| PackedElementField {
            name: n.to_string(),
            offset: 4 * k as u32,
            r#type: NumericType::Float32 as i32,
        })
        .collect();
    let secs = h.time.max(0.0);
    let pc = PointCloud {
        timestamp: Some(Timestamp::new(
            secs.floor() as u32,
            ((secs.fract()) * 1e9) as u32,
        )),
        frame_id: "plate".into(),
        pose: Some(Pose {
            position: Some(Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            }),
            orientation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }),
        }),
        point_stride: 24,
        fields,
        data: data.into(),
    };
    let mut out = Vec::with_capacity(elements.len() * 24 + 128);
    pc.encode(&mut out).expect("a Vec grows");
    out
}

/// Decode a `foxglove.PointCloud` frame into (time, elements) with x..vz; ids are the order.
pub fn decode_frame(data: &[u8]) -> Result<(f64, Vec<Element>), String> {
    use foxglove::Decode;
    let pc = foxglove::schemas::PointCloud::decode(data).map_err(|e| e.to_string())?;
    let stride = pc.point_stride as usize;
    let names: Vec<&str> = pc.fields.iter().map(|f| f.name.as_str()).collect();
    let want = ["x", "y", "z", "vx", "vy", "vz"];
    if names != want || stride != 24 {
        return Err(format!(
            "unexpected point layout: fields {names:?}, stride {stride} (scmflow writes {want:?}, 24)"
        ));
    }
    if pc.data.len() % stride != 0 {
        return Err(format!(
            "point data of {} bytes is not a multiple of the stride {stride}",
            pc.data.len()
        ));
    }
    let t = pc.timestamp.map_or(0.0, |t| t.total_nanos() as f64 / 1e9);
    let f = |b: &[u8], k: usize| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().expect("4"));
    let els = pc
        .data
        .chunks_exact(stride)
        .enumerate()
        .map(|(i, b)| {
            let vel = [f(b, 3), f(b, 4), f(b, 5)];
            Element {
                pos: [f(b, 0), f(b, 1), f(b, 2)],
                vel,
                id: i as u32,
                speed: (vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2]).sqrt(),
            }
        })
        .collect();
    Ok((t, els))
}

impl Observer for Recorder {
    fn metrics(&mut self, m: &Metrics) {
        let t0 = std::time::Instant::now();
        let text = serde_json::to_vec(&MetricsRecord::from_metrics(m)).expect("serialisable");
        self.write(self.metrics, m.time, &text);
        self.wall_s += t0.elapsed().as_secs_f64();
    }

    fn frame(&mut self, h: &FrameHeader, elements: &[Element]) {
        // The same rule as the live frames (a frame offered twice at one time is kept once).
        if !self.frames_clock.due(h.time, self.dt) {
            return;
        }
        let t0 = std::time::Instant::now();
        self.frames_clock.taken(h.time, self.dt);
        let data = encode_frame(h, elements);
        self.frame_bytes += data.len() as u64;
        self.frame_elements += elements.len() as u64;
        self.write(self.frames, h.time, &data);
        self.wall_s += t0.elapsed().as_secs_f64();
    }

    fn control(&mut self, c: &Command, a: &Answer) {
        self.controls_recorded += 1;
        let r = ControlRecord {
            seq: self.controls_recorded,
            client_seq: c.seq,
            command: command_name(c.kind).into(),
            kind: c.kind,
            vr: c.vr,
            name: catalogue::by_value_reference(c.vr)
                .filter(|_| c.kind == command::SET)
                .map(|v| v.name.to_string())
                .unwrap_or_default(),
            value: c.value,
            count: c.count,
            accepted: a.accepted(),
            code: a.code,
            step: a.step,
            time: a.time,
            reason: a.reason(),
        };
        let text = serde_json::to_vec(&r).expect("serialisable");
        self.write(self.controls, a.time, &text);
    }

    fn finish(&mut self) -> Result<(), crate::output::OutputError> {
        Ok(self.finalise()?)
    }

    fn event(&mut self, time: f64, step: u64, what: &str) {
        let text =
            serde_json::to_vec(&serde_json::json!({"time": time, "step": step, "event": what}))
                .expect("serialisable");
        self.write(self.events, time, &text);
    }
}

/// A recording read back.
#[derive(Debug, Default)]
pub struct Recording {
    /// The `scmflow` metadata.
    pub metadata: BTreeMap<String, String>,
    /// Channels: (topic, message encoding, schema name).
    pub channels: Vec<(String, String, String)>,
    /// Messages per topic.
    pub counts: BTreeMap<String, u64>,
    /// Metrics in order.
    pub metrics: Vec<MetricsRecord>,
    /// Frame messages (log time ns, encoded point cloud).
    pub frames: Vec<(u64, Vec<u8>)>,
    /// Controls.
    pub controls: Vec<ControlRecord>,
    /// Events (JSON).
    pub events: Vec<serde_json::Value>,
    /// First and last log time \[ns\].
    pub time_range: Option<(u64, u64)>,
    /// The file ends with a summary (a finished recording).
    pub indexed: bool,
    /// Why reading stopped early (a truncated or damaged file), if it did.
    pub truncated: Option<String>,
    /// Damaged parts, skipped: their messages are not in this recording (never returned as
    /// valid). A chunk is used only when its CRC checks.
    pub damaged: Vec<Damage>,
}

/// A damaged part of a recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Damage {
    /// Byte offset of the damaged record in the file.
    pub offset: u64,
    /// Log-time range of the messages lost \[ns\], as the chunk header states it.
    pub time_range_ns: Option<(u64, u64)>,
    /// What failed (a CRC, a decompression, a record).
    pub why: String,
}

impl Recording {
    /// Nothing damaged, nothing truncated, and the summary checks.
    pub fn is_intact(&self) -> bool {
        self.indexed && self.truncated.is_none() && self.damaged.is_empty()
    }

    /// The data section's CRC fails while every chunk checks: a record outside the chunks
    /// (metadata, schema, channel) is damaged, and which one cannot be told.
    pub fn damaged_outside_chunks(&self) -> bool {
        self.damaged
            .iter()
            .any(|d| d.why.starts_with(OUTSIDE_CHUNKS))
    }
}

/// How a damage outside the chunks is reported (and recognised).
const OUTSIDE_CHUNKS: &str = "data section CRC";

/// A record-length limit for every reader: a damaged length field cannot make one allocate
/// more than 256 MiB (the plain readers would try, and abort the process).
const RECORD_LIMIT: usize = 1 << 28;

/// The file's summary, if its CRC checks (a damaged summary is reported, not trusted).
fn trusted_summary(buf: &[u8]) -> (Option<mcap::Summary>, Option<Damage>) {
    let footer_len = 1 + 8 + 8 + 8 + 4;
    if buf.len() < 8 + footer_len + 8 || &buf[buf.len() - 8..] != mcap::MAGIC {
        return (None, None);
    }
    let damage = |offset: u64, why: String| Damage {
        offset,
        time_range_ns: None,
        why,
    };
    let footer = match mcap::read::footer(buf) {
        Ok(f) => f,
        Err(e) => {
            let at = (buf.len() - 8 - footer_len) as u64;
            return (None, Some(damage(at, format!("footer: {e}"))));
        }
    };
    if footer.summary_start == 0 {
        return (None, None);
    }
    let end = buf.len() - 8 - 4;
    let start = footer.summary_start as usize;
    if start < 8 || start > end {
        return (
            None,
            Some(damage(
                footer.summary_start,
                "the footer points outside the file".into(),
            )),
        );
    }
    if footer.summary_crc != 0 {
        let crc = crc32fast::hash(&buf[start..end]);
        if crc != footer.summary_crc {
            return (
                None,
                Some(damage(
                    footer.summary_start,
                    format!(
                        "summary section CRC {crc:08x} != {:08x} stored: the index is not used",
                        footer.summary_crc
                    ),
                )),
            );
        }
    }
    match mcap::Summary::read(buf) {
        Ok(Some(s)) => (Some(s), None),
        Ok(None) => (None, None),
        Err(e) => (
            None,
            Some(damage(footer.summary_start, format!("summary: {e}"))),
        ),
    }
}

/// The top-level records (offset, opcode, body) in file order, chunks undecoded, and where
/// and why the scan stopped early. The data section's CRC is checked at its end.
#[allow(clippy::type_complexity)]
fn scan_top_level(buf: &[u8]) -> (Vec<(u64, u8, Vec<u8>)>, Option<(u64, ScanStop)>) {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let opts = LinearReaderOptions::default()
        .with_record_length_limit(RECORD_LIMIT)
        .with_emit_chunks(true)
        .with_validate_data_section_crc(true);
    let mut rd = LinearReader::new_with_options(opts);
    let mut pos = 0usize;
    let mut offset = 8u64;
    let mut out = Vec::new();
    loop {
        match rd.next_event() {
            None => return (out, None),
            Some(Ok(LinearReadEvent::ReadRequest(need))) => {
                let n = need.min(buf.len() - pos);
                rd.insert(n).copy_from_slice(&buf[pos..pos + n]);
                rd.notify_read(n);
                pos += n;
            }
            Some(Ok(LinearReadEvent::Record { data, opcode })) => {
                let len = data.len() as u64;
                out.push((offset, opcode, data.to_vec()));
                offset += 9 + len;
            }
            Some(Err(mcap::McapError::BadDataCrc { saved, calculated })) => {
                return (out, Some((offset, ScanStop::DataCrc { saved, calculated })))
            }
            Some(Err(e)) => return (out, Some((offset, ScanStop::Framing(e.to_string())))),
        }
    }
}

/// Why the top-level scan stopped before the end of the file.
enum ScanStop {
    /// Every record of the data section was read, but its CRC does not check.
    DataCrc { saved: u32, calculated: u32 },
    /// A record could not be framed (damaged length or opcode, or the file ends early).
    Framing(String),
}

/// The body of the chunk record at `offset` (as a chunk index states it), if one is there.
fn chunk_at(buf: &[u8], offset: u64, length: u64) -> Option<&[u8]> {
    let o = usize::try_from(offset).ok()?;
    let head = buf.get(o..o.checked_add(9)?)?;
    let len = u64::from_le_bytes(head[1..9].try_into().ok()?);
    if head[0] != mcap::records::op::CHUNK || len.checked_add(9)? != length {
        return None;
    }
    buf.get(o + 9..o + 9 + usize::try_from(len).ok()?)
}

/// The records inside one chunk, only if the chunk decompresses and its CRC checks;
/// otherwise the chunk's time range (from its header) and why.
#[allow(clippy::type_complexity)]
fn chunk_records(body: &[u8]) -> Result<Vec<(u8, Vec<u8>)>, (Option<(u64, u64)>, String)> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let header = match mcap::parse_record(mcap::records::op::CHUNK, body) {
        Ok(mcap::records::Record::Chunk { header, data }) => {
            // A damaged header can claim any uncompressed size, and a decompressor would try
            // to allocate it: check it against the compressed size first.
            let sane = header.uncompressed_size <= (1 << 32)
                && header.uncompressed_size <= 256 * data.len() as u64 + (1 << 20)
                && matches!(header.compression.as_str(), "" | "zstd" | "lz4");
            if !sane {
                return Err((
                    Some((header.message_start_time, header.message_end_time)),
                    format!(
                        "damaged chunk header: {} bytes uncompressed from {} ({:?})",
                        header.uncompressed_size,
                        data.len(),
                        header.compression
                    ),
                ));
            }
            header
        }
        Ok(_) => return Err((None, "not a chunk".into())),
        Err(e) => return Err((None, format!("damaged chunk: {e}"))),
    };
    let range = Some((header.message_start_time, header.message_end_time));
    if header.uncompressed_crc == 0 {
        return Err((range, "the chunk has no CRC to check it by".into()));
    }
    let mut framed = Vec::with_capacity(body.len() + 9);
    framed.push(mcap::records::op::CHUNK);
    framed.extend_from_slice(&(body.len() as u64).to_le_bytes());
    framed.extend_from_slice(body);
    let opts = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(RECORD_LIMIT);
    let mut rd = LinearReader::new_with_options(opts);
    let mut pos = 0usize;
    let mut out = Vec::new();
    loop {
        match rd.next_event() {
            None => return Ok(out),
            Some(Ok(LinearReadEvent::ReadRequest(need))) => {
                let n = need.min(framed.len() - pos);
                rd.insert(n).copy_from_slice(&framed[pos..pos + n]);
                rd.notify_read(n);
                pos += n;
            }
            Some(Ok(LinearReadEvent::Record { data, opcode })) => out.push((opcode, data.to_vec())),
            Some(Err(e)) => return Err((range, e.to_string())),
        }
    }
}

impl Recording {
    /// Read `path`. A truncated file is read up to its last complete chunk (`truncated` says
    /// where it stopped); a file that is not an scmflow recording is an error.
    pub fn read(path: &Path) -> Result<Self, RecordError> {
        let p = path.display().to_string();
        let buf = std::fs::read(path).map_err(|err| RecordError::Io {
            path: p.clone(),
            err,
        })?;
        Self::parse(&p, &buf)
    }

    /// Parse bytes (`name` for messages).
    pub fn parse(name: &str, buf: &[u8]) -> Result<Self, RecordError> {
        let bad = |why: String| RecordError::Bad {
            path: name.to_string(),
            why,
        };
        if buf.len() < 8 || &buf[..8] != mcap::MAGIC {
            return Err(bad("not an MCAP file (no MCAP magic at the start)".into()));
        }
        let (summary, summary_damage) = trusted_summary(buf);
        let mut r = Recording {
            indexed: summary.is_some(),
            ..Default::default()
        };
        r.damaged.extend(summary_damage);
        let mut topics: BTreeMap<u16, String> = BTreeMap::new();
        let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
        // Channels as the summary declares them, for messages whose declaration was in a
        // damaged chunk.
        let mut summary_channels: BTreeMap<u16, (String, String, String)> = BTreeMap::new();
        if let Some(s) = &summary {
            for (id, c) in &s.channels {
                let schema = c
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
                summary_channels.insert(*id, (c.topic.clone(), c.message_encoding.clone(), schema));
            }
        }
        // 1. The top-level records in file order, chunks undecoded; the scan stops at the first
        //    record it cannot frame (a damaged length or opcode).
        let (top, stop) = scan_top_level(buf);
        let mut data_crc = None;
        let scan_error = match stop {
            Some((off, ScanStop::Framing(why))) => {
                r.truncated = Some(format!("{why} (at byte {off})"));
                Some((off, why))
            }
            Some((off, ScanStop::DataCrc { saved, calculated })) => {
                data_crc = Some((off, saved, calculated));
                None
            }
            None => None,
        };
        let mut items: Vec<(u64, u8, std::borrow::Cow<[u8]>)> = top
            .into_iter()
            .map(|(o, op, d)| (o, op, std::borrow::Cow::Owned(d)))
            .collect();
        // 2. Where the scan stopped early, the summary's chunk index (if it checks) locates the
        //    chunks after the damage.
        if let (Some((stop, _)), Some(s)) = (&scan_error, &summary) {
            for ci in &s.chunk_indexes {
                if ci.chunk_start_offset < *stop {
                    continue;
                }
                match chunk_at(buf, ci.chunk_start_offset, ci.chunk_length) {
                    Some(body) => items.push((
                        ci.chunk_start_offset,
                        mcap::records::op::CHUNK,
                        std::borrow::Cow::Borrowed(body),
                    )),
                    None => r.damaged.push(Damage {
                        offset: ci.chunk_start_offset,
                        time_range_ns: Some((ci.message_start_time, ci.message_end_time)),
                        why: "the chunk index points at no chunk record".into(),
                    }),
                }
            }
            r.truncated = Some(format!(
                "{}; read on through the summary's chunk index",
                r.truncated.take().unwrap_or_default()
            ));
        }
        // 3. Every record, each chunk only after its CRC checks.
        let mut chunk_damaged = false;
        for (offset, opcode, data) in &items {
            let records: Vec<(u8, Vec<u8>)> = if *opcode == mcap::records::op::CHUNK {
                match chunk_records(data) {
                    Ok(recs) => recs,
                    Err((range, why)) => {
                        chunk_damaged = true;
                        r.damaged.push(Damage {
                            offset: *offset,
                            time_range_ns: range,
                            why,
                        });
                        continue;
                    }
                }
            } else {
                vec![(*opcode, data.to_vec())]
            };
            for (opcode, raw) in &records {
                let rec = match mcap::parse_record(*opcode, raw) {
                    Ok(x) => x,
                    Err(e) => {
                        r.damaged.push(Damage {
                            offset: *offset,
                            time_range_ns: None,
                            why: format!("record 0x{opcode:02x}: {e}"),
                        });
                        continue;
                    }
                };
                use mcap::records::Record;
                match rec {
                    Record::Metadata(m) if m.name == METADATA => r.metadata = m.metadata,
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(c) if topics.contains_key(&c.id) => {}
                    Record::Channel(c) => {
                        r.channels.push((
                            c.topic.clone(),
                            c.message_encoding.clone(),
                            schemas.get(&c.schema_id).cloned().unwrap_or_default(),
                        ));
                        topics.insert(c.id, c.topic);
                    }
                    Record::Message { header, data } => {
                        let t = match topics.entry(header.channel_id) {
                            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
                            std::collections::btree_map::Entry::Vacant(e) => {
                                // Declared in a damaged chunk: the (checked) summary knows it.
                                let Some(c) = summary_channels.get(&header.channel_id) else {
                                    return Err(bad(format!(
                                        "message on undeclared channel {}",
                                        header.channel_id
                                    )));
                                };
                                r.channels.push(c.clone());
                                e.insert(c.0.clone())
                            }
                        };
                        *r.counts.entry(t.clone()).or_default() += 1;
                        let lt = header.log_time;
                        r.time_range = Some(match r.time_range {
                            None => (lt, lt),
                            Some((a, b)) => (a.min(lt), b.max(lt)),
                        });
                        let json = |what: &str| -> Result<serde_json::Value, RecordError> {
                            serde_json::from_slice(&data).map_err(|e| {
                                bad(format!(
                                    "{what} message {} is not valid JSON: {e}",
                                    header.sequence
                                ))
                            })
                        };
                        match t.as_str() {
                            topic::METRICS => {
                                r.metrics.push(serde_json::from_slice(&data).map_err(|e| {
                                    bad(format!(
                                "metrics message {} does not match the scmflow.Metrics schema: {e}",
                                header.sequence
                            ))
                                })?)
                            }
                            topic::FRAMES => r.frames.push((lt, data.into_owned())),
                            topic::CONTROLS => {
                                r.controls
                                    .push(serde_json::from_value(json("control")?).map_err(
                                        |e| {
                                            bad(format!("control message {}: {e}", header.sequence))
                                        },
                                    )?)
                            }
                            topic::EVENTS => r.events.push(json("event")?),
                            _ => {}
                        }
                    }
                    _ => {}
                }
            }
        }
        if let Some((off, saved, calculated)) = data_crc {
            // Damage inside a chunk also fails the data section's CRC; only say so on its own
            // when no chunk explains it (then a record outside the chunks is damaged).
            if !chunk_damaged {
                r.damaged.push(Damage {
                    offset: off,
                    time_range_ns: None,
                    why: format!(
                        "{OUTSIDE_CHUNKS} {calculated:08x} != {saved:08x} stored, while every chunk \
                         checks: a record outside the chunks (header, schema, channel, metadata or \
                         index) is damaged"
                    ),
                });
            }
        }
        if r.metadata.is_empty() {
            return Err(bad(if r.truncated.is_some() {
                format!(
                    "no scmflow metadata before the damage ({})",
                    r.truncated.clone().unwrap_or_default()
                )
            } else {
                "no `scmflow` metadata record: not an scmflow recording".into()
            }));
        }
        for (t, enc, schema) in &r.channels {
            let ok = match t.as_str() {
                topic::METRICS => enc == "json" && schema == "scmflow.Metrics",
                topic::FRAMES => enc == "protobuf" && schema == "foxglove.PointCloud",
                topic::CONTROLS | topic::EVENTS => enc == "json",
                _ => true,
            };
            if !ok {
                return Err(bad(format!(
                    "channel {t} has encoding `{enc}` and schema `{schema}`, not what scmflow writes"
                )));
            }
        }
        Ok(r)
    }

    /// The recorded scenario.
    pub fn scenario(&self) -> Result<Scenario, RecordError> {
        let text = self
            .metadata
            .get("scenario")
            .ok_or(RecordError::NoScenario)?;
        Ok(Scenario::from_toml("recording", text)?)
    }

    /// The recorded stop time.
    pub fn until(&self) -> Option<f64> {
        self.metadata.get("until").and_then(|s| s.parse().ok())
    }
}

/// Rewrite a (truncated) recording into a valid, indexed file with everything readable.
pub fn recover(input: &Path, output: &Path) -> Result<Recording, RecordError> {
    let p = input.display().to_string();
    let buf = std::fs::read(input).map_err(|err| RecordError::Io {
        path: p.clone(),
        err,
    })?;
    recover_bytes(&p, &buf, output)
}

/// [`recover`] from bytes (`name` for messages): only what reads intact (CRC-checked chunks)
/// is rewritten; a damaged chunk's messages are left out, never re-emitted with fresh CRCs.
pub fn recover_bytes(name: &str, buf: &[u8], output: &Path) -> Result<Recording, RecordError> {
    let r = Recording::parse(name, buf)?;
    if r.damaged_outside_chunks() {
        return Err(RecordError::Bad {
            path: name.to_string(),
            why: "damaged outside the chunks (a metadata, schema or channel record): which \
                  record is wrong cannot be told, so nothing is rewritten as valid"
                .into(),
        });
    }
    let sc = r.scenario()?;
    let fi = r
        .metadata
        .get("frame_interval")
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.0);
    let mut w = Recorder::create_with(output, &sc, fi, r.until())?;
    // Keep the original metadata (version, run details).
    let mut msgs: Vec<(u64, u16, Vec<u8>)> = Vec::new();
    for m in &r.metrics {
        msgs.push((ns(m.time), w.metrics, serde_json::to_vec(m).expect("json")));
    }
    for (t, f) in &r.frames {
        msgs.push((*t, w.frames, f.clone()));
    }
    for c in &r.controls {
        msgs.push((ns(c.time), w.controls, serde_json::to_vec(c).expect("json")));
    }
    for e in &r.events {
        let t = e.get("time").and_then(|x| x.as_f64()).unwrap_or(0.0);
        msgs.push((ns(t), w.events, serde_json::to_vec(e).expect("json")));
    }
    msgs.sort_by_key(|m| m.0);
    for (t, ch, data) in msgs {
        w.write(ch, t as f64 / 1e9, &data);
    }
    w.finish()?;
    Recording::read(output)
}

/// Make the writer's `W: Seek` bound visible in docs (a recording needs a seekable file).
#[allow(dead_code)]
fn _seekable<W: Write + Seek>(_: W) {}

/// The verdict of a re-simulation ([`resim`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Resim {
    /// Every recorded sample was re-simulated bit for bit (and at least one was compared).
    pub reproduced: bool,
    /// Recorded samples compared.
    pub samples_compared: usize,
    /// Recorded controls applied (SET and STOP that were accepted).
    pub controls_applied: usize,
    /// The recorded run did not end its test (a SIGTERM'd or killed engine): re-simulated only
    /// to its last recorded sample, and the sample counts are not compared.
    pub interrupted: bool,
    /// Where the first difference is.
    pub first_divergence: Option<String>,
}

/// Re-run a recording's scenario with its recorded controls, and compare every recorded metric
/// sample with the re-simulated one of the same step, bit for bit. Samples lost to damage are
/// not compared (the others still are); a recording without samples is an error. A run that
/// did not end its test is re-simulated to its last recorded sample only.
pub fn resim(r: &Recording, sc: &Scenario) -> Result<Resim, ResimError> {
    use crate::cosim::Component;
    use scmflow_interface::catalogue::VariableType;
    let last = r.metrics.last().ok_or(ResimError::NoSamples)?;
    let interrupted = !r.metrics.iter().any(|m| m.test_ended);
    let stop_step = interrupted.then_some(last.step);
    let mut c = Component::new(sc);
    c.enter_initialization_mode(0.0, r.until())?;
    c.exit_initialization_mode()?;
    let dt = c.simulation().map(|s| s.world().dt()).unwrap_or(1e-5);
    let mut controls: Vec<&ControlRecord> = r
        .controls
        .iter()
        .filter(|x| x.accepted && matches!(x.kind, command::SET | command::STOP))
        .collect();
    controls.sort_by_key(|x| x.step);
    let steps = |c: &Component| c.simulation().map_or(0, |s| s.world().steps);
    // Through the one driver, as `run` and `serve` step: the metrics arrive at a collector.
    let mut driver = crate::output::Driver::new(0, 0.0);
    let mut got = crate::output::Collector::default();
    driver.start(&c, &mut [&mut got]);
    let mut next = 0;
    loop {
        while next < controls.len() && controls[next].step <= steps(&c) {
            let x = controls[next];
            if x.kind == command::SET {
                let v =
                    catalogue::by_value_reference(x.vr).ok_or(ResimError::UnknownVariable(x.vr))?;
                if v.kind != VariableType::Float64 {
                    return Err(ResimError::NotSettable(v.name));
                }
                c.set_float64(&[x.vr], &[x.value])?;
            } else if let Some(s) = c.simulation_mut() {
                s.stop();
            }
            next += 1;
        }
        if c.phase().is_none_or(|p| p.is_final()) || stop_step.is_some_and(|u| steps(&c) >= u) {
            break;
        }
        let mut until = controls.get(next).map(|x| x.step);
        if let Some(u) = stop_step {
            until = Some(until.map_or(u, |x| x.min(u)));
        }
        let n = until.map_or(1000, |u| u.saturating_sub(steps(&c)).clamp(1, 1000));
        let before = steps(&c);
        let now = c.time();
        driver.advance(&mut c, now, n as f64 * dt, &mut [&mut got])?;
        if steps(&c) == before && !c.phase().is_none_or(|p| p.is_final()) {
            return Err(ResimError::NoProgress(before));
        }
        if let Some(u) = until {
            if steps(&c) > u {
                return Err(ResimError::Passed {
                    target: u,
                    at: steps(&c),
                });
            }
        }
    }
    driver.publisher.publish(&c, false, &mut [&mut got]);
    let got: Vec<MetricsRecord> = got
        .metrics
        .iter()
        .map(MetricsRecord::from_metrics)
        .collect();
    let by_step: BTreeMap<u64, &MetricsRecord> = got.iter().map(|m| (m.step, m)).collect();
    let mut divergence = None;
    for (k, rec) in r.metrics.iter().enumerate() {
        let d = match by_step.get(&rec.step) {
            None => Some(format!("no re-simulated sample at step {}", rec.step)),
            Some(sim) => first_divergence(rec, sim),
        };
        if let Some(d) = d {
            divergence = Some(format!("sample {k} (t = {} s): {d}", rec.time));
            break;
        }
    }
    let complete = r.truncated.is_none() && r.damaged.is_empty();
    if divergence.is_none() && !interrupted && complete && r.metrics.len() != got.len() {
        divergence = Some(format!(
            "{} samples recorded, {} re-simulated",
            r.metrics.len(),
            got.len()
        ));
    }
    Ok(Resim {
        reproduced: divergence.is_none(),
        samples_compared: r.metrics.len(),
        controls_applied: controls.len(),
        interrupted,
        first_divergence: divergence,
    })
}

fn first_divergence(a: &MetricsRecord, b: &MetricsRecord) -> Option<String> {
    for ((n, x), (_, y)) in a.fields().iter().zip(b.fields()) {
        if *x != y {
            return Some(format!(
                "{n}: recorded {} vs re-simulated {}",
                f64::from_bits(*x),
                f64::from_bits(y)
            ));
        }
    }
    None
}
