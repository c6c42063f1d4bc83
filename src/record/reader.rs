//! [`Recording`]: an MCAP recording read back, every chunk's CRC checked, with the damage of
//! a truncated or corrupted file reported and [`recover`] writing what is sound.

use super::*;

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
