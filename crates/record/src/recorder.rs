//! The MCAP recorder: [`Recorder`] over any `Write + Seek`, and [`FileRecorder`], which writes to
//! a temporary file next to the target and renames it into place only once the file is complete.

use crate::cdr::SignalEncoding;
use crate::encoder::{MessageEncoder, Topic};
use crate::error::{RecordError, RecordResult};
use crate::frames::{BodyFrame, PoseFrame, RoadSurface, VehicleGeometry, WheelFrame};
use mcap::records::{MessageHeader, Metadata};
use ridesim_model::Corners;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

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

/// Default uncompressed chunk size, bytes: 4 MiB, two zstd jobs of 2 MiB per chunk (so one
/// compresses while the other fills); about 9 s of a drive at the default rates, 2 s at 1 kHz.
pub const DEFAULT_CHUNK_SIZE_BYTES: u64 = 4 * 1024 * 1024;

/// Recorder options (builder).
#[derive(Clone, Debug, PartialEq)]
#[must_use = "builder methods return the updated builder"]
pub struct RecorderOptions {
    compression: Compression,
    chunk_size_bytes: u64,
    compression_level: u32,
    compression_threads: u32,
    background_writer: bool,
    byte_limit: Option<u64>,
    signal_encoding: SignalEncoding,
    suspension_forces: bool,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            compression: Compression::Zstd,
            chunk_size_bytes: DEFAULT_CHUNK_SIZE_BYTES,
            compression_level: 1,
            compression_threads: 2,
            background_writer: true,
            byte_limit: None,
            signal_encoding: SignalEncoding::Cdr,
            suspension_forces: false,
        }
    }
}

impl RecorderOptions {
    /// Signals in CDR without suspension-element forces, zstd level 1 with two zstd workers,
    /// 4 MiB chunks, a background writer thread, no size limit.
    pub fn new() -> Self {
        Self::default()
    }

    /// Encoding of `/body` and `/wheel/*` (default [`SignalEncoding::Cdr`]).
    pub fn signal_encoding(mut self, encoding: SignalEncoding) -> Self {
        self.signal_encoding = encoding;
        self
    }

    /// Whether every wheel frame carries the suspension elements' forces (a vehicle with
    /// nonlinear elements; default false). In CDR this picks the wheel schema
    /// (`ridesim_msgs/msg/WheelWithElements` or `ridesim_msgs/msg/Wheel`) and a frame that
    /// differs is refused; JSON writes whatever each frame has.
    pub fn suspension_forces(mut self, on: bool) -> Self {
        self.suspension_forces = on;
        self
    }

    /// Chunk compression (default zstd).
    pub fn compression(mut self, c: Compression) -> Self {
        self.compression = c;
        self
    }

    /// zstd level (default 1: on ridesim's messages about twice as fast as zstd's own default
    /// 3, and 1 % larger with CDR signals, ~10 % smaller with JSON; 0 = the codec default,
    /// 19 = smallest); ignored for lz4.
    pub fn compression_level(mut self, level: u32) -> Self {
        self.compression_level = level;
        self
    }

    /// zstd's own worker threads (default 2; 0 = zstd compresses on the thread that writes the
    /// chunk). zstd cuts a chunk into jobs of 2 MiB at level 1 and compresses each on a worker
    /// while the writer fills the next, so with the default 4 MiB chunks the two halves of a
    /// chunk compress side by side while the writer fills the next (docs/foxglove.md: 20–40 %
    /// more messages/s than one worker on 2 cores, about 2.5 MB more memory). zstd's output depends on whether
    /// it has workers but not on how many or on timing: a fixed count gives the same bytes on
    /// every machine.
    pub fn compression_threads(mut self, n: u32) -> Self {
        self.compression_threads = n;
        self
    }

    /// Whether the `mcap` writer and zstd run on a writer thread of their own (default true),
    /// in parallel with the encoding of the next messages; the file is byte-identical either way.
    pub fn background_writer(mut self, on: bool) -> Self {
        self.background_writer = on;
        self
    }

    /// Uncompressed size at which a chunk is closed, bytes (default
    /// [`DEFAULT_CHUNK_SIZE_BYTES`]).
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
/// statistics repeated in the summary. Messages are encoded (signals in CDR by default, the
/// 3D topics in JSON) into one reused buffer.
///
/// By default ([`RecorderOptions::background_writer`]) the `mcap` writer (records, indexes,
/// CRCs and zstd, about two thirds of the cost of a message) runs on a writer thread of its own:
/// the caller's thread encodes the messages into a batch of about 64 KiB, hands the batch over a
/// bounded channel (at most [`BATCHES_IN_FLIGHT`] batches queued, so memory stays bounded) and
/// goes on with the next step, while the writer thread writes the previous batch. Messages,
/// metadata and attachments keep their order, so the bytes are exactly those of the inline
/// writer. An error of the writer thread (a full disk) is returned by the next call.
///
/// Call [`Recorder::finish`] and handle its error: dropping a recorder without it leaves an
/// unfinished file.
pub struct Recorder<W: Write + Seek + Send + 'static> {
    sink: Sink<W>,
    /// Channel id of each topic, by [`Topic::index`].
    channels: [u16; 7],
    /// Last sequence number of each topic, by [`Topic::index`].
    sequence: [u32; 7],
    encoder: MessageEncoder,
}

/// Batches queued for the writer thread at most (each about `BATCH_BYTES` of JSON).
pub const BATCHES_IN_FLIGHT: usize = 32;
/// JSON bytes at which a batch is handed to the writer thread.
const BATCH_BYTES: usize = 64 * 1024;

/// Messages encoded but not yet written: their bytes back to back, and each one's header and end.
#[derive(Default)]
struct Batch {
    data: Vec<u8>,
    messages: Vec<(MessageHeader, usize)>,
}

impl Batch {
    fn with_capacity() -> Self {
        Batch {
            data: Vec::with_capacity(BATCH_BYTES + 16 * 1024),
            messages: Vec::with_capacity(512),
        }
    }

    fn write_to<W: Write + Seek>(&self, writer: &mut mcap::Writer<W>) -> mcap::McapResult<()> {
        let mut start = 0;
        for (header, end) in &self.messages {
            writer.write_to_known_channel(header, &self.data[start..*end])?;
            start = *end;
        }
        Ok(())
    }

    fn clear(&mut self) {
        self.data.clear();
        self.messages.clear();
    }
}

/// What the writer thread is asked to do, in order.
enum Command {
    Messages(Batch),
    Metadata(Metadata),
    Attachment(mcap::Attachment<'static>),
}

/// The writer thread's result: the writer and the file's summary, or the first error.
type Finished<W> = Result<(W, mcap::Summary), mcap::McapError>;

/// Where encoded messages go.
enum Sink<W: Write + Seek + Send + 'static> {
    /// Written on the caller's thread.
    Inline(Box<mcap::Writer<W>>),
    /// Batched to a writer thread.
    Thread {
        batch: Batch,
        spare: Receiver<Batch>,
        thread: WriterThread<W>,
    },
    /// The writer thread failed and its error was returned; nothing more is written.
    Failed,
}

/// The writer thread and the channel to it; dropping it hangs up and waits for the thread, so
/// that no writer thread outlives its recorder.
struct WriterThread<W> {
    commands: Option<SyncSender<Command>>,
    thread: Option<JoinHandle<Finished<W>>>,
}

impl<W> WriterThread<W> {
    /// Hangs up and returns what the thread returned (`None` if it was already joined).
    fn join(&mut self) -> Option<Finished<W>> {
        drop(self.commands.take());
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => Some(result),
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => None,
        }
    }
}

impl<W> Drop for WriterThread<W> {
    fn drop(&mut self) {
        drop(self.commands.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn writer_thread<W: Write + Seek + Send + 'static>(
    mut writer: mcap::Writer<W>,
    commands: Receiver<Command>,
    spare: Sender<Batch>,
) -> Finished<W> {
    // Ends when the recorder hangs up: after `finish`, or when it is dropped.
    while let Ok(command) = commands.recv() {
        match command {
            Command::Messages(mut batch) => {
                batch.write_to(&mut writer)?;
                batch.clear();
                // The recorder may be gone already (dropped); the batch is then freed here.
                let _ = spare.send(batch);
            }
            Command::Metadata(m) => writer.write_metadata(&m)?,
            Command::Attachment(a) => writer.attach(&a)?,
        }
    }
    let summary = writer.finish()?;
    Ok((writer.into_inner(), summary))
}

impl<W: Write + Seek + Send + 'static> Sink<W> {
    /// Hands a command to the writer thread (or runs it inline). After an error of the writer
    /// thread, returns that error once, then errors saying that the writer already failed.
    fn run(&mut self, command: Command) -> RecordResult<()> {
        match self {
            Sink::Inline(w) => {
                match command {
                    Command::Messages(b) => b.write_to(w)?,
                    Command::Metadata(m) => w.write_metadata(&m)?,
                    Command::Attachment(a) => w.attach(&a)?,
                }
                Ok(())
            }
            Sink::Thread { thread, .. } => {
                let sent = thread
                    .commands
                    .as_ref()
                    .is_some_and(|c| c.send(command).is_ok());
                if sent { Ok(()) } else { Err(self.fail()) }
            }
            Sink::Failed => Err(mcap::McapError::AttemptedWriteAfterFailure.into()),
        }
    }

    /// The writer thread has stopped on an error: join it and return the error.
    fn fail(&mut self) -> RecordError {
        let result = match self {
            Sink::Thread { thread, .. } => thread.join(),
            _ => None,
        };
        *self = Sink::Failed;
        match result {
            Some(Err(e)) => e.into(),
            _ => mcap::McapError::AttemptedWriteAfterFailure.into(),
        }
    }

    /// Queues the pending batch (if any messages) for the writer thread.
    fn flush_batch(&mut self) -> RecordResult<()> {
        let Sink::Thread { batch, spare, .. } = self else {
            return Ok(());
        };
        if batch.messages.is_empty() {
            return Ok(());
        }
        let next = spare.try_recv().unwrap_or_else(|_| Batch::with_capacity());
        let full = std::mem::replace(batch, next);
        self.run(Command::Messages(full))
    }

    /// Writes one message (into the batch, or inline).
    fn message(&mut self, header: MessageHeader, data: &[u8]) -> RecordResult<()> {
        match self {
            Sink::Inline(w) => Ok(w.write_to_known_channel(&header, data)?),
            Sink::Thread { batch, .. } => {
                batch.data.extend_from_slice(data);
                batch.messages.push((header, batch.data.len()));
                if batch.data.len() >= BATCH_BYTES {
                    self.flush_batch()?;
                }
                Ok(())
            }
            Sink::Failed => Err(mcap::McapError::AttemptedWriteAfterFailure.into()),
        }
    }

    /// Writes what is pending and the summary; returns the writer and the summary.
    fn finish(&mut self) -> RecordResult<(W, mcap::Summary)> {
        self.flush_batch()?;
        match std::mem::replace(self, Sink::Failed) {
            Sink::Inline(mut w) => {
                let summary = w.finish()?;
                Ok((w.into_inner(), summary))
            }
            Sink::Thread { mut thread, .. } => match thread.join() {
                Some(result) => Ok(result?),
                None => Err(mcap::McapError::AttemptedWriteAfterFailure.into()),
            },
            Sink::Failed => Err(mcap::McapError::AttemptedWriteAfterFailure.into()),
        }
    }
}

impl<W: Write + Seek + Send + 'static> Recorder<W> {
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
        let encoder = MessageEncoder::new(geometry, road)?
            .signal_encoding(options.signal_encoding, options.suspension_forces);
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        // Every emit_*/repeat_* option stays at its default (indexed file, summary, statistics).
        // A fixed zstd worker count (not the machine's CPU count): the same bytes on any machine.
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .compression_threads(options.compression_threads)
            .compression_level(options.compression_level)
            .chunk_size(Some(options.chunk_size_bytes))
            .profile("")
            .library(LIBRARY)
            .create(w)?;
        // Each schema is written once, before its first channel.
        let mut schema_ids: BTreeMap<&str, u16> = BTreeMap::new();
        let none = BTreeMap::new();
        let mut channels = [0u16; 7];
        for topic in Topic::ALL {
            let schema = topic.schema(options.signal_encoding, options.suspension_forces);
            let id = match schema_ids.get(schema.name) {
                Some(id) => *id,
                None => {
                    let text = schema.text.as_bytes();
                    let id = writer.add_schema(schema.name, schema.schema_encoding, text)?;
                    schema_ids.insert(schema.name, id);
                    id
                }
            };
            channels[topic.index()] =
                writer.add_channel(id, topic.name(), schema.message_encoding, &none)?;
        }
        let sink = if options.background_writer {
            let (commands, queue) = mpsc::sync_channel(BATCHES_IN_FLIGHT);
            let (give_back, spare) = mpsc::channel();
            let thread = std::thread::Builder::new()
                .name("mcap-writer".into())
                .spawn(move || writer_thread(writer, queue, give_back))
                .map_err(|e| {
                    RecordError::Setup(format!("cannot start the MCAP writer thread: {e}"))
                })?;
            Sink::Thread {
                batch: Batch::with_capacity(),
                spare,
                thread: WriterThread {
                    commands: Some(commands),
                    thread: Some(thread),
                },
            }
        } else {
            Sink::Inline(Box::new(writer))
        };
        Ok(Recorder {
            sink,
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
        self.sink.flush_batch()?;
        self.sink.run(Command::Metadata(Metadata {
            name: name.to_owned(),
            metadata: metadata.clone(),
        }))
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
        self.sink.flush_batch()?;
        self.sink.run(Command::Attachment(mcap::Attachment {
            log_time: log_time_ns,
            create_time: log_time_ns,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            data: Cow::Owned(data.to_vec()),
        }))
    }

    /// Writes `/body` and the four `/wheel/*` messages of one step.
    ///
    /// # Errors
    /// A non-finite value, a log time that is 0 or goes backwards, or a write error (with the
    /// background writer: of an earlier message).
    pub fn write_signals(
        &mut self,
        log_time_ns: u64,
        body: &BodyFrame,
        wheels: &Corners<WheelFrame>,
    ) -> RecordResult<()> {
        let Recorder {
            sink,
            channels,
            sequence,
            encoder,
        } = self;
        encoder.signals(log_time_ns, body, wheels, &mut |topic, data| {
            sink.message(header(channels, sequence, topic, log_time_ns), data)
        })
    }

    /// Writes `/tf` for one step, and `/scene` when the car has entered a new road cell (and at
    /// the first call).
    ///
    /// # Errors
    /// A non-finite value, a bad log time, or a write error.
    pub fn write_pose(&mut self, log_time_ns: u64, pose: &PoseFrame) -> RecordResult<()> {
        let Recorder {
            sink,
            channels,
            sequence,
            encoder,
        } = self;
        encoder.pose(log_time_ns, pose, &mut |topic, data| {
            sink.message(header(channels, sequence, topic, log_time_ns), data)
        })
    }

    /// Writes the summary section and footer, and returns the writer and the statistics.
    ///
    /// # Errors
    /// A write error (the file is then incomplete).
    pub fn finish(mut self) -> RecordResult<(W, RecordStats)> {
        let (w, summary) = self.sink.finish()?;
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
        Ok((w, out))
    }
}

/// The header of the next message of `topic`: its channel and the topic's next sequence number.
fn header(
    channels: &[u16; 7],
    sequence: &mut [u32; 7],
    topic: Topic,
    log_time_ns: u64,
) -> MessageHeader {
    let seq = &mut sequence[topic.index()];
    *seq = seq.wrapping_add(1);
    MessageHeader {
        channel_id: channels[topic.index()],
        sequence: *seq,
        log_time: log_time_ns,
        publish_time: log_time_ns,
    }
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
        let (sink, stats) = recorder.finish().map_err(|e| e.for_file(&self.target))?;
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
