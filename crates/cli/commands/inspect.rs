//! `ridesim inspect FILE.mcap`: prints the channels, message counts, time range, metadata and
//! attachments of an MCAP file, and checks it like a small `mcap doctor`: magic, CRCs (chunks,
//! data section, summary section, attachments), indexes (chunk and message indexes match the
//! chunks, schemas and channels repeated in the summary), statistics, schema names and
//! encodings, log times (above zero, non-decreasing, publish time = log time), JSON `timestamp`
//! fields equal to log times, finite values, and the `/tf` frame tree connected from `world`.
//!
//! The file is streamed (memory stays bounded by the largest chunk). Exit code 0 if every check
//! passes, 2 otherwise.

use anyhow::{Context, Result, bail};
use clap::Args;
use mcap::records::{self, Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Arguments of `ridesim inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The MCAP file (e.g. written by `ridesim drive --mcap`).
    pub file: PathBuf,
    /// Also list every key of the metadata records.
    #[arg(long)]
    pub metadata: bool,
}

#[derive(Default)]
struct ChannelInfo {
    topic: String,
    schema_id: u16,
    message_encoding: String,
    in_data: bool,
    in_summary: bool,
    count: u64,
    first_ns: u64,
    last_ns: u64,
}

#[derive(Default)]
struct Report {
    errors: Vec<String>,
    warnings: Vec<String>,
}

impl Report {
    fn error(&mut self, msg: String) {
        if self.errors.len() < 50 {
            self.errors.push(msg);
        } else if self.errors.len() == 50 {
            self.errors.push("(further errors not shown)".into());
        }
    }
}

#[derive(Default)]
struct State {
    header: Option<records::Header>,
    schemas: BTreeMap<u16, (String, String, bool, bool)>, // name, encoding, in data, in summary
    channels: BTreeMap<u16, ChannelInfo>,
    message_count: u64,
    first_ns: Option<u64>,
    last_ns: u64,
    statistics: Vec<records::Statistics>,
    chunk_indexes: Vec<records::ChunkIndex>,
    message_index_records: u64,
    attachments: Vec<(String, String, usize)>,
    metadata: Vec<records::Metadata>,
    data_end: bool,
    footer: Option<records::Footer>,
    in_summary: bool,
    nulls: u64,
    timestamp_mismatches: u64,
    tf_edges: BTreeSet<(String, String)>,
    scene_frames: BTreeSet<String>,
}

/// Counts `null`s (what a NaN or ±Inf becomes in JSON) anywhere in a value.
fn count_nulls(v: &Value) -> u64 {
    match v {
        Value::Null => 1,
        Value::Array(a) => a.iter().map(count_nulls).sum(),
        Value::Object(o) => o.values().map(count_nulls).sum(),
        _ => 0,
    }
}

fn time_ns(v: &Value) -> Option<u64> {
    let sec = v.get("sec")?.as_u64()?;
    let nsec = v.get("nsec")?.as_u64()?;
    (nsec < 1_000_000_000).then(|| sec * 1_000_000_000 + nsec)
}

/// Every `timestamp` of a message (top-level, `/tf` transforms, `/scene` entities).
fn timestamps(v: &Value) -> Vec<Option<u64>> {
    let mut out = Vec::new();
    if let Some(t) = v.get("timestamp") {
        out.push(time_ns(t));
    }
    for key in ["transforms", "entities", "deletions"] {
        if let Some(a) = v.get(key).and_then(Value::as_array) {
            out.extend(a.iter().filter_map(|e| e.get("timestamp")).map(time_ns));
        }
    }
    out
}

impl State {
    fn message(&mut self, r: &mut Report, h: &records::MessageHeader, data: &[u8]) {
        self.message_count += 1;
        if h.log_time == 0 {
            r.error(format!(
                "message {} on channel {} has log time 0",
                h.sequence, h.channel_id
            ));
        }
        if h.log_time < self.last_ns {
            r.error(format!(
                "log time goes backwards: {} ns after {} ns (channel {})",
                h.log_time, self.last_ns, h.channel_id
            ));
        }
        if h.publish_time != h.log_time {
            r.error(format!(
                "publish time {} ns differs from log time {} ns (channel {})",
                h.publish_time, h.log_time, h.channel_id
            ));
        }
        self.last_ns = self.last_ns.max(h.log_time);
        self.first_ns.get_or_insert(h.log_time);
        let Some(ch) = self.channels.get_mut(&h.channel_id) else {
            r.error(format!(
                "message on channel {} before its channel record",
                h.channel_id
            ));
            return;
        };
        if ch.count == 0 {
            ch.first_ns = h.log_time;
        }
        ch.count += 1;
        ch.last_ns = h.log_time;
        if ch.message_encoding != "json" {
            return;
        }
        let topic = ch.topic.clone();
        let v: Value = match serde_json::from_slice(data) {
            Ok(v) => v,
            Err(e) => {
                r.error(format!(
                    "{topic}: message at {} ns is not valid JSON: {e}",
                    h.log_time
                ));
                return;
            }
        };
        let nulls = count_nulls(&v);
        if nulls > 0 && self.nulls == 0 {
            r.error(format!(
                "{topic}: message at {} ns has null (non-finite) values",
                h.log_time
            ));
        }
        self.nulls += nulls;
        for t in timestamps(&v) {
            if t != Some(h.log_time) {
                if self.timestamp_mismatches == 0 {
                    r.error(format!(
                        "{topic}: JSON timestamp {t:?} ns differs from the log time {} ns",
                        h.log_time
                    ));
                }
                self.timestamp_mismatches += 1;
            }
        }
        if let Some(a) = v.get("transforms").and_then(Value::as_array) {
            for tr in a {
                if let (Some(p), Some(c)) = (
                    tr.get("parent_frame_id").and_then(Value::as_str),
                    tr.get("child_frame_id").and_then(Value::as_str),
                ) && !self.tf_edges.contains(&(p.to_string(), c.to_string()))
                {
                    self.tf_edges.insert((p.to_string(), c.to_string()));
                }
            }
        }
        if let Some(a) = v.get("entities").and_then(Value::as_array) {
            for e in a {
                if let Some(f) = e.get("frame_id").and_then(Value::as_str)
                    && !self.scene_frames.contains(f)
                {
                    self.scene_frames.insert(f.to_string());
                }
            }
        }
    }

    fn record(&mut self, r: &mut Report, opcode: u8, body: &[u8]) -> Result<()> {
        let rec = mcap::parse_record(opcode, body).context("malformed record")?;
        match rec {
            Record::Header(h) => self.header = Some(h),
            Record::Schema { header, .. } => {
                if header.id == 0 {
                    r.error("schema with id 0 (reserved)".into());
                }
                let e = self.schemas.entry(header.id).or_insert((
                    header.name.clone(),
                    header.encoding.clone(),
                    false,
                    false,
                ));
                if e.0 != header.name || e.1 != header.encoding {
                    r.error(format!("schema {} records differ", header.id));
                }
                if self.in_summary {
                    e.3 = true;
                } else {
                    e.2 = true;
                }
            }
            Record::Channel(c) => {
                if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
                    r.error(format!(
                        "channel {} references unknown schema {}",
                        c.topic, c.schema_id
                    ));
                }
                let in_summary = self.in_summary;
                let e = self.channels.entry(c.id).or_insert_with(|| ChannelInfo {
                    topic: c.topic.clone(),
                    schema_id: c.schema_id,
                    message_encoding: c.message_encoding.clone(),
                    ..Default::default()
                });
                if e.topic != c.topic
                    || e.schema_id != c.schema_id
                    || e.message_encoding != c.message_encoding
                {
                    r.error(format!("channel {} records differ", c.id));
                }
                if in_summary {
                    e.in_summary = true;
                } else {
                    e.in_data = true;
                }
            }
            Record::Message { header, data } => {
                if self.in_summary {
                    r.error("message record in the summary section".into());
                }
                self.message(r, &header, &data);
            }
            Record::MessageIndex(_) => self.message_index_records += 1,
            Record::ChunkIndex(c) => self.chunk_indexes.push(c),
            Record::Attachment { header, data, crc } => {
                // The CRC covers every field before it.
                let computed = crc32(&body[..body.len() - 4]);
                if crc != 0 && crc != computed {
                    r.error(format!(
                        "attachment {} CRC mismatch (stored {crc:08x}, computed {computed:08x})",
                        header.name
                    ));
                }
                self.attachments
                    .push((header.name, header.media_type, data.len()));
            }
            Record::Statistics(s) => self.statistics.push(s),
            Record::Metadata(m) if !self.in_summary => self.metadata.push(m),
            Record::DataEnd(_) => {
                self.data_end = true;
                self.in_summary = true;
            }
            Record::Footer(f) => self.footer = Some(f),
            _ => {}
        }
        Ok(())
    }
}

/// CRC-32 (IEEE, as zlib), the checksum MCAP uses.
fn crc32(data: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (i, t) in table.iter_mut().enumerate() {
        let mut c = i as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        *t = c;
    }
    !data.iter().fold(!0u32, |c, &b| {
        table[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8)
    })
}

/// Reads the record at `offset`: (opcode, body).
fn read_record_at(f: &mut File, offset: u64) -> Result<(u8, Vec<u8>)> {
    let size = f.metadata()?.len();
    f.seek(SeekFrom::Start(offset))?;
    let mut head = [0u8; 9];
    f.read_exact(&mut head)?;
    let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
    if offset.saturating_add(9).saturating_add(len) > size {
        bail!("record at offset {offset} claims {len} bytes");
    }
    let mut body = vec![0u8; len as usize];
    f.read_exact(&mut body)?;
    Ok((head[0], body))
}

/// Checks every chunk index against its chunk and message indexes; returns per-channel
/// message counts from the message indexes.
fn check_indexes(path: &Path, st: &State, r: &mut Report) -> Result<BTreeMap<u16, u64>> {
    let mut f = File::open(path)?;
    let mut counts = BTreeMap::new();
    for (k, ci) in st.chunk_indexes.iter().enumerate() {
        let (opcode, body) = read_record_at(&mut f, ci.chunk_start_offset)?;
        if opcode != op::CHUNK {
            r.error(format!(
                "chunk index {k} points at opcode 0x{opcode:02x}, not a chunk"
            ));
            continue;
        }
        if 9 + body.len() as u64 != ci.chunk_length {
            r.error(format!("chunk index {k}: chunk length differs"));
        }
        let Record::Chunk { header, .. } = mcap::parse_record(opcode, &body)? else {
            bail!("chunk {k} did not parse");
        };
        if header.message_start_time != ci.message_start_time
            || header.message_end_time != ci.message_end_time
            || header.compression != ci.compression
            || header.uncompressed_size != ci.uncompressed_size
            || header.compressed_size != ci.compressed_size
        {
            r.error(format!(
                "chunk index {k} does not match its chunk (times, compression or sizes)"
            ));
        }
        if ci.message_index_offsets.is_empty() && ci.message_start_time != 0 {
            r.error(format!(
                "chunk {k} has no message indexes (Foxglove cannot play it)"
            ));
        }
        let (mut lo, mut hi) = (u64::MAX, 0u64);
        for (&channel, &offset) in &ci.message_index_offsets {
            let (opcode, body) = read_record_at(&mut f, offset)?;
            match mcap::parse_record(opcode, &body)? {
                Record::MessageIndex(mi) if mi.channel_id == channel => {
                    *counts.entry(channel).or_insert(0) += mi.records.len() as u64;
                    for e in &mi.records {
                        lo = lo.min(e.log_time);
                        hi = hi.max(e.log_time);
                        if e.offset >= header.uncompressed_size {
                            r.error(format!("chunk {k}: message index offset beyond the chunk"));
                        }
                    }
                }
                _ => r.error(format!(
                    "chunk {k}: message index offset for channel {channel} is wrong"
                )),
            }
        }
        if hi > 0 && (lo != ci.message_start_time || hi != ci.message_end_time) {
            r.error(format!(
                "chunk {k}: start/end times differ from its messages' log times"
            ));
        }
    }
    Ok(counts)
}

/// Expected schema of each ridesim topic.
fn expected_schema(topic: &str) -> Option<&'static str> {
    ridesim_record::TOPICS
        .iter()
        .find(|(t, _)| *t == topic)
        .map(|(_, s)| *s)
}

fn fmt_s(ns: u64) -> String {
    format!("{}.{:09} s", ns / 1_000_000_000, ns % 1_000_000_000)
}

/// Runs the command.
pub fn run(args: InspectArgs) -> Result<()> {
    let path = &args.file;
    let mut file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let size = file.metadata()?.len();
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            // No record can be longer than the file: a corrupt length must not allocate more.
            .with_record_length_limit(usize::try_from(size).unwrap_or(usize::MAX)),
    );
    let mut st = State::default();
    let mut r = Report::default();
    let mut read_error = None;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let got = file.read(reader.insert(n))?;
                reader.notify_read(got);
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                let data = data.to_vec();
                if let Err(e) = st.record(&mut r, opcode, &data) {
                    read_error = Some(format!("{e:#}"));
                    break;
                }
            }
            Err(e) => {
                read_error = Some(e.to_string());
                break;
            }
        }
    }
    if let Some(e) = &read_error {
        r.error(format!("reading failed (corrupt or truncated file?): {e}"));
    }

    // Structural checks.
    match &st.header {
        Some(h) => {
            if h.library.is_empty() {
                r.warnings.push("header library is empty".into());
            }
            if !matches!(h.profile.as_str(), "" | "ros1" | "ros2") {
                r.warnings
                    .push(format!("unusual profile {:?} (expected empty)", h.profile));
            }
        }
        None => r.error("no header record".into()),
    }
    if !st.data_end {
        r.error("no DataEnd record (file not finished)".into());
    }
    match &st.footer {
        None => r.error("no footer (file not finished)".into()),
        Some(f) if f.summary_start == 0 => {
            r.error("footer has no summary section (file is not indexed)".into())
        }
        _ => {}
    }
    if st.chunk_indexes.is_empty() && st.message_count > 0 {
        r.error("no chunk indexes: Foxglove would treat the file as unindexed".into());
    }
    for (id, c) in &st.channels {
        if c.count > 0 && !c.in_summary {
            r.error(format!(
                "channel {id} ({}) is missing from the summary",
                c.topic
            ));
        }
        if c.in_summary && !c.in_data {
            r.warnings
                .push(format!("channel {id} ({}) is only in the summary", c.topic));
        }
        let schema = st.schemas.get(&c.schema_id);
        if c.count > 0 && c.schema_id != 0 && schema.is_some_and(|s| !s.3) {
            r.error(format!("schema of {} is missing from the summary", c.topic));
        }
        if c.message_encoding == "json" {
            match schema {
                Some((_, enc, ..)) if enc != "jsonschema" => r.error(format!(
                    "{}: JSON channel with schema encoding {enc:?} (expected jsonschema)",
                    c.topic
                )),
                None if c.schema_id != 0 => {}
                None => r.warnings.push(format!(
                    "{}: schemaless JSON (the 3D panel cannot recognise it)",
                    c.topic
                )),
                _ => {}
            }
        }
        if let (Some(expected), Some((name, ..))) = (expected_schema(&c.topic), schema)
            && name != expected
        {
            r.error(format!(
                "{}: schema {name:?}, expected {expected:?}",
                c.topic
            ));
        }
    }
    match st.statistics.as_slice() {
        [] => r.error("no statistics record".into()),
        [s] => {
            if s.message_count != st.message_count {
                r.error(format!(
                    "statistics count {} messages, the file has {}",
                    s.message_count, st.message_count
                ));
            }
            for (id, c) in &st.channels {
                let n = s.channel_message_counts.get(id).copied().unwrap_or(0);
                if n != c.count {
                    r.error(format!(
                        "statistics count {n} messages on {}, the file has {}",
                        c.topic, c.count
                    ));
                }
            }
            if st.message_count > 0
                && (Some(s.message_start_time) != st.first_ns || s.message_end_time != st.last_ns)
            {
                r.error("statistics start/end times differ from the messages".into());
            }
            if s.chunk_count as usize != st.chunk_indexes.len() {
                r.error(format!(
                    "statistics count {} chunks, the summary indexes {}",
                    s.chunk_count,
                    st.chunk_indexes.len()
                ));
            }
        }
        _ => r.error("more than one statistics record".into()),
    }
    let mut indexed_counts = BTreeMap::new();
    if read_error.is_none() {
        match check_indexes(path, &st, &mut r) {
            Ok(c) => indexed_counts = c,
            Err(e) => r.error(format!("cannot read the indexes: {e:#}")),
        }
        for (id, c) in &st.channels {
            let n = indexed_counts.get(id).copied().unwrap_or(0);
            if n != c.count {
                r.error(format!(
                    "message indexes list {n} messages on {}, the file has {}",
                    c.topic, c.count
                ));
            }
        }
    }
    if st.nulls > 0 {
        r.error(format!(
            "{} null (non-finite) values in JSON messages",
            st.nulls
        ));
    }
    if st.timestamp_mismatches > 1 {
        r.error(format!(
            "{} JSON timestamps differ from their log times",
            st.timestamp_mismatches
        ));
    }
    // Frame tree: every frame reachable from the root `world`.
    if !st.tf_edges.is_empty() {
        let mut reached = BTreeSet::from(["world".to_string()]);
        loop {
            let before = reached.len();
            for (p, c) in &st.tf_edges {
                if reached.contains(p) {
                    reached.insert(c.clone());
                }
            }
            if reached.len() == before {
                break;
            }
        }
        let frames: BTreeSet<&String> = st
            .tf_edges
            .iter()
            .flat_map(|(p, c)| [p, c])
            .chain(&st.scene_frames)
            .collect();
        let unreachable: Vec<String> = frames
            .into_iter()
            .filter(|f| !reached.contains(*f))
            .cloned()
            .collect();
        if !unreachable.is_empty() {
            r.error(format!(
                "frames not reachable from `world` through /tf: {}",
                unreachable.join(", ")
            ));
        }
    }

    // Report.
    let mut out = String::new();
    let _ = writeln!(out, "file: {} ({size} bytes)", path.display());
    if let Some(h) = &st.header {
        let _ = writeln!(
            out,
            "header: profile {:?}, library {:?}",
            h.profile, h.library
        );
    }
    let compressions: BTreeSet<&str> = st
        .chunk_indexes
        .iter()
        .map(|c| {
            if c.compression.is_empty() {
                "none"
            } else {
                c.compression.as_str()
            }
        })
        .collect();
    let _ = writeln!(
        out,
        "messages: {} in {} chunks ({}), {} message index records",
        st.message_count,
        st.chunk_indexes.len(),
        compressions.into_iter().collect::<Vec<_>>().join(", "),
        st.message_index_records
    );
    if let Some(first) = st.first_ns {
        let _ = writeln!(
            out,
            "time range: {} .. {} (duration {})",
            fmt_s(first),
            fmt_s(st.last_ns),
            fmt_s(st.last_ns - first)
        );
    }
    let _ = writeln!(out, "channels:");
    let _ = writeln!(
        out,
        "  {:>3}  {:<12} {:<26} {:<6} {:>9} {:>10}",
        "id", "topic", "schema", "enc", "messages", "rate"
    );
    for (id, c) in &st.channels {
        let schema = st
            .schemas
            .get(&c.schema_id)
            .map_or("(none)", |s| s.0.as_str());
        let rate = if c.count > 1 && c.last_ns > c.first_ns {
            format!(
                "{:.1} Hz",
                (c.count - 1) as f64 / ((c.last_ns - c.first_ns) as f64 * 1e-9)
            )
        } else {
            "-".into()
        };
        let _ = writeln!(
            out,
            "  {id:>3}  {:<12} {:<26} {:<6} {:>9} {:>10}",
            c.topic, schema, c.message_encoding, c.count, rate
        );
    }
    let _ = writeln!(out, "metadata:");
    for m in &st.metadata {
        let _ = writeln!(out, "  {} ({} keys)", m.name, m.metadata.len());
        if args.metadata {
            for (k, v) in &m.metadata {
                let _ = writeln!(out, "    {k} = {v}");
            }
        }
    }
    let _ = writeln!(out, "attachments:");
    for (name, media, len) in &st.attachments {
        let _ = writeln!(out, "  {name} ({media}, {len} bytes)");
    }
    if !st.tf_edges.is_empty() {
        let _ = writeln!(
            out,
            "frames: {}",
            st.tf_edges
                .iter()
                .map(|(p, c)| format!("{p}->{c}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(out, "checks:");
    let checks = [
        "magic, header, DataEnd and footer present",
        "CRCs: chunks, data section, summary section, attachments",
        "indexed: chunk indexes match the chunks, message indexes cover every message, schemas and channels in the summary",
        "statistics match the messages",
        "schema names and encodings (json + jsonschema, foxglove.* / ridesim.*)",
        "log times above 0, non-decreasing, publish time = log time",
        "JSON timestamps equal log times, no null (non-finite) values",
        "frame tree connected from `world`",
    ];
    for c in checks {
        let _ = writeln!(out, "  - {c}");
    }
    for w in &r.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    for e in &r.errors {
        let _ = writeln!(out, "error: {e}");
    }
    let _ = writeln!(
        out,
        "result: {} ({} errors, {} warnings)",
        if r.errors.is_empty() { "OK" } else { "FAILED" },
        r.errors.len(),
        r.warnings.len()
    );
    print!("{out}");
    if !r.errors.is_empty() {
        bail!(
            "{}: {} check(s) failed, first: {}",
            path.display(),
            r.errors.len(),
            r.errors[0]
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_zlib() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn nulls_and_timestamps_are_found() {
        let v: Value = serde_json::from_str(
            r#"{"timestamp":{"sec":1,"nsec":5},"transforms":[{"timestamp":{"sec":2,"nsec":0},"x":null}]}"#,
        )
        .unwrap();
        assert_eq!(count_nulls(&v), 1);
        assert_eq!(
            timestamps(&v),
            vec![Some(1_000_000_005), Some(2_000_000_000)]
        );
    }
}
