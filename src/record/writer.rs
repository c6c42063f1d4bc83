//! [`Recorder`]: a run written to MCAP as it goes, chunks flushed every [`FLUSH_EVERY_S`] of
//! simulated time; an observer of the run.

use super::*;

/// Writes a recording as a run goes.
pub struct Recorder {
    /// The writer; `None` once finished.
    w: Option<mcap::Writer<BufWriter<std::fs::File>>>,
    path: PathBuf,
    pub(super) metrics: u16,
    pub(super) frames: u16,
    pub(super) controls: u16,
    pub(super) events: u16,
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

    pub(super) fn write(&mut self, channel: u16, t: f64, data: &[u8]) {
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

/// Make the writer's `W: Seek` bound visible in docs (a recording needs a seekable file).
#[allow(dead_code)]
fn _seekable<W: Write + Seek>(_: W) {}
