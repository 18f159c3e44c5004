//! The MCAP file checker, a small `mcap doctor`: [`check_file`] reads an MCAP file and returns a
//! [`FileCheck`], what the file holds (channels, counts, time range, metadata, attachments, the
//! `/tf` frame tree) and what is wrong with it ([`FileCheck::errors`], [`FileCheck::warnings`]).
//!
//! The checks ([`CHECKS`]): magic, header, DataEnd and footer present; CRCs of the chunks, the
//! data section, the summary section and the attachments; indexes (chunk indexes match their
//! chunks, message indexes cover every message, schemas and channels repeated in the summary);
//! statistics; schema names and encodings; log times (above zero, non-decreasing, publish time =
//! log time); JSON `timestamp` fields equal to the log times; no `null` (non-finite) values; the
//! `/tf` frame tree connected from `world`.
//!
//! The file is streamed: memory stays bounded by the largest chunk (or attachment), and a corrupt
//! record length never allocates more than the file's size.

use mcap::records::{self, Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::Serialize;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{self, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use crate::error::{RecordError, RecordResult};

/// What [`check_file`] checks, one line per group (for reports).
pub const CHECKS: [&str; 8] = [
    "magic, header, DataEnd and footer present",
    "CRCs: chunks, data section, summary section, attachments",
    "indexed: chunk indexes match the chunks, message indexes cover every message, schemas and channels in the summary",
    "statistics match the messages",
    "schema names and encodings (json + jsonschema, foxglove.* / ridesim.*)",
    "log times above 0, non-decreasing, publish time = log time",
    "JSON timestamps equal log times, no null (non-finite) values",
    "frame tree connected from `world`",
];

/// At most this many errors are kept; one more says that further errors were left out.
const MAX_ERRORS: usize = 50;

/// The result of checking an MCAP file: its contents and the findings.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
#[non_exhaustive]
pub struct FileCheck {
    /// Size of the file, bytes.
    pub size_bytes: u64,
    /// The header record, if the file has one.
    pub header: Option<HeaderInfo>,
    /// Messages in the data section.
    pub message_count: u64,
    /// Chunks listed by the summary's chunk indexes.
    pub chunk_count: usize,
    /// Compressions of the indexed chunks (`"none"` for uncompressed chunks).
    pub compressions: BTreeSet<String>,
    /// Message index records in the file.
    pub message_index_records: u64,
    /// Log times of the first and the last message (none if the file has no messages).
    pub time_range: Option<TimeRange>,
    /// Channels, by id.
    pub channels: Vec<ChannelSummary>,
    /// Metadata records of the data section, in file order.
    pub metadata: Vec<MetadataInfo>,
    /// Attachments, in file order.
    pub attachments: Vec<AttachmentInfo>,
    /// Edges of the `/tf` frame tree, sorted.
    pub frames: Vec<FrameEdge>,
    /// What is wrong with the file (at most 50, then "(further errors not shown)").
    pub errors: Vec<String>,
    /// What is unusual but not wrong.
    pub warnings: Vec<String>,
}

/// The header record.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub struct HeaderInfo {
    /// Profile (ridesim writes an empty profile).
    pub profile: String,
    /// Library that wrote the file.
    pub library: String,
}

/// First and last log time, ns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct TimeRange {
    /// Log time of the first message, ns.
    pub start_ns: u64,
    /// Log time of the last message, ns.
    pub end_ns: u64,
}

impl TimeRange {
    /// `end_ns - start_ns` (0 if the times go backwards).
    pub fn duration_ns(&self) -> u64 {
        self.end_ns.saturating_sub(self.start_ns)
    }
}

/// One channel.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
#[non_exhaustive]
pub struct ChannelSummary {
    /// Channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Schema name (none for a schemaless channel or an unknown schema id).
    pub schema_name: Option<String>,
    /// Message encoding (`json` for ridesim).
    pub message_encoding: String,
    /// Messages on the channel.
    pub message_count: u64,
    /// Log times of its first and last message (none if it has no messages).
    pub time_range: Option<TimeRange>,
}

impl ChannelSummary {
    /// Mean message rate, Hz: (messages − 1) / (last − first log time); none for fewer than two
    /// messages or a zero time span.
    pub fn rate_hz(&self) -> Option<f64> {
        let r = self.time_range?;
        (self.message_count > 1 && r.end_ns > r.start_ns)
            .then(|| (self.message_count - 1) as f64 / (r.duration_ns() as f64 * 1e-9))
    }
}

/// One metadata record.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub struct MetadataInfo {
    /// Record name (`settings`, `summary`, ...).
    pub name: String,
    /// Its key-value pairs.
    pub metadata: BTreeMap<String, String>,
}

/// One attachment.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub struct AttachmentInfo {
    /// Attachment name.
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Size of its data, bytes.
    pub size_bytes: u64,
}

/// One `/tf` edge, `parent → child`.
#[derive(Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct FrameEdge {
    /// Parent frame id.
    pub parent: String,
    /// Child frame id.
    pub child: String,
}

impl FileCheck {
    /// True if no check failed (warnings allowed).
    pub fn is_ok(&self) -> bool {
        self.errors.is_empty()
    }

    /// The channel of `topic`.
    pub fn channel(&self, topic: &str) -> Option<&ChannelSummary> {
        self.channels.iter().find(|c| c.topic == topic)
    }

    /// The first metadata record named `name`.
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|m| m.name == name)
            .map(|m| &m.metadata)
    }

    fn error(&mut self, msg: String) {
        if self.errors.len() < MAX_ERRORS {
            self.errors.push(msg);
        } else if self.errors.len() == MAX_ERRORS {
            self.errors.push("(further errors not shown)".into());
        }
    }
}

/// Checks the MCAP file at `path`, like a small `mcap doctor`: every group of [`CHECKS`] (magic,
/// header, DataEnd and footer; CRCs of chunks, data section, summary section and attachments;
/// chunk and message indexes; statistics; schema names and encodings; log times; JSON
/// timestamps equal to log times; no `null` values; the `/tf` tree connected from `world`).
///
/// The file is streamed: memory stays bounded by the largest chunk or attachment, and a
/// corrupt length never allocates more than the file's size. A bad chunk CRC, a truncation or a
/// record the reader cannot frame stops the reading (the first error then says so); a bad
/// attachment, data section or summary section CRC, or a record that does not parse, is
/// reported and the rest of the file still checked.
///
/// # Errors
/// [`RecordError::Io`] (naming the path) if the file cannot be opened or read. A corrupt or
/// truncated file is not an error: it gives a [`FileCheck`] with [`FileCheck::errors`].
pub fn check_file(path: &Path) -> RecordResult<FileCheck> {
    let io_err = |what: &'static str| {
        move |source| RecordError::Io {
            what,
            path: path.to_owned(),
            source,
        }
    };
    if path.is_dir() {
        return Err(io_err("cannot open MCAP file")(io::Error::new(
            io::ErrorKind::IsADirectory,
            "it is a directory",
        )));
    }
    let file = File::open(path).map_err(io_err("cannot open MCAP file"))?;
    check_reader(file).map_err(io_err("cannot read MCAP file"))
}

/// Checks an MCAP file held in memory.
pub fn check_bytes(bytes: &[u8]) -> FileCheck {
    check_reader(Cursor::new(bytes)).expect("reading from memory cannot fail")
}

/// Checks the MCAP file read from `reader` (from its start).
///
/// # Errors
/// An I/O error of the reader while streaming the file. Truncated or corrupt data is not an
/// error: it gives a [`FileCheck`] with [`FileCheck::errors`].
pub fn check_reader<R: Read + Seek>(mut reader: R) -> io::Result<FileCheck> {
    let size = reader.seek(SeekFrom::End(0))?;
    reader.seek(SeekFrom::Start(0))?;
    let mut st = State::default();
    let mut out = FileCheck {
        size_bytes: size,
        ..FileCheck::default()
    };
    let mut failure = stream(&mut reader, size, &mut st, &mut out, Pass::Whole)?;
    // A bad data or summary CRC is found at the end of its section, once every record in it has
    // been read: report it and read on, so that the rest of the file is still checked.
    if let Some(mcap::McapError::BadDataCrc { saved, calculated }) = failure {
        out.error(format!(
            "data section CRC mismatch (stored {saved:08x}, computed {calculated:08x})"
        ));
        reader.seek(SeekFrom::Start(0))?;
        failure = stream(&mut reader, size, &mut st, &mut out, Pass::Summary)?;
    }
    if let Some(mcap::McapError::BadSummaryCrc { saved, calculated }) = failure {
        out.error(format!(
            "summary section CRC mismatch (stored {saved:08x}, computed {calculated:08x})"
        ));
        failure = None;
        match read_footer(&mut reader, size) {
            Ok(footer) => st.footer = Some(footer),
            Err(e) => out.error(format!("cannot read the footer: {e}")),
        }
    }
    let read_error = failure.map(|e| mcap_error(&e));
    if let Some(e) = &read_error {
        // The root cause goes first (and past the cap): what was found before it in the same
        // chunk may be its consequence (records decoded from corrupt bytes).
        out.errors.insert(
            0,
            format!("reading failed (corrupt or truncated file?): {e}"),
        );
    }
    st.structure(&mut out);
    if read_error.is_none() {
        match check_indexes(&mut reader, size, &st, &mut out) {
            Ok(counts) => {
                for c in st.channels.values() {
                    let n = counts.get(&c.id).copied().unwrap_or(0);
                    if n != c.count {
                        out.error(format!(
                            "message indexes list {n} messages on {}, the file has {}",
                            c.topic, c.count
                        ));
                    }
                }
            }
            Err(e) => out.error(format!("cannot read the indexes: {e}")),
        }
    }
    st.values(&mut out);
    st.into_report(&mut out);
    Ok(out)
}

/// What a streaming pass reads.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Pass {
    /// The whole file, with every CRC checked.
    Whole,
    /// The file again without the data section CRC, skipping the data section's records (they
    /// were read in the first pass): the summary after a bad data section CRC.
    Summary,
}

/// Streams the file through the reader, feeding every record to `st`. Returns the reader's
/// error, if any (reading stops there).
fn stream<R: Read>(
    reader: &mut R,
    size: u64,
    st: &mut State,
    out: &mut FileCheck,
    pass: Pass,
) -> io::Result<Option<mcap::McapError>> {
    let mut linear = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(pass == Pass::Whole)
            .with_validate_summary_section_crc(true)
            // The second pass need not decompress the chunks: it skips them.
            .with_emit_chunks(pass == Pass::Summary)
            // No record can be longer than the file: a corrupt length must not allocate more.
            .with_record_length_limit(usize::try_from(size).unwrap_or(usize::MAX)),
    );
    while let Some(event) = linear.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let got = reader.read(linear.insert(n))?;
                linear.notify_read(got);
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                if pass == Pass::Whole || st.in_summary || opcode == op::DATA_END {
                    st.record(out, opcode, data);
                }
            }
            Err(e) => return Ok(Some(e)),
        }
    }
    Ok(None)
}

/// Reads the footer (at its fixed place before the end magic) and checks the end magic.
fn read_footer<R: Read + Seek>(f: &mut R, size: u64) -> Result<records::Footer, IndexError> {
    const FOOTER_RECORD: u64 = 9 + 20; // opcode, length, then 8 + 8 + 4 bytes
    let magic_len = mcap::MAGIC.len() as u64;
    let offset = size
        .checked_sub(FOOTER_RECORD + magic_len)
        .ok_or_else(|| IndexError::Other("file too short for a footer".into()))?;
    let (opcode, body) = read_record_at(f, size, offset)?;
    let Record::Footer(footer) = mcap::parse_record(opcode, &body)? else {
        return Err(IndexError::Other(format!(
            "opcode 0x{opcode:02x} where the footer should be"
        )));
    };
    let mut magic = vec![0u8; mcap::MAGIC.len()];
    f.read_exact(&mut magic)?;
    if magic != mcap::MAGIC {
        return Err(IndexError::Other("no magic at the end of the file".into()));
    }
    Ok(footer)
}

/// What is collected while streaming, beyond what the report keeps.
#[derive(Default)]
struct State {
    header: Option<records::Header>,
    schemas: BTreeMap<u16, SchemaInfo>,
    channels: BTreeMap<u16, ChannelInfo>,
    message_count: u64,
    first_ns: Option<u64>,
    last_ns: u64,
    statistics: Vec<records::Statistics>,
    chunk_indexes: Vec<records::ChunkIndex>,
    message_index_records: u64,
    data_end: bool,
    footer: Option<records::Footer>,
    in_summary: bool,
    nulls: u64,
    timestamp_mismatches: u64,
    tf_edges: BTreeSet<(String, String)>,
    scene_frames: BTreeSet<String>,
}

struct SchemaInfo {
    name: String,
    encoding: String,
    in_summary: bool,
}

#[derive(Default)]
struct ChannelInfo {
    id: u16,
    topic: String,
    schema_id: u16,
    message_encoding: String,
    in_data: bool,
    in_summary: bool,
    count: u64,
    first_ns: u64,
    last_ns: u64,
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

/// An MCAP error and its sources, joined by ": " (a source already in the message is not repeated).
fn mcap_error(e: &mcap::McapError) -> String {
    let mut s = e.to_string();
    let mut cur = std::error::Error::source(e);
    while let Some(c) = cur {
        let msg = c.to_string();
        if !s.contains(&msg) {
            s.push_str(": ");
            s.push_str(&msg);
        }
        cur = c.source();
    }
    s
}

/// The name of an attachment record (log time, create time, then the name as a u32-prefixed
/// string), or `?` if it cannot be read.
fn attachment_name(fields: &[u8]) -> String {
    let name = fields.get(16..20).and_then(|len| {
        let len = u32::from_le_bytes(len.try_into().ok()?) as usize;
        fields.get(20..20usize.checked_add(len)?)
    });
    name.map_or_else(|| "?".into(), |n| String::from_utf8_lossy(n).into_owned())
}

/// The CRC-32 (IEEE, as zlib) MCAP uses.
fn crc32(data: &[u8]) -> u32 {
    crc32fast::hash(data)
}

impl State {
    fn message(&mut self, r: &mut FileCheck, h: &records::MessageHeader, data: &[u8]) {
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
        let topic = &ch.topic;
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
        for tr in v
            .get("transforms")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            if let (Some(p), Some(c)) = (
                tr.get("parent_frame_id").and_then(Value::as_str),
                tr.get("child_frame_id").and_then(Value::as_str),
            ) && !self.tf_edges.contains(&(p.to_string(), c.to_string()))
            {
                self.tf_edges.insert((p.to_string(), c.to_string()));
            }
        }
        for e in v
            .get("entities")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            if let Some(f) = e.get("frame_id").and_then(Value::as_str)
                && !self.scene_frames.contains(f)
            {
                self.scene_frames.insert(f.to_string());
            }
        }
    }

    /// One record, framed by the reader. A record that does not parse is reported and skipped
    /// (its length is known, so the records after it are still read).
    fn record(&mut self, r: &mut FileCheck, opcode: u8, body: &[u8]) {
        let mut copy = Vec::new();
        let body = if opcode == op::ATTACHMENT && body.len() >= 4 {
            // The CRC covers every field before it; checked here so that an attachment with a
            // bad CRC is still listed (the parser refuses it).
            let (fields, stored) = body.split_at(body.len() - 4);
            let stored = u32::from_le_bytes(stored.try_into().expect("4 bytes"));
            let computed = crc32(fields);
            if stored == 0 || stored == computed {
                body
            } else {
                r.error(format!(
                    "attachment {} CRC mismatch (stored {stored:08x}, computed {computed:08x})",
                    attachment_name(fields)
                ));
                copy.extend_from_slice(fields);
                copy.extend_from_slice(&[0; 4]);
                &copy
            }
        } else {
            body
        };
        let record = match mcap::parse_record(opcode, body) {
            Ok(record) => record,
            Err(e) => {
                r.error(format!(
                    "malformed record (opcode 0x{opcode:02x}): {}",
                    mcap_error(&e)
                ));
                return;
            }
        };
        match record {
            Record::Header(h) => self.header = Some(h),
            Record::Schema { header, .. } => {
                if header.id == 0 {
                    r.error("schema with id 0 (reserved)".into());
                }
                let e = self.schemas.entry(header.id).or_insert_with(|| SchemaInfo {
                    name: header.name.clone(),
                    encoding: header.encoding.clone(),
                    in_summary: false,
                });
                if e.name != header.name || e.encoding != header.encoding {
                    r.error(format!("schema {} records differ", header.id));
                }
                e.in_summary |= self.in_summary;
            }
            Record::Channel(c) => {
                if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
                    r.error(format!(
                        "channel {} references unknown schema {}",
                        c.topic, c.schema_id
                    ));
                }
                let e = self.channels.entry(c.id).or_insert_with(|| ChannelInfo {
                    id: c.id,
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
                if self.in_summary {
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
            Record::Attachment { header, data, .. } => {
                r.attachments.push(AttachmentInfo {
                    name: header.name,
                    media_type: header.media_type,
                    size_bytes: data.len() as u64,
                });
            }
            Record::Statistics(s) => self.statistics.push(s),
            Record::Metadata(m) if !self.in_summary => r.metadata.push(MetadataInfo {
                name: m.name,
                metadata: m.metadata,
            }),
            Record::DataEnd(_) => {
                self.data_end = true;
                self.in_summary = true;
            }
            Record::Footer(f) => self.footer = Some(f),
            _ => {}
        }
    }

    /// Header, DataEnd, footer, summary, schemas and statistics.
    fn structure(&self, r: &mut FileCheck) {
        match &self.header {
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
        if !self.data_end {
            r.error("no DataEnd record (file not finished)".into());
        }
        match &self.footer {
            None => r.error("no footer (file not finished)".into()),
            Some(f) if f.summary_start == 0 => {
                r.error("footer has no summary section (file is not indexed)".into())
            }
            _ => {}
        }
        if self.chunk_indexes.is_empty() && self.message_count > 0 {
            r.error("no chunk indexes: Foxglove would treat the file as unindexed".into());
        }
        for (id, c) in &self.channels {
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
            let schema = self.schemas.get(&c.schema_id);
            if c.count > 0 && c.schema_id != 0 && schema.is_some_and(|s| !s.in_summary) {
                r.error(format!("schema of {} is missing from the summary", c.topic));
            }
            if c.message_encoding == "json" {
                match schema {
                    Some(s) if s.encoding != "jsonschema" => r.error(format!(
                        "{}: JSON channel with schema encoding {:?} (expected jsonschema)",
                        c.topic, s.encoding
                    )),
                    None if c.schema_id != 0 => {}
                    None => r.warnings.push(format!(
                        "{}: schemaless JSON (the 3D panel cannot recognise it)",
                        c.topic
                    )),
                    _ => {}
                }
            }
            if let (Some(expected), Some(s)) = (expected_schema(&c.topic), schema)
                && s.name != expected
            {
                r.error(format!(
                    "{}: schema {:?}, expected {expected:?}",
                    c.topic, s.name
                ));
            }
        }
        match self.statistics.as_slice() {
            [] => r.error("no statistics record".into()),
            [s] => {
                if s.message_count != self.message_count {
                    r.error(format!(
                        "statistics count {} messages, the file has {}",
                        s.message_count, self.message_count
                    ));
                }
                for c in self.channels.values() {
                    let n = s.channel_message_counts.get(&c.id).copied().unwrap_or(0);
                    if n != c.count {
                        r.error(format!(
                            "statistics count {n} messages on {}, the file has {}",
                            c.topic, c.count
                        ));
                    }
                }
                if self.message_count > 0
                    && (Some(s.message_start_time) != self.first_ns
                        || s.message_end_time != self.last_ns)
                {
                    r.error("statistics start/end times differ from the messages".into());
                }
                if s.chunk_count as usize != self.chunk_indexes.len() {
                    r.error(format!(
                        "statistics count {} chunks, the summary indexes {}",
                        s.chunk_count,
                        self.chunk_indexes.len()
                    ));
                }
            }
            _ => r.error("more than one statistics record".into()),
        }
    }

    /// Non-finite values, JSON timestamps and the frame tree.
    fn values(&self, r: &mut FileCheck) {
        if self.nulls > 0 {
            r.error(format!(
                "{} null (non-finite) values in JSON messages",
                self.nulls
            ));
        }
        if self.timestamp_mismatches > 1 {
            r.error(format!(
                "{} JSON timestamps differ from their log times",
                self.timestamp_mismatches
            ));
        }
        // Frame tree: every frame reachable from the root `world`.
        if self.tf_edges.is_empty() {
            return;
        }
        let mut reached = BTreeSet::from(["world"]);
        loop {
            let before = reached.len();
            for (p, c) in &self.tf_edges {
                if reached.contains(p.as_str()) {
                    reached.insert(c);
                }
            }
            if reached.len() == before {
                break;
            }
        }
        let frames: BTreeSet<&str> = self
            .tf_edges
            .iter()
            .flat_map(|(p, c)| [p.as_str(), c.as_str()])
            .chain(self.scene_frames.iter().map(String::as_str))
            .collect();
        let unreachable: Vec<&str> = frames
            .into_iter()
            .filter(|f| !reached.contains(f))
            .collect();
        if !unreachable.is_empty() {
            r.error(format!(
                "frames not reachable from `world` through /tf: {}",
                unreachable.join(", ")
            ));
        }
    }

    /// Moves what the report shows into it.
    fn into_report(self, r: &mut FileCheck) {
        r.header = self.header.map(|h| HeaderInfo {
            profile: h.profile,
            library: h.library,
        });
        r.message_count = self.message_count;
        r.chunk_count = self.chunk_indexes.len();
        r.compressions = self
            .chunk_indexes
            .iter()
            .map(|c| match c.compression.as_str() {
                "" => "none".to_string(),
                other => other.to_string(),
            })
            .collect();
        r.message_index_records = self.message_index_records;
        r.time_range = self.first_ns.map(|start_ns| TimeRange {
            start_ns,
            end_ns: self.last_ns,
        });
        r.channels = self
            .channels
            .into_values()
            .map(|c| ChannelSummary {
                id: c.id,
                schema_name: self.schemas.get(&c.schema_id).map(|s| s.name.clone()),
                topic: c.topic,
                message_encoding: c.message_encoding,
                message_count: c.count,
                time_range: (c.count > 0).then_some(TimeRange {
                    start_ns: c.first_ns,
                    end_ns: c.last_ns,
                }),
            })
            .collect();
        r.frames = self
            .tf_edges
            .into_iter()
            .map(|(parent, child)| FrameEdge { parent, child })
            .collect();
    }
}

/// Expected schema of each ridesim topic.
fn expected_schema(topic: &str) -> Option<&'static str> {
    crate::schemas::TOPICS
        .iter()
        .find(|(t, _)| *t == topic)
        .map(|(_, s)| *s)
}

/// Why a record could not be read back through an index.
enum IndexError {
    Io(io::Error),
    Mcap(mcap::McapError),
    Other(String),
}

impl std::fmt::Display for IndexError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IndexError::Io(e) => e.fmt(f),
            IndexError::Mcap(e) => f.write_str(&mcap_error(e)),
            IndexError::Other(s) => f.write_str(s),
        }
    }
}

impl From<io::Error> for IndexError {
    fn from(e: io::Error) -> Self {
        IndexError::Io(e)
    }
}

impl From<mcap::McapError> for IndexError {
    fn from(e: mcap::McapError) -> Self {
        IndexError::Mcap(e)
    }
}

/// Reads the record at `offset`: (opcode, body). The length is checked against the file size
/// before anything is allocated.
fn read_record_at<R: Read + Seek>(
    f: &mut R,
    size: u64,
    offset: u64,
) -> Result<(u8, Vec<u8>), IndexError> {
    f.seek(SeekFrom::Start(offset))?;
    let mut head = [0u8; 9];
    f.read_exact(&mut head)?;
    let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
    if offset.saturating_add(9).saturating_add(len) > size {
        return Err(IndexError::Other(format!(
            "record at offset {offset} claims {len} bytes"
        )));
    }
    let mut body = vec![0u8; len as usize];
    f.read_exact(&mut body)?;
    Ok((head[0], body))
}

/// Checks every chunk index against its chunk and message indexes; returns per-channel
/// message counts from the message indexes.
fn check_indexes<R: Read + Seek>(
    f: &mut R,
    size: u64,
    st: &State,
    r: &mut FileCheck,
) -> Result<BTreeMap<u16, u64>, IndexError> {
    let mut counts = BTreeMap::new();
    for (k, ci) in st.chunk_indexes.iter().enumerate() {
        let (opcode, body) = read_record_at(f, size, ci.chunk_start_offset)?;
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
            return Err(IndexError::Other(format!("chunk {k} did not parse")));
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
            let (opcode, body) = read_record_at(f, size, offset)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_zlib() {
        // The CRC-32 (IEEE) check value.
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

    #[test]
    fn errors_are_capped() {
        let mut c = FileCheck::default();
        for k in 0..60 {
            c.error(format!("e{k}"));
        }
        assert_eq!(c.errors.len(), MAX_ERRORS + 1);
        assert_eq!(c.errors[MAX_ERRORS], "(further errors not shown)");
        assert!(!c.is_ok());
    }

    #[test]
    fn empty_and_garbage_input_are_findings_not_errors() {
        for bytes in [&b""[..], b"not an mcap file at all"] {
            let c = check_bytes(bytes);
            assert!(!c.is_ok());
            assert!(c.errors[0].starts_with("reading failed"), "{:?}", c.errors);
        }
    }
}
