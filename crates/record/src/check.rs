//! The MCAP file checker, a small `mcap doctor`: [`check_file`] reads an MCAP file and returns a
//! [`FileCheck`], what the file holds (channels, counts, time range, metadata, attachments, the
//! `/tf` frame tree) and what is wrong with it ([`FileCheck::errors`], [`FileCheck::warnings`]).
//!
//! The checks ([`CHECKS`]): magic, header, DataEnd and footer present; CRCs of the chunks, the
//! data section, the summary section and the attachments; indexes (chunk indexes match their
//! chunks, message indexes cover every message, schemas and channels repeated in the summary);
//! statistics; schema names and encodings; log times (above zero, non-decreasing, publish time =
//! log time); every message decoded (JSON, or ridesim's CDR by its layout) with its `timestamp`
//! fields equal to the log time and no `null` (non-finite) values; the `/tf` frame tree
//! connected from `world`.
//!
//! The file is streamed: memory stays bounded by the largest chunk (or attachment), and no length
//! read from the file is allocated before it is checked against the bytes left and the stated
//! limits ([`FileCheck::MAX_RECORD_BYTES`], [`FileCheck::MAX_CHUNK_UNCOMPRESSED_BYTES`],
//! [`FileCheck::MAX_ZSTD_RATIO`], [`FileCheck::MAX_LZ4_RATIO`]); the work is bounded too
//! ([`FileCheck::MAX_DECOMPRESSION_RATIO`], [`FileCheck::MAX_RECORDS`]). Non-seekable input is
//! read into memory up to [`FileCheck::MAX_STREAM_BYTES`], once its first 8 bytes are the MCAP
//! magic (data that is not MCAP is reported from them). [`read_mcap_bytes`] reads a whole file
//! into memory the same way for readers that need it, within [`MAX_IN_MEMORY_BYTES`].

use mcap::records::{self, Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::Serialize;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{self, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use crate::encoder::Topic;
use crate::error::{RecordError, RecordResult};

/// What [`check_file`] checks, one line per group (for reports).
pub const CHECKS: [&str; 8] = [
    "magic, header, DataEnd and footer present",
    "CRCs: chunks, data section, summary section, attachments",
    "indexed: chunk indexes match the chunks, message indexes cover every message, schemas and channels in the summary",
    "statistics match the messages",
    "schema names and encodings (json + jsonschema: foxglove.* / ridesim.*; cdr + ros2msg: ridesim_msgs/msg/*, the shipped text)",
    "log times above 0, non-decreasing, publish time = log time",
    "message timestamps equal log times, no null (non-finite) values, CDR layouts",
    "frame tree connected from `world`",
];

/// At most this many errors are kept; one more says that further errors were left out.
const MAX_ERRORS: usize = 50;

/// At most this many warnings are kept; one more says that further warnings were left out.
const MAX_WARNINGS: usize = 50;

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
    /// What is unusual but not wrong (at most 50, then "(further warnings not shown)").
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
    /// Message encoding (`json`, or `cdr` for ridesim's signal topics).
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

    fn warning(&mut self, msg: String) {
        if self.warnings.len() < MAX_WARNINGS {
            self.warnings.push(msg);
        } else if self.warnings.len() == MAX_WARNINGS {
            self.warnings.push("(further warnings not shown)".into());
        }
    }
}

/// The limits that bound what a hostile file can make the checker allocate or do. Reaching one
/// is an error finding (the file is not checked further), never an allocation or a loop of the
/// size the file claims.
impl FileCheck {
    /// Longest record read into memory outside a chunk (a whole chunk record with its compressed
    /// data, an attachment, an index): 256 MiB. A record is also never longer than the file; a
    /// longer one is a finding. Input is read in pieces of at most 1 MiB, so a record claiming
    /// more bytes than the file holds allocates no more than the file's size.
    pub const MAX_RECORD_BYTES: u64 = 256 << 20;
    /// Largest `uncompressed_size` of a chunk: 256 MiB (ridesim writes 4 MiB chunks, the mcap
    /// writers 768 KiB to a few MiB). A larger claim is a finding, not an allocation; the
    /// decompressed data is also never allowed to grow past the claim.
    pub const MAX_CHUNK_UNCOMPRESSED_BYTES: u64 = 256 << 20;
    /// Largest `uncompressed_size / compressed_size` of a zstd chunk: 32768, what zstd reaches at
    /// best (an RLE block: 4 bytes for the 128 KiB block maximum).
    pub const MAX_ZSTD_RATIO: u64 = 32_768;
    /// Largest `uncompressed_size / compressed_size` of an lz4 chunk: 256 (lz4 spends one byte per
    /// 255 bytes of match length, so it cannot exceed 255:1).
    pub const MAX_LZ4_RATIO: u64 = 256;
    /// Work bound on decompression: all the chunks of a file together may decompress to at most
    /// [`Self::MAX_CHUNK_UNCOMPRESSED_BYTES`] plus 1024 times the file's size.
    pub const MAX_DECOMPRESSION_RATIO: u64 = 1024;
    /// Work bound on records: at most 2^27 (134 million) records, chunk contents included, are
    /// read (a one-hour ridesim drive has 22 million).
    pub const MAX_RECORDS: u64 = 1 << 27;
    /// Largest input read from a pipe or another non-seekable file (`ridesim inspect -`): 1 GiB,
    /// held in memory to be checked. More is an I/O error ([`FileCheck::check_stream`]).
    pub const MAX_STREAM_BYTES: u64 = 1 << 30;

    /// Checks MCAP data read to its end from `reader`, for input that cannot seek (standard
    /// input, a pipe, a device): the first 8 bytes are read and checked first, so that data
    /// that is not MCAP (`/dev/urandom`, `/dev/zero`) is reported at once from them (the
    /// findings of [`check_bytes`] on those bytes, `size_bytes` what was read); MCAP data is
    /// then read into memory, at most [`Self::MAX_STREAM_BYTES`], and checked with
    /// [`check_bytes`].
    ///
    /// # Errors
    /// An I/O error of the reader, or [`io::ErrorKind::FileTooLarge`] beyond the limit.
    pub fn check_stream<R: Read>(reader: R) -> io::Result<FileCheck> {
        let bytes = match read_magic_first(reader, Self::MAX_STREAM_BYTES, None)? {
            Ok(bytes) | Err(bytes) => bytes,
        };
        Ok(check_bytes(&bytes))
    }
}

/// Largest MCAP file [`read_mcap_bytes`] reads into memory (for a reader that needs the whole
/// file, such as the Python `read_mcap`): 4 GiB, past a one-hour drive recorded at the default
/// rates (about 2.2 GB). The checker itself streams files and needs no such limit.
pub const MAX_IN_MEMORY_BYTES: u64 = 4 << 30;

/// Reads `reader` to its end in memory, the MCAP magic first: `Err` with the bytes read (at
/// most 8) if they are not the magic, before anything else is read or allocated; `Ok` with all
/// the data otherwise. More than `limit` bytes in all is an [`io::ErrorKind::FileTooLarge`]
/// error (a reader that never ends, such as a device, is read no further than that). `size`,
/// when known (a regular file), is reserved at once, within the limit, once the magic is read.
fn read_magic_first<R: Read>(
    mut reader: R,
    limit: u64,
    size: Option<u64>,
) -> io::Result<Result<Vec<u8>, Vec<u8>>> {
    let magic = mcap::MAGIC.len() as u64;
    let mut bytes = Vec::new();
    reader.by_ref().take(magic).read_to_end(&mut bytes)?;
    if bytes != mcap::MAGIC {
        return Ok(Err(bytes));
    }
    if let Some(size) = size {
        bytes.reserve_exact(usize::try_from(size.min(limit)).unwrap_or(0));
    }
    reader
        .take((limit + 1).saturating_sub(magic))
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(io::Error::new(
            io::ErrorKind::FileTooLarge,
            format!(
                "more than {} MiB from a non-seekable input (pipe): save it to a file and check that",
                limit >> 20
            ),
        ));
    }
    Ok(Ok(bytes))
}

/// Reads the MCAP file at `path` into memory, for a reader that needs the whole file (the
/// Python `read_mcap`), bounded before anything large is allocated: a directory is refused; a
/// regular file larger than `max_bytes` (see [`MAX_IN_MEMORY_BYTES`]) is refused from its size;
/// the first 8 bytes must be the MCAP magic, read and checked before the rest (`/dev/zero`, a
/// sparse file of zeros or any other non-MCAP file is refused at once); a pipe or device is
/// read to at most `max_bytes`.
///
/// # Errors
/// [`RecordError::Io`] naming the path, on one line: the file cannot be opened or read, is a
/// directory, is larger than `max_bytes` ([`io::ErrorKind::FileTooLarge`]) or does not start
/// with the MCAP magic ([`io::ErrorKind::InvalidData`]).
pub fn read_mcap_bytes(path: &Path, max_bytes: u64) -> RecordResult<Vec<u8>> {
    let fail = |source| RecordError::Io {
        what: "cannot read MCAP file",
        path: path.to_owned(),
        source,
    };
    let file = File::open(path).map_err(fail)?;
    let meta = file.metadata().map_err(fail)?;
    if meta.is_dir() {
        return Err(fail(io::Error::new(
            io::ErrorKind::IsADirectory,
            "it is a directory",
        )));
    }
    if meta.is_file() && meta.len() > max_bytes {
        return Err(fail(io::Error::new(
            io::ErrorKind::FileTooLarge,
            format!(
                "{} bytes, more than the {} MiB read into memory at most",
                meta.len(),
                max_bytes >> 20
            ),
        )));
    }
    let not_mcap = |head: &[u8]| {
        fail(io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "not an MCAP file: it starts with {} instead of the MCAP magic {}",
                hex(head),
                hex(mcap::MAGIC)
            ),
        ))
    };
    match read_magic_first(file, max_bytes, meta.is_file().then_some(meta.len())) {
        Ok(Ok(bytes)) => Ok(bytes),
        Ok(Err(head)) => Err(not_mcap(&head)),
        Err(e) if e.kind() == io::ErrorKind::FileTooLarge => Err(fail(io::Error::new(
            io::ErrorKind::FileTooLarge,
            format!(
                "more than the {} MiB read into memory at most",
                max_bytes >> 20
            ),
        ))),
        Err(e) => Err(fail(e)),
    }
}

/// `bytes` in hex, for messages (`89 4d 43 …`; "no bytes" when empty).
fn hex(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "no bytes (an empty file)".into();
    }
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Input is fed to the reader in pieces of at most this many bytes, so that a record claiming
/// more than the file holds grows the buffer only as far as the data goes.
const READ_PIECE: usize = 1 << 20;

/// Checks the MCAP file at `path`, like a small `mcap doctor`: every group of [`CHECKS`] (magic,
/// header, DataEnd and footer; CRCs of chunks, data section, summary section and attachments;
/// chunk and message indexes; statistics; schema names and encodings; log times; message
/// timestamps equal to log times; no `null` values; the `/tf` tree connected from `world`).
///
/// The file is streamed: memory stays bounded by the largest chunk or attachment, and a corrupt
/// length never allocates more than the file's size or the limits of [`FileCheck`]
/// ([`FileCheck::MAX_RECORD_BYTES`], [`FileCheck::MAX_CHUNK_UNCOMPRESSED_BYTES`], ...). A bad
/// chunk CRC, a truncation, a record the reader cannot frame or a limit reached stops the reading
/// (the first error then says so); a bad attachment, data section or summary section CRC, or a
/// record that does not parse, is reported and the rest of the file still checked. A file that
/// cannot seek (a named pipe, `/dev/stdin` fed by a pipe) is read into memory first, at most
/// [`FileCheck::MAX_STREAM_BYTES`].
///
/// What MCAP allows but ridesim never writes (log times 0, out of order or differing from the
/// publish time; no statistics, chunk indexes, message indexes or summary) is an error in a
/// ridesim recording (header library `ridesim-record/…`) and a warning in any other file.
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
    let is_a_directory = || {
        io_err("cannot open MCAP file")(io::Error::new(
            io::ErrorKind::IsADirectory,
            "it is a directory",
        ))
    };
    if path.is_dir() {
        return Err(is_a_directory());
    }
    let file = File::open(path).map_err(io_err("cannot open MCAP file"))?;
    let meta = file.metadata().map_err(io_err("cannot read MCAP file"))?;
    if meta.is_dir() {
        return Err(is_a_directory());
    }
    if !meta.is_file() {
        return FileCheck::check_stream(file).map_err(io_err("cannot read MCAP file"));
    }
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
    let mut st = State {
        size,
        ..State::default()
    };
    let mut out = FileCheck {
        size_bytes: size,
        ..FileCheck::default()
    };
    let mut failure = stream(&mut reader, size, &mut st, &mut out, Pass::Whole)?;
    // A bad data or summary CRC is found at the end of its section, once every record in it has
    // been read: report it and read on, so that the rest of the file is still checked.
    if let Some(Failure::Mcap(mcap::McapError::BadDataCrc { saved, calculated })) = failure {
        out.error(format!(
            "data section CRC mismatch (stored {saved:08x}, computed {calculated:08x})"
        ));
        reader.seek(SeekFrom::Start(0))?;
        failure = stream(&mut reader, size, &mut st, &mut out, Pass::Summary)?;
    }
    if let Some(Failure::Mcap(mcap::McapError::BadSummaryCrc { saved, calculated })) = failure {
        out.error(format!(
            "summary section CRC mismatch (stored {saved:08x}, computed {calculated:08x})"
        ));
        failure = None;
        match read_footer(&mut reader, size) {
            Ok(footer) => {
                st.footer = Some(footer);
                st.end = Some(size);
            }
            Err(e) => out.error(format!("cannot read the footer: {e}")),
        }
    }
    let read_error = failure.map(|f| match f {
        Failure::Mcap(e) => mcap_error(&e),
        Failure::Other(s) => s,
    });
    if let Some(e) = &read_error {
        // The root cause goes first (and past the cap): what was found before it in the same
        // chunk may be its consequence (records decoded from corrupt bytes).
        out.errors.insert(
            0,
            format!("reading failed (corrupt or truncated file?): {e}"),
        );
    } else if let Some(end) = st.end
        && end < size
    {
        out.error(format!(
            "{} bytes after the closing magic (at offset {end})",
            size - end
        ));
    }
    st.structure(&mut out);
    if read_error.is_none() {
        st.check_indexes(&mut out);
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

/// Why the reading stopped.
enum Failure {
    /// The reader's error (framing, truncation, a section CRC).
    Mcap(mcap::McapError),
    /// A chunk that cannot be read, or a limit reached.
    Other(String),
}

/// Streams the file through the reader, feeding every record to `st`. Returns why the reading
/// stopped early, if it did.
fn stream<R: Read>(
    reader: &mut R,
    size: u64,
    st: &mut State,
    out: &mut FileCheck,
    pass: Pass,
) -> io::Result<Option<Failure>> {
    let limit = size.min(FileCheck::MAX_RECORD_BYTES);
    let mut linear = LinearReader::new_with_options(
        LinearReaderOptions::default()
            // Chunks come whole: they are checked, decompressed (within the limits) and read
            // here, not by the reader, whose record limit would also apply to what a chunk
            // decompresses to.
            .with_emit_chunks(true)
            .with_validate_data_section_crc(pass == Pass::Whole)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(usize::try_from(limit).unwrap_or(usize::MAX)),
    );
    let mut offset = mcap::MAGIC.len() as u64;
    let result = loop {
        let Some(event) = linear.next_event() else {
            break None;
        };
        match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let got = reader.read(linear.insert(n.clamp(1, READ_PIECE)))?;
                linear.notify_read(got);
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                let at = offset;
                offset += 9 + data.len() as u64;
                if opcode == op::FOOTER {
                    offset += mcap::MAGIC.len() as u64;
                }
                if pass == Pass::Whole || st.in_summary || opcode == op::DATA_END {
                    if let Err(f) = st.count_record() {
                        break Some(f);
                    }
                    if let Err(f) = st.record(out, opcode, data, at) {
                        break Some(f);
                    }
                }
            }
            Err(e) => break Some(Failure::Mcap(e)),
        }
    };
    st.finish_chunk(out);
    if result.is_none() {
        st.end = Some(offset);
    }
    Ok(result)
}

/// Reads the footer (at its fixed place before the end magic) and checks the end magic.
fn read_footer<R: Read + Seek>(f: &mut R, size: u64) -> Result<records::Footer, String> {
    const FOOTER_RECORD: u64 = 9 + 20; // opcode, length, then 8 + 8 + 4 bytes
    let magic_len = mcap::MAGIC.len() as u64;
    let offset = size
        .checked_sub(FOOTER_RECORD + magic_len)
        .ok_or_else(|| "file too short for a footer".to_string())?;
    let mut buf = [0u8; (FOOTER_RECORD + 8) as usize];
    f.seek(SeekFrom::Start(offset))
        .and_then(|_| f.read_exact(&mut buf))
        .map_err(|e| e.to_string())?;
    if buf[0] != op::FOOTER || buf[1..9] != 20u64.to_le_bytes() {
        return Err(format!(
            "opcode 0x{:02x} where the footer should be",
            buf[0]
        ));
    }
    let Ok(Record::Footer(footer)) = mcap::parse_record(op::FOOTER, &buf[9..29]) else {
        return Err("the footer does not parse".into());
    };
    if buf[29..] != *mcap::MAGIC {
        return Err("no magic at the end of the file".into());
    }
    Ok(footer)
}

/// A bounds-checked little-endian reader over a record's fields: every length is checked
/// against the bytes left before anything is taken.
struct Fields<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Fields<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Fields { bytes, pos: 0 }
    }

    fn take(&mut self, n: u64) -> Option<&'a [u8]> {
        let n = usize::try_from(n).ok()?;
        let end = self.pos.checked_add(n)?;
        let s = self.bytes.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }

    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    fn string(&mut self) -> Option<String> {
        let n = self.u32()?;
        String::from_utf8(self.take(u64::from(n))?.to_vec()).ok()
    }
}

/// One field of a record, as far as its length goes.
#[derive(Clone, Copy)]
enum Field {
    /// A fixed number of bytes.
    Fixed(usize),
    /// A u32 length, then that many bytes (a string, or a schema's data).
    Prefixed,
    /// A u32 byte length, then string pairs (each u32-prefixed).
    StringMap,
    /// A u32 byte length, then entries of this many bytes.
    Array(usize),
}

/// The fields of each record the mcap crate parses for the checker, up to the last one with a
/// length (what follows is fixed or the rest of the record).
fn layout(opcode: u8) -> &'static [Field] {
    use Field::*;
    match opcode {
        op::HEADER => &[Prefixed, Prefixed],
        op::SCHEMA => &[Fixed(2), Prefixed, Prefixed, Prefixed],
        op::CHANNEL => &[Fixed(4), Prefixed, Prefixed, StringMap],
        op::MESSAGE => &[Fixed(22)],
        op::MESSAGE_INDEX => &[Fixed(2), Array(16)],
        op::CHUNK_INDEX => &[Fixed(32), Array(10), Fixed(8), Prefixed, Fixed(16)],
        op::ATTACHMENT_INDEX => &[Fixed(40), Prefixed, Prefixed],
        op::STATISTICS => &[Fixed(42), Array(10)],
        op::METADATA => &[Prefixed, StringMap],
        op::METADATA_INDEX => &[Fixed(16), Prefixed],
        op::SUMMARY_OFFSET => &[Fixed(17)],
        op::DATA_END => &[Fixed(4)],
        op::FOOTER => &[Fixed(20)],
        _ => &[],
    }
}

/// Whether every length field of the record fits in it. The mcap crate reserves a string's
/// claimed length before reading it (up to 4 GiB), so no record goes to its parser before this.
fn lengths_fit(opcode: u8, body: &[u8]) -> bool {
    let mut f = Fields::new(body);
    layout(opcode).iter().all(|field| match *field {
        Field::Fixed(n) => f.take(n as u64).is_some(),
        Field::Prefixed => f.u32().and_then(|n| f.take(u64::from(n))).is_some(),
        Field::Array(entry) => f
            .u32()
            .filter(|n| (*n as usize).is_multiple_of(entry))
            .and_then(|n| f.take(u64::from(n)))
            .is_some(),
        Field::StringMap => {
            let Some(map) = f.u32().and_then(|n| f.take(u64::from(n))) else {
                return false;
            };
            let mut m = Fields::new(map);
            while m.pos < map.len() {
                for _ in 0..2 {
                    if m.u32().and_then(|n| m.take(u64::from(n))).is_none() {
                        return false;
                    }
                }
            }
            true
        }
    })
}

/// [`mcap::parse_record`] after [`lengths_fit`].
fn parse_record(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    if !lengths_fit(opcode, body) {
        return Err("a length field claims more bytes than the record holds".into());
    }
    mcap::parse_record(opcode, body).map_err(|e| mcap_error(&e))
}

/// A chunk record's header and where its records are.
struct ChunkHead<'a> {
    message_start_time: u64,
    message_end_time: u64,
    uncompressed_size: u64,
    uncompressed_crc: u32,
    compression: String,
    records: &'a [u8],
}

fn parse_chunk(body: &[u8]) -> Option<ChunkHead<'_>> {
    let mut f = Fields::new(body);
    let message_start_time = f.u64()?;
    let message_end_time = f.u64()?;
    let uncompressed_size = f.u64()?;
    let uncompressed_crc = f.u32()?;
    let compression = f.string()?;
    let len = f.u64()?;
    let records = f.take(len)?;
    Some(ChunkHead {
        message_start_time,
        message_end_time,
        uncompressed_size,
        uncompressed_crc,
        compression,
        records,
    })
}

/// Decompresses `data` to exactly `expected` bytes; the output grows only as the decompressed
/// data does (never to a size the file merely claims) and never past `expected`.
fn decompress(compression: &str, data: &[u8], expected: u64) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(usize::try_from(expected.min(1 << 20)).unwrap_or(0));
    let limit = expected + 1;
    let res = match compression {
        "zstd" => zstd::stream::read::Decoder::with_buffer(data)
            .and_then(|d| d.take(limit).read_to_end(&mut out)),
        "lz4" => lz4::Decoder::new(data).and_then(|d| d.take(limit).read_to_end(&mut out)),
        other => return Err(format!("unsupported compression {other:?}")),
    };
    res.map_err(|e| format!("{compression} data does not decompress: {e}"))?;
    if out.len() as u64 != expected {
        return Err(format!(
            "{compression} data decompresses to {}{} bytes, the header says {expected}",
            if out.len() as u64 > expected {
                "more than "
            } else {
                ""
            },
            out.len()
                .min(usize::try_from(expected).unwrap_or(usize::MAX))
        ));
    }
    Ok(out)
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
    /// Records read so far (for [`FileCheck::MAX_RECORDS`]).
    records: u64,
    /// Bytes decompressed so far (for [`FileCheck::MAX_DECOMPRESSION_RATIO`]).
    decompressed: u64,
    /// File size (set by the first pass).
    size: u64,
    /// Offset just after the closing magic, once the reader finished without error.
    end: Option<u64>,
    /// Chunks of the data section, by offset.
    chunks: BTreeMap<u64, ChunkSeen>,
    /// The last chunk, while the message indexes after it are read.
    pending: Option<PendingChunk>,
    /// Message index records by offset: channel and the chunk they follow.
    message_indexes: BTreeMap<u64, (u16, Option<u64>)>,
    /// In a file that is not a ridesim recording: messages with log time 0, log times going
    /// backwards, publish times differing from the log times.
    foreign_log_time_zero: u64,
    foreign_backwards: u64,
    foreign_publish: u64,
}

/// A chunk as found in the data section.
struct ChunkSeen {
    length: u64,
    message_start_time: u64,
    message_end_time: u64,
    compression: String,
    uncompressed_size: u64,
    compressed_size: u64,
    message_indexes: usize,
}

/// The messages of the last chunk (offset in the chunk, channel, log time) and the message
/// indexes read after it so far (entries per channel).
struct PendingChunk {
    offset: u64,
    messages: Vec<(u64, u16, u64)>,
    indexed: BTreeMap<u16, u64>,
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

impl State {
    /// Whether the file is a ridesim recording, held to ridesim's conventions.
    fn ridesim(&self) -> bool {
        self.header
            .as_ref()
            .is_some_and(|h| h.library.starts_with("ridesim-record/"))
    }

    /// What MCAP allows but ridesim never writes: an error in a ridesim recording, a warning
    /// in any other file.
    fn convention(&self, r: &mut FileCheck, msg: String) {
        if self.ridesim() {
            r.error(msg);
        } else {
            r.warning(msg);
        }
    }

    /// Counts a record against [`FileCheck::MAX_RECORDS`].
    fn count_record(&mut self) -> Result<(), Failure> {
        self.records += 1;
        if self.records > FileCheck::MAX_RECORDS {
            return Err(Failure::Other(format!(
                "more than {} records (the checker's limit)",
                FileCheck::MAX_RECORDS
            )));
        }
        Ok(())
    }

    fn message(&mut self, r: &mut FileCheck, h: &records::MessageHeader, data: &[u8]) {
        self.message_count += 1;
        let ridesim = self.ridesim();
        if h.log_time == 0 {
            if ridesim {
                r.error(format!(
                    "message {} on channel {} has log time 0",
                    h.sequence, h.channel_id
                ));
            } else {
                self.foreign_log_time_zero += 1;
            }
        }
        if h.log_time < self.last_ns {
            if ridesim {
                r.error(format!(
                    "log time goes backwards: {} ns after {} ns (channel {})",
                    h.log_time, self.last_ns, h.channel_id
                ));
            } else {
                self.foreign_backwards += 1;
            }
        }
        if h.publish_time != h.log_time {
            if ridesim {
                r.error(format!(
                    "publish time {} ns differs from log time {} ns (channel {})",
                    h.publish_time, h.log_time, h.channel_id
                ));
            } else {
                self.foreign_publish += 1;
            }
        }
        self.last_ns = self.last_ns.max(h.log_time);
        self.first_ns = Some(self.first_ns.map_or(h.log_time, |t| t.min(h.log_time)));
        let Some(ch) = self.channels.get_mut(&h.channel_id) else {
            r.error(format!(
                "message on channel {} before its channel record",
                h.channel_id
            ));
            return;
        };
        if ch.count == 0 {
            ch.first_ns = h.log_time;
            ch.last_ns = h.log_time;
        }
        ch.count += 1;
        ch.first_ns = ch.first_ns.min(h.log_time);
        ch.last_ns = ch.last_ns.max(h.log_time);
        let schema = self
            .schemas
            .get(&ch.schema_id)
            .map_or("", |s| s.name.as_str());
        // JSON, and ridesim's own CDR schemas (another schema's CDR has no layout here).
        let ours = crate::cdr::schema_text(schema).is_some();
        if !(ch.message_encoding == "json"
            || ch.message_encoding == crate::cdr::CDR_MESSAGE_ENCODING && ours)
        {
            return;
        }
        let decoded = crate::cdr::decode_message(schema, &ch.message_encoding, data);
        let topic = &ch.topic;
        let v: Value = match decoded {
            Ok(v) => v,
            Err(e) => {
                r.error(format!("{topic}: message at {} ns: {e}", h.log_time));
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
                        "{topic}: message timestamp {t:?} ns differs from the log time {} ns",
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

    /// One record of the file (outside chunks) at `offset`. A record that does not parse is
    /// reported and skipped (its length is known, so the records after it are still read); a
    /// chunk that cannot be read, or a limit reached, stops the reading.
    fn record(
        &mut self,
        r: &mut FileCheck,
        opcode: u8,
        body: &[u8],
        offset: u64,
    ) -> Result<(), Failure> {
        if opcode != op::MESSAGE_INDEX {
            self.finish_chunk(r);
        }
        match opcode {
            0x00 => Err(Failure::Other(format!(
                "record with the reserved opcode 0x00 at offset {offset}"
            ))),
            op::CHUNK if self.in_summary => {
                r.error(format!(
                    "chunk record in the summary section (offset {offset})"
                ));
                Ok(())
            }
            op::CHUNK => self.chunk(r, body, offset),
            op::MESSAGE_INDEX => {
                self.message_index(r, body, offset);
                Ok(())
            }
            op::ATTACHMENT => {
                self.attachment(r, body, offset);
                Ok(())
            }
            _ => {
                self.parsed(r, opcode, body);
                Ok(())
            }
        }
    }

    /// An attachment: parsed here (its fields, then the CRC, then possibly padding, which MCAP
    /// allows after any record's fields), so that one with a bad CRC is still listed.
    fn attachment(&mut self, r: &mut FileCheck, body: &[u8], offset: u64) {
        let mut f = Fields::new(body);
        let parsed = (|| {
            let _log_time = f.u64()?;
            let _create_time = f.u64()?;
            let name = f.string()?;
            let media_type = f.string()?;
            let len = f.u64()?;
            f.take(len)?;
            let fields = f.pos;
            let stored = f.u32()?;
            Some((name, media_type, len, fields, stored))
        })();
        let Some((name, media_type, size_bytes, fields, stored)) = parsed else {
            r.error(format!("malformed attachment record at offset {offset}"));
            return;
        };
        // The CRC covers every field before it.
        let computed = crc32(&body[..fields]);
        if stored != 0 && stored != computed {
            r.error(format!(
                "attachment {name} CRC mismatch (stored {stored:08x}, computed {computed:08x})"
            ));
        }
        r.attachments.push(AttachmentInfo {
            name,
            media_type,
            size_bytes,
        });
    }

    /// A chunk at `offset`: its sizes checked against the limits, decompressed, its CRC checked,
    /// then its records read (bounds-checked against the decompressed data).
    fn chunk(&mut self, r: &mut FileCheck, body: &[u8], offset: u64) -> Result<(), Failure> {
        let fail = |msg: String| Err(Failure::Other(format!("chunk at offset {offset}: {msg}")));
        let Some(h) = parse_chunk(body) else {
            return fail("malformed chunk header (a length beyond the record)".into());
        };
        let compressed = h.records.len() as u64;
        let usize_ = h.uncompressed_size;
        if usize_ > FileCheck::MAX_CHUNK_UNCOMPRESSED_BYTES {
            return fail(format!(
                "uncompressed size {usize_} bytes is over the checker's limit of {} MiB",
                FileCheck::MAX_CHUNK_UNCOMPRESSED_BYTES >> 20
            ));
        }
        let ratio = match h.compression.as_str() {
            "" if usize_ != compressed => {
                return fail(format!(
                    "uncompressed chunk of {compressed} bytes claims an uncompressed size of {usize_}"
                ));
            }
            "" => 1,
            "zstd" => FileCheck::MAX_ZSTD_RATIO,
            "lz4" => FileCheck::MAX_LZ4_RATIO,
            other => return fail(format!("unsupported compression {other:?}")),
        };
        if usize_ > compressed.saturating_mul(ratio) {
            return fail(format!(
                "{usize_} bytes claimed from {compressed} bytes of {}, more than it can hold \
                 (ratio {ratio})",
                h.compression
            ));
        }
        self.decompressed = self.decompressed.saturating_add(usize_);
        let budget = FileCheck::MAX_CHUNK_UNCOMPRESSED_BYTES
            .saturating_add(self.size.saturating_mul(FileCheck::MAX_DECOMPRESSION_RATIO));
        if self.decompressed > budget {
            return fail(format!(
                "the chunks decompress to more than {budget} bytes (the checker's limit: 256 MiB \
                 + {} × the file size)",
                FileCheck::MAX_DECOMPRESSION_RATIO
            ));
        }
        let owned;
        let data: &[u8] = if h.compression.is_empty() {
            h.records
        } else {
            owned = match decompress(&h.compression, h.records, usize_) {
                Ok(d) => d,
                Err(e) => return fail(e),
            };
            &owned
        };
        if h.uncompressed_crc != 0 {
            let calculated = crc32(data);
            if calculated != h.uncompressed_crc {
                return Err(Failure::Mcap(mcap::McapError::BadChunkCrc {
                    saved: h.uncompressed_crc,
                    calculated,
                }));
            }
        }
        let mut messages = Vec::new();
        let mut at = 0usize;
        while at < data.len() {
            let rest = &data[at..];
            let Some((head, rest)) = rest.split_first_chunk::<9>() else {
                return fail(format!("a record header is cut at chunk offset {at}"));
            };
            let opcode = head[0];
            let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
            if len > rest.len() as u64 {
                return fail(format!(
                    "the record at chunk offset {at} claims {len} bytes, {} are left",
                    rest.len()
                ));
            }
            self.count_record()?;
            let rb = &rest[..len as usize];
            match opcode {
                op::MESSAGE => {
                    let mut f = Fields::new(rb);
                    if let (Some(ch), Some(_seq), Some(log)) = (
                        f.take(2).map(|b| u16::from_le_bytes([b[0], b[1]])),
                        f.u32(),
                        f.u64(),
                    ) {
                        messages.push((at as u64, ch, log));
                    }
                    self.parsed(r, opcode, rb);
                }
                op::SCHEMA | op::CHANNEL => self.parsed(r, opcode, rb),
                0x00 => return fail(format!("the reserved opcode 0x00 at chunk offset {at}")),
                other if other < 0x80 => r.error(format!(
                    "chunk at offset {offset}: record with opcode 0x{other:02x} inside a chunk"
                )),
                _ => {}
            }
            at += 9 + len as usize;
        }
        if let (Some(lo), Some(hi)) = (
            messages.iter().map(|m| m.2).min(),
            messages.iter().map(|m| m.2).max(),
        ) && (lo != h.message_start_time || hi != h.message_end_time)
        {
            r.error(format!(
                "chunk at offset {offset}: start/end times differ from its messages' log times"
            ));
        }
        self.chunks.insert(
            offset,
            ChunkSeen {
                length: 9 + body.len() as u64,
                message_start_time: h.message_start_time,
                message_end_time: h.message_end_time,
                compression: h.compression,
                uncompressed_size: usize_,
                compressed_size: compressed,
                message_indexes: 0,
            },
        );
        self.pending = Some(PendingChunk {
            offset,
            messages,
            indexed: BTreeMap::new(),
        });
        Ok(())
    }

    /// A message index record at `offset`: each entry must point at a message of its channel
    /// with its log time in the chunk it follows.
    fn message_index(&mut self, r: &mut FileCheck, body: &[u8], offset: u64) {
        let mi = match parse_record(op::MESSAGE_INDEX, body) {
            Ok(Record::MessageIndex(mi)) => mi,
            Ok(_) => return,
            Err(e) => {
                r.error(format!("malformed message index at offset {offset}: {e}"));
                return;
            }
        };
        self.message_index_records += 1;
        let chunk = self.pending.as_ref().map(|p| p.offset);
        self.message_indexes.insert(offset, (mi.channel_id, chunk));
        let Some(p) = self.pending.as_mut() else {
            r.error(format!(
                "message index at offset {offset} does not follow a chunk"
            ));
            return;
        };
        let ch = mi.channel_id;
        if p.indexed.insert(ch, mi.records.len() as u64).is_some() {
            r.error(format!(
                "chunk at offset {}: two message indexes for channel {ch}",
                p.offset
            ));
        }
        let wrong = mi
            .records
            .iter()
            .filter(|e| {
                p.messages
                    .binary_search_by_key(&e.offset, |m| m.0)
                    .map_or(true, |k| {
                        p.messages[k].1 != ch || p.messages[k].2 != e.log_time
                    })
            })
            .count();
        if wrong > 0 {
            r.error(format!(
                "chunk at offset {}: {wrong} of {} entries of the message index of channel {ch} \
                 do not point at a message of that channel with that log time",
                p.offset,
                mi.records.len()
            ));
        }
    }

    /// Ends the last chunk: its message indexes must list every message, per channel.
    fn finish_chunk(&mut self, r: &mut FileCheck) {
        let Some(p) = self.pending.take() else {
            return;
        };
        if let Some(c) = self.chunks.get_mut(&p.offset) {
            c.message_indexes = p.indexed.len();
        }
        if p.indexed.is_empty() {
            if !p.messages.is_empty() {
                self.convention(
                    r,
                    format!(
                        "chunk at offset {} has no message indexes (Foxglove cannot play it)",
                        p.offset
                    ),
                );
            }
            return;
        }
        let mut counts: BTreeMap<u16, u64> = p.indexed.keys().map(|&c| (c, 0)).collect();
        for m in &p.messages {
            *counts.entry(m.1).or_insert(0) += 1;
        }
        for (ch, n) in counts {
            let listed = p.indexed.get(&ch).copied().unwrap_or(0);
            if listed != n {
                r.error(format!(
                    "chunk at offset {}: message indexes list {listed} messages on channel {ch}, \
                     the chunk has {n}",
                    p.offset
                ));
            }
        }
    }

    /// A record parsed by the mcap crate (every other record than chunks, message indexes and
    /// attachments).
    fn parsed(&mut self, r: &mut FileCheck, opcode: u8, body: &[u8]) {
        let record = match parse_record(opcode, body) {
            Ok(record) => record,
            Err(e) => {
                r.error(format!("malformed record (opcode 0x{opcode:02x}): {e}"));
                return;
            }
        };
        match record {
            Record::Header(h) => self.header = Some(h),
            Record::Schema { header, data } => {
                if header.id == 0 {
                    r.error("schema with id 0 (reserved)".into());
                }
                // Every copy (the data section's and the summary's: an indexed reader uses the
                // latter), by its fields; comments may differ.
                if header.encoding == crate::cdr::ROS2_SCHEMA_ENCODING
                    && crate::cdr::schema_text(&header.name).is_some()
                    && !crate::cdr::text_matches_layout(&header.name, data.as_ref())
                {
                    r.error(format!(
                        "schema {:?} (id {}{}) differs from ridesim's definition: its CDR \
                         layout is not the one ridesim writes",
                        header.name,
                        header.id,
                        if self.in_summary { ", summary" } else { "" }
                    ));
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
            Record::ChunkIndex(c) => self.chunk_indexes.push(c),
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
                    r.warning("header library is empty".into());
                }
                if !matches!(h.profile.as_str(), "" | "ros1" | "ros2") {
                    r.warning(format!("unusual profile {:?} (expected empty)", h.profile));
                }
            }
            None => r.error("no header record".into()),
        }
        for (n, what) in [
            (self.foreign_log_time_zero, "messages have log time 0"),
            (self.foreign_backwards, "log times go backwards"),
            (
                self.foreign_publish,
                "publish times differ from their log times",
            ),
        ] {
            if n > 0 {
                r.warning(format!("{n} {what} (ridesim never writes that)"));
            }
        }
        if !self.data_end {
            r.error("no DataEnd record (file not finished)".into());
        }
        match &self.footer {
            None => r.error("no footer (file not finished)".into()),
            Some(f) if f.summary_start == 0 => self.convention(
                r,
                "footer has no summary section (file is not indexed)".into(),
            ),
            _ => {}
        }
        if self.chunk_indexes.is_empty() && self.message_count > 0 {
            self.convention(
                r,
                "no chunk indexes: Foxglove would treat the file as unindexed".into(),
            );
        } else if !self.chunk_indexes.is_empty() && self.chunk_indexes.len() != self.chunks.len() {
            r.error(format!(
                "the summary indexes {} chunks, the file has {}",
                self.chunk_indexes.len(),
                self.chunks.len()
            ));
        }
        for (id, c) in &self.channels {
            if c.count > 0 && !c.in_summary {
                self.convention(
                    r,
                    format!("channel {id} ({}) is missing from the summary", c.topic),
                );
            }
            if c.in_summary && !c.in_data {
                r.warning(format!("channel {id} ({}) is only in the summary", c.topic));
            }
            let schema = self.schemas.get(&c.schema_id);
            if c.count > 0 && c.schema_id != 0 && schema.is_some_and(|s| !s.in_summary) {
                self.convention(
                    r,
                    format!("schema of {} is missing from the summary", c.topic),
                );
            }
            if c.message_encoding == "json" {
                match schema {
                    Some(s) if s.encoding != "jsonschema" => r.error(format!(
                        "{}: JSON channel with schema encoding {:?} (expected jsonschema)",
                        c.topic, s.encoding
                    )),
                    None if c.schema_id != 0 => {}
                    None => r.warning(format!(
                        "{}: schemaless JSON (the 3D panel cannot recognise it)",
                        c.topic
                    )),
                    _ => {}
                }
            }
            if c.message_encoding == crate::cdr::CDR_MESSAGE_ENCODING {
                match schema {
                    Some(s) if s.encoding != crate::cdr::ROS2_SCHEMA_ENCODING => r.error(format!(
                        "{}: CDR channel with schema encoding {:?} (expected ros2msg)",
                        c.topic, s.encoding
                    )),
                    None => r.error(format!("{}: CDR channel without a schema", c.topic)),
                    _ => {}
                }
            }
            if let (Some(expected), Some(s)) = (expected_schemas(&c.topic), schema)
                && !expected.contains(&(s.name.as_str(), c.message_encoding.as_str()))
            {
                let names: Vec<String> =
                    expected.iter().map(|(n, e)| format!("{n} ({e})")).collect();
                r.error(format!(
                    "{}: schema {:?} with {} messages, expected one of {}",
                    c.topic,
                    s.name,
                    c.message_encoding,
                    names.join(", ")
                ));
            }
        }
        // The four wheels share one schema and encoding (one layout for the whole car).
        let wheels: BTreeSet<(&str, &str)> = self
            .channels
            .values()
            .filter(|c| c.topic.starts_with("/wheel/") && expected_schemas(&c.topic).is_some())
            .filter_map(|c| {
                let s = self.schemas.get(&c.schema_id)?;
                Some((s.name.as_str(), c.message_encoding.as_str()))
            })
            .collect();
        if wheels.len() > 1 {
            let list: Vec<String> = wheels.iter().map(|(n, e)| format!("{n} ({e})")).collect();
            r.error(format!("the wheel topics mix schemas: {}", list.join(", ")));
        }
        match self.statistics.as_slice() {
            [] => self.convention(r, "no statistics record".into()),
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
                if s.chunk_count as usize != self.chunks.len() {
                    r.error(format!(
                        "statistics count {} chunks, the file has {}",
                        s.chunk_count,
                        self.chunks.len()
                    ));
                }
            }
            _ => r.error("more than one statistics record".into()),
        }
    }

    /// Every chunk index against the chunk it points at and the message indexes after it (as
    /// read while streaming: nothing is read again, so a hostile index costs no I/O).
    fn check_indexes(&self, r: &mut FileCheck) {
        for (k, ci) in self.chunk_indexes.iter().enumerate() {
            let Some(c) = self.chunks.get(&ci.chunk_start_offset) else {
                r.error(format!(
                    "chunk index {k} points at offset {}, where no chunk starts",
                    ci.chunk_start_offset
                ));
                continue;
            };
            if c.length != ci.chunk_length {
                r.error(format!("chunk index {k}: chunk length differs"));
            }
            if c.message_start_time != ci.message_start_time
                || c.message_end_time != ci.message_end_time
                || c.compression != ci.compression
                || c.uncompressed_size != ci.uncompressed_size
                || c.compressed_size != ci.compressed_size
            {
                r.error(format!(
                    "chunk index {k} does not match its chunk (times, compression or sizes)"
                ));
            }
            for (&channel, offset) in &ci.message_index_offsets {
                match self.message_indexes.get(offset) {
                    Some(&(ch, Some(chunk))) if ch == channel && chunk == ci.chunk_start_offset => {
                    }
                    _ => r.error(format!(
                        "chunk index {k}: message index offset for channel {channel} is wrong"
                    )),
                }
            }
            if ci.message_index_offsets.len() != c.message_indexes {
                r.error(format!(
                    "chunk index {k} lists {} message indexes, the chunk is followed by {}",
                    ci.message_index_offsets.len(),
                    c.message_indexes
                ));
            }
        }
    }

    /// Non-finite values, JSON timestamps and the frame tree.
    fn values(&self, r: &mut FileCheck) {
        if self.nulls > 0 {
            r.error(format!(
                "{} null (non-finite) values in messages",
                self.nulls
            ));
        }
        if self.timestamp_mismatches > 1 {
            r.error(format!(
                "{} message timestamps differ from their log times",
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

/// The (schema name, message encoding) pairs a ridesim topic may have ([`Topic::schemas`]:
/// its JSON Schema with JSON, and for the signal topics their CDR schemas with CDR; schema
/// encodings are checked against the message encodings above). `None` for another topic.
fn expected_schemas(topic: &str) -> Option<Vec<(&'static str, &'static str)>> {
    let t = Topic::ALL.into_iter().find(|t| t.name() == topic)?;
    Some(
        t.schemas()
            .iter()
            .map(|s| (s.name, s.message_encoding))
            .collect(),
    )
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
    // Checked: a hostile `sec` must not overflow.
    sec.checked_mul(1_000_000_000)?
        .checked_add(nsec)
        .filter(|_| nsec < 1_000_000_000)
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

/// The CRC-32 (IEEE, as zlib) MCAP uses.
fn crc32(data: &[u8]) -> u32 {
    crc32fast::hash(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_read_magic_first_and_within_the_limit() {
        // Endless data after a valid magic: read to the limit (and one byte), then refused.
        let endless = mcap::MAGIC.chain(io::repeat(7));
        let e = read_magic_first(endless, 1 << 20, None).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert!(e.to_string().starts_with("more than 1 MiB"), "{e}");
        // Within it: the whole data, reserved at once from the size when known.
        let data = [mcap::MAGIC, b"rest"].concat();
        let got = read_magic_first(&data[..], 12, Some(12)).unwrap().unwrap();
        assert_eq!((got.len(), got.capacity() >= 12), (12, true));
        assert!(read_magic_first(&data[..], 11, None).is_err());
        // Not MCAP: the first 8 bytes, nothing more.
        let head = read_magic_first(io::repeat(0), 1 << 30, None)
            .unwrap()
            .unwrap_err();
        assert_eq!(head, [0; 8]);
    }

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
