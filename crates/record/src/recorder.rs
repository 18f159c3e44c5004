//! The MCAP recorder: [`Recorder`] over any `Write + Seek`, and [`FileRecorder`], which writes to
//! a temporary file next to the target and renames it into place only once the file is complete.

use crate::encoder::{MessageEncoder, Topic};
use crate::error::{RecordError, RecordResult};
use crate::frames::{BodyFrame, PoseFrame, RoadSurface, VehicleGeometry, WheelFrame};
use crate::schemas::{MESSAGE_ENCODING, SCHEMA_ENCODING, SCHEMAS};
use mcap::records::{MessageHeader, Metadata};
use ridesim_model::Corners;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Log time of the first step (simulation time 0): 1 s, so that no message has log time 0.
pub const BASE_TIME_NS: u64 = 1_000_000_000;

/// The `library` string in the MCAP header.
pub const LIBRARY: &str = concat!(
    "ridesim-record/",
    env!("CARGO_PKG_VERSION"),
    " mcap-rust/0.26"
);

/// Chunk compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Compression {
    /// zstd (default; what Foxglove files usually use).
    #[default]
    Zstd,
    /// lz4 (faster, larger).
    Lz4,
    /// Uncompressed chunks (still chunked and indexed).
    None,
}

/// Recorder options (builder).
#[derive(Clone, Debug, PartialEq)]
#[must_use = "builder methods return the updated builder"]
pub struct RecorderOptions {
    compression: Compression,
    chunk_size_bytes: u64,
    compression_level: u32,
    byte_limit: Option<u64>,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            compression: Compression::Zstd,
            chunk_size_bytes: 1024 * 1024,
            compression_level: 1,
            byte_limit: None,
        }
    }
}

impl RecorderOptions {
    /// zstd level 1, 1 MiB chunks, no size limit.
    pub fn new() -> Self {
        Self::default()
    }

    /// Chunk compression (default zstd).
    pub fn compression(mut self, c: Compression) -> Self {
        self.compression = c;
        self
    }

    /// zstd level (default 1: on ridesim's JSON both faster and ~10 % smaller than zstd's own
    /// default 3; 0 = the codec default, 19 = smallest); ignored for lz4.
    pub fn compression_level(mut self, level: u32) -> Self {
        self.compression_level = level;
        self
    }

    /// Uncompressed size at which a chunk is closed, bytes (default 1 MiB).
    pub fn chunk_size_bytes(mut self, bytes: u64) -> Self {
        self.chunk_size_bytes = bytes.max(1);
        self
    }

    /// Maximum size of a file written by [`FileRecorder`], bytes (default none). Writing past it
    /// fails like a full disk would: a guard for long drives, and the way tests simulate a full
    /// disk.
    pub fn byte_limit(mut self, bytes: Option<u64>) -> Self {
        self.byte_limit = bytes;
        self
    }
}

/// What was written, from the MCAP writer's own statistics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordStats {
    /// Messages written.
    pub message_count: u64,
    /// Messages per topic.
    pub topic_message_counts: BTreeMap<String, u64>,
    /// Chunks written.
    pub chunk_count: u32,
    /// Metadata records written.
    pub metadata_count: u32,
    /// Attachments written.
    pub attachment_count: u32,
    /// Log time of the first message, ns (0 if none).
    pub message_start_time_ns: u64,
    /// Log time of the last message, ns (0 if none).
    pub message_end_time_ns: u64,
}

/// Writes one drive as an MCAP file: chunked (zstd), indexed, with schemas, channels and
/// statistics repeated in the summary. Messages are JSON encoded into one reused buffer.
///
/// Call [`Recorder::finish`] and handle its error: dropping a recorder without it leaves an
/// unfinished file.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    /// Channel id of each topic, by [`Topic::index`].
    channels: [u16; 7],
    /// Last sequence number of each topic, by [`Topic::index`].
    sequence: [u32; 7],
    encoder: MessageEncoder,
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a file on `w`: header, schemas and channels.
    ///
    /// # Errors
    /// Invalid geometry or road, or a write error.
    pub fn new(
        w: W,
        options: &RecorderOptions,
        geometry: VehicleGeometry,
        road: RoadSurface,
    ) -> RecordResult<Self> {
        let encoder = MessageEncoder::new(geometry, road)?;
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        // Every emit_*/repeat_* option stays at its default (indexed file, summary, statistics).
        // Single-threaded zstd: deterministic bytes on any machine, and faster on 2 cores.
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .compression_threads(0)
            .compression_level(options.compression_level)
            .chunk_size(Some(options.chunk_size_bytes))
            .profile("")
            .library(LIBRARY)
            .create(w)?;
        let mut schema_ids = BTreeMap::new();
        for (name, data) in SCHEMAS {
            let id = writer.add_schema(name, SCHEMA_ENCODING, data.as_bytes())?;
            schema_ids.insert(name, id);
        }
        let none = BTreeMap::new();
        let mut channel = |topic: &str, schema: &str| -> RecordResult<u16> {
            Ok(writer.add_channel(schema_ids[schema], topic, MESSAGE_ENCODING, &none)?)
        };
        let mut channels = [0u16; 7];
        for topic in Topic::ALL {
            channels[topic.index()] = channel(topic.name(), topic.schema_name())?;
        }
        Ok(Recorder {
            writer,
            channels,
            sequence: [0; 7],
            encoder,
        })
    }

    /// Writes a metadata record (e.g. `settings`, `summary`). Closes the current chunk, so call
    /// it at the start or the end of a drive, not per step.
    ///
    /// # Errors
    /// A write error.
    pub fn write_metadata(
        &mut self,
        name: &str,
        metadata: &BTreeMap<String, String>,
    ) -> RecordResult<()> {
        self.writer.write_metadata(&Metadata {
            name: name.to_owned(),
            metadata: metadata.clone(),
        })?;
        Ok(())
    }

    /// Writes an attachment (e.g. the vehicle JSON) with log and create time `log_time_ns`.
    ///
    /// # Errors
    /// A write error.
    pub fn attach(
        &mut self,
        log_time_ns: u64,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> RecordResult<()> {
        self.writer.attach(&mcap::Attachment {
            log_time: log_time_ns,
            create_time: log_time_ns,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            data: Cow::Borrowed(data),
        })?;
        Ok(())
    }

    /// Writes `/body` and the four `/wheel/*` messages of one step.
    ///
    /// # Errors
    /// A non-finite value, a log time that is 0 or goes backwards, or a write error.
    pub fn write_signals(
        &mut self,
        log_time_ns: u64,
        body: &BodyFrame,
        wheels: &Corners<WheelFrame>,
    ) -> RecordResult<()> {
        let Recorder {
            writer,
            channels,
            sequence,
            encoder,
        } = self;
        encoder.signals(log_time_ns, body, wheels, &mut |topic, data| {
            emit(writer, channels, sequence, topic, log_time_ns, data)
        })
    }

    /// Writes `/tf` for one step, and `/scene` when the car has entered a new road cell (and at
    /// the first call).
    ///
    /// # Errors
    /// A non-finite value, a bad log time, or a write error.
    pub fn write_pose(&mut self, log_time_ns: u64, pose: &PoseFrame) -> RecordResult<()> {
        let Recorder {
            writer,
            channels,
            sequence,
            encoder,
        } = self;
        encoder.pose(log_time_ns, pose, &mut |topic, data| {
            emit(writer, channels, sequence, topic, log_time_ns, data)
        })
    }

    /// Writes the summary section and footer, and returns the writer and the statistics.
    ///
    /// # Errors
    /// A write error (the file is then incomplete).
    pub fn finish(mut self) -> RecordResult<(W, RecordStats)> {
        let summary = self.writer.finish()?;
        let topics: BTreeMap<u16, String> = summary
            .channels
            .iter()
            .map(|(id, c)| (*id, c.topic.clone()))
            .collect();
        let stats = summary.stats.unwrap_or_default();
        let topic_message_counts = topics
            .iter()
            .map(|(id, t)| {
                let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                (t.clone(), n)
            })
            .collect();
        let out = RecordStats {
            message_count: stats.message_count,
            topic_message_counts,
            chunk_count: stats.chunk_count,
            metadata_count: stats.metadata_count,
            attachment_count: stats.attachment_count,
            message_start_time_ns: stats.message_start_time,
            message_end_time_ns: stats.message_end_time,
        };
        Ok((self.writer.into_inner(), out))
    }
}

/// Writes one message of `topic` to its channel, with the next sequence number of the topic.
fn emit<W: Write + Seek>(
    writer: &mut mcap::Writer<W>,
    channels: &[u16; 7],
    sequence: &mut [u32; 7],
    topic: Topic,
    log_time_ns: u64,
    data: &[u8],
) -> RecordResult<()> {
    let seq = &mut sequence[topic.index()];
    *seq = seq.wrapping_add(1);
    let header = MessageHeader {
        channel_id: channels[topic.index()],
        sequence: *seq,
        log_time: log_time_ns,
        publish_time: log_time_ns,
    };
    writer.write_to_known_channel(&header, data)?;
    Ok(())
}

/// A writer that fails once `limit` bytes would be exceeded, like a full disk (or passes
/// everything through when the limit is `None`).
#[derive(Debug)]
pub struct LimitedWriter<W> {
    inner: W,
    limit: Option<u64>,
    position: u64,
}

impl<W> LimitedWriter<W> {
    /// Wraps `inner`, failing writes that would go past `limit` bytes.
    pub fn new(inner: W, limit: Option<u64>) -> Self {
        LimitedWriter {
            inner,
            limit,
            position: 0,
        }
    }

    /// The wrapped writer.
    pub fn into_inner(self) -> W {
        self.inner
    }
}

impl<W: Write> Write for LimitedWriter<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if let Some(limit) = self.limit
            && self.position + buf.len() as u64 > limit
        {
            return Err(io::Error::new(
                io::ErrorKind::StorageFull,
                format!("file size limit of {limit} bytes reached"),
            ));
        }
        let n = self.inner.write(buf)?;
        self.position += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl<W: Seek> Seek for LimitedWriter<W> {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.position = self.inner.seek(pos)?;
        Ok(self.position)
    }
}

/// The writer under a [`FileRecorder`].
pub type FileWriter = BufWriter<LimitedWriter<File>>;

/// A [`Recorder`] writing to `path` through a temporary file in the same folder
/// (`.NAME.tmp-PID`), renamed to `path` by [`FileRecorder::finish`]. If the recorder is dropped
/// unfinished (an error, a panic), the temporary file is removed: the target path never holds a
/// truncated file.
pub struct FileRecorder {
    recorder: Option<Recorder<FileWriter>>,
    temp: PathBuf,
    target: PathBuf,
    overwrite: bool,
}

/// The temporary path used while writing `path`.
pub fn temp_path_for(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording.mcap".into());
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// The error for a target that is not a regular file (naming what it is).
fn not_regular(path: &Path, t: fs::FileType) -> RecordError {
    #[cfg(unix)]
    let what = {
        use std::os::unix::fs::FileTypeExt;
        if t.is_symlink() {
            "a symbolic link"
        } else if t.is_fifo() {
            "a FIFO (named pipe)"
        } else if t.is_char_device() {
            "a character device"
        } else if t.is_block_device() {
            "a block device"
        } else if t.is_socket() {
            "a socket"
        } else {
            "not a regular file"
        }
    };
    #[cfg(not(unix))]
    let what = if t.is_symlink() {
        "a symbolic link"
    } else {
        "not a regular file"
    };
    RecordError::Io {
        what: "refusing to write MCAP file",
        path: path.to_owned(),
        source: io::Error::other(format!(
            "it is {what}, not a regular file (refusing to write through or replace it)"
        )),
    }
}

impl FileRecorder {
    /// Checks the target and starts writing the temporary file.
    ///
    /// # Errors
    /// [`RecordError::Exists`] if `path` exists and `overwrite` is false; [`RecordError::Io`] if
    /// `path` is a folder, a symbolic link, a FIFO, a device or a socket (only regular files are
    /// ever replaced), or its folder is missing or not writable; setup errors. The temporary file
    /// is created exclusively (never through a link).
    pub fn create(
        path: &Path,
        overwrite: bool,
        options: &RecorderOptions,
        geometry: VehicleGeometry,
        road: RoadSurface,
    ) -> RecordResult<Self> {
        match fs::symlink_metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(RecordError::Io {
                    what: "cannot write MCAP file",
                    path: path.to_owned(),
                    source: io::Error::new(io::ErrorKind::IsADirectory, "it is a directory"),
                });
            }
            // Never write through or replace a link, a FIFO, a device or a socket.
            Ok(m) if !m.is_file() => return Err(not_regular(path, m.file_type())),
            Ok(_) if !overwrite => {
                return Err(RecordError::Exists {
                    path: path.to_owned(),
                });
            }
            _ => {}
        }
        let temp = temp_path_for(path);
        // The temporary name holds our process id: an entry there is stale (a dead process
        // whose id was reused). Remove it without following links, then create exclusively.
        if let Ok(m) = fs::symlink_metadata(&temp) {
            let _ = if m.is_dir() {
                fs::remove_dir_all(&temp)
            } else {
                fs::remove_file(&temp)
            };
        }
        let file = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|source| RecordError::Io {
                what: "cannot create MCAP file",
                path: path.to_owned(),
                source,
            })?;
        let mut me = FileRecorder {
            recorder: None,
            temp,
            target: path.to_owned(),
            overwrite,
        };
        let sink =
            BufWriter::with_capacity(256 * 1024, LimitedWriter::new(file, options.byte_limit));
        me.recorder = Some(Recorder::new(sink, options, geometry, road)?);
        Ok(me)
    }

    /// The temporary file being written.
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// The final path.
    pub fn target_path(&self) -> &Path {
        &self.target
    }

    /// The recorder.
    pub fn recorder(&mut self) -> &mut Recorder<FileWriter> {
        self.recorder
            .as_mut()
            .expect("FileRecorder used after finish")
    }

    /// Finishes the MCAP file, syncs it to disk and renames it to the target path.
    ///
    /// # Errors
    /// Any write, sync or rename error; the temporary file is then removed.
    pub fn finish(mut self) -> RecordResult<RecordStats> {
        let recorder = self.recorder.take().expect("FileRecorder finished twice");
        let (sink, stats) = recorder.finish()?;
        let io_err = |what: &'static str, path: &Path| {
            let path = path.to_owned();
            move |source| RecordError::Io { what, path, source }
        };
        let file = sink
            .into_inner()
            .map_err(|e| e.into_error())
            .map_err(io_err("cannot write MCAP file", &self.target))?
            .into_inner();
        file.sync_all()
            .map_err(io_err("cannot write MCAP file", &self.target))?;
        drop(file);
        match fs::symlink_metadata(&self.target) {
            Ok(m) if !m.is_file() => return Err(not_regular(&self.target, m.file_type())),
            Ok(_) if !self.overwrite => {
                return Err(RecordError::Exists {
                    path: self.target.clone(),
                });
            }
            _ => {}
        }
        if self.overwrite {
            fs::rename(&self.temp, &self.target)
                .map_err(io_err("cannot move MCAP file into place at", &self.target))?;
        } else {
            // No replace: a hard link fails if a file appeared at the target meanwhile.
            match fs::hard_link(&self.temp, &self.target) {
                Ok(()) => {
                    let _ = fs::remove_file(&self.temp);
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                    return Err(RecordError::Exists {
                        path: self.target.clone(),
                    });
                }
                // A file system without hard links.
                Err(_) => fs::rename(&self.temp, &self.target)
                    .map_err(io_err("cannot move MCAP file into place at", &self.target))?,
            }
        }
        self.temp = PathBuf::new();
        Ok(stats)
    }
}

impl Drop for FileRecorder {
    fn drop(&mut self) {
        if !self.temp.as_os_str().is_empty() {
            // Remove the name first; the writer's own Drop may still write into the unlinked file.
            let _ = fs::remove_file(&self.temp);
        }
    }
}
