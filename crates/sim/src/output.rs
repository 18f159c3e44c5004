//! Output files and folders, written so that a failed or interrupted run never leaves a
//! half-written result at the target path and never replaces what it must not.
//!
//! One mechanism for every output:
//! - the target is checked first ([`check_output_target`]): only a missing path or a regular
//!   file can be written, never a folder, a symbolic link, a FIFO, a device or a socket, and an
//!   existing file only when replacing was asked for; [`ensure_not_input`] refuses an output that
//!   is one of the command's inputs;
//! - files are written under a temporary name in the same folder, created exclusively and
//!   registered with the process-wide registry of temporaries ([`crate::create_temporary`]), and
//!   moved into place at the end ([`AtomicFile`], [`write_atomic`], [`write_file`]); without
//!   replacing, the move refuses a file that appeared meanwhile (no-replace link);
//! - report folders are built in a temporary folder beside the target and swapped in at the end
//!   ([`StagedDir`]), under a lock file beside the target (one writer at a time). A folder is
//!   replaced only if it is empty or every entry in it is one ridesim wrote, as listed by the
//!   marker file [`REPORT_MARKER`] that ridesim writes into each report folder.
//!
//! Plus the helpers for messages about user-supplied values: [`fmt_value`] (numbers that stay
//! readable, 1e308 rather than 309 digits), [`escape_control`] (no control character from a
//! file name reaches the terminal), and [`one_line`], which every front end applies to an error
//! message (both, and [`readable_numbers`] for numbers already in the text).

use crate::CancelToken;
use crate::cancel::{TemporaryGuard, create_temporary};
use crate::error::{SimError, SimResult};
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The marker file of a report folder: JSON `{"written_by": ..., "files": [...]}` listing every
/// file ridesim wrote into the folder (relative paths with `/`).
pub const REPORT_MARKER: &str = ".ridesim-report";

/// `x` for a message: `{}` for ordinary magnitudes, `{:e}` for |x| ≥ 1e7 or 0 < |x| < 1e-4
/// (so 1e308 prints as `1e308`, not as 309 digits).
///
/// ```
/// use ridesim_sim::output::fmt_value;
/// assert_eq!(fmt_value(80.0), "80");
/// assert_eq!(fmt_value(1e308), "1e308");
/// assert_eq!(fmt_value(-2.5e-9), "-2.5e-9");
/// assert_eq!(fmt_value(f64::NAN), "NaN");
/// ```
pub fn fmt_value(x: f64) -> String {
    let a = x.abs();
    if x.is_finite() && (a >= 1e7 || (a > 0.0 && a < 1e-4)) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// `s` with every control character (`char::is_control`: newlines, escapes, BEL, ...) escaped
/// as `char::escape_debug` does, so that a user-supplied name cannot drive the terminal.
///
/// ```
/// use ridesim_sim::output::escape_control;
/// assert_eq!(escape_control("a\u{1b}[2Jb\n"), "a\\u{1b}[2Jb\\n");
/// assert_eq!(escape_control("Größe 225/45"), "Größe 225/45");
/// ```
pub fn escape_control(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

/// `text` with every number written out in more than 24 characters (`{}` of 1e308 is 309
/// digits) rewritten in exponent form by [`fmt_value`]; shorter ones (every u64 seed) stay as
/// they are.
///
/// ```
/// use ridesim_sim::output::readable_numbers;
/// let huge = format!("got {} km/h, seed 18446744073709551615", 1e308);
/// assert_eq!(readable_numbers(&huge), "got 1e308 km/h, seed 18446744073709551615");
/// assert_eq!(readable_numbers(&format!("x {}", 1e-30)), "x 1e-30");
/// // Digits that are part of a name (a path, a file name) are left as they are.
/// let path = "cannot read /runs/2026122204331212345678901/rep_12345678901234567890123456.json";
/// assert_eq!(readable_numbers(path), path);
/// let negative = format!("got {} N", -1e300);
/// assert_eq!(readable_numbers(&negative), "got -1e300 N");
/// ```
pub fn readable_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        // A character that joins digits into a name (a path, a file name): a letter, a digit,
        // a path separator or `_`; a `-` after one of them too (a sign stands alone).
        let in_name = |c: char| c.is_alphanumeric() || matches!(c, '/' | '\\' | '_');
        let joined = |k: usize| {
            in_name(chars[k])
                || chars[k] == '.'
                || (chars[k] == '-' && k > 0 && in_name(chars[k - 1]))
        };
        let starts = chars[i].is_ascii_digit() && (i == 0 || !joined(i - 1));
        if starts {
            let mut j = i;
            while j < chars.len() && (chars[j].is_ascii_digit() || chars[j] == '.') {
                j += 1;
            }
            let token: String = chars[i..j].iter().collect();
            let standalone = chars.get(j).is_none_or(|&c| !in_name(c));
            match token.parse::<f64>() {
                Ok(v) if token.len() > 24 && standalone => out.push_str(&fmt_value(v)),
                _ => out.push_str(&token),
            }
            i = j;
        } else {
            out.push(chars[i]);
            i += 1;
        }
    }
    out
}

/// An error message as every front end shows it (the command line on stderr, the Python
/// package in its exceptions): on one line (newlines become spaces), control characters
/// escaped ([`escape_control`]) and numbers readable ([`readable_numbers`]).
///
/// ```
/// use ridesim_sim::output::one_line;
/// let text = format!("speed_kmh must be <= 1000 km/h,\ngot {} km/h", 1e300);
/// assert_eq!(one_line(&text), "speed_kmh must be <= 1000 km/h, got 1e300 km/h");
/// ```
pub fn one_line(text: &str) -> String {
    readable_numbers(&escape_control(&text.replace('\n', " ")))
}

/// A temporary path next to `path` (same folder, so the final rename is atomic).
pub fn temp_path_for(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// What a file-system entry is, in words (`a regular file`, `a FIFO`, `a character device`, ...).
pub fn describe_file_type(t: fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a folder"
    } else if t.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

/// Checks that `path` may be written as an output file: a missing path, or a regular file when
/// `overwrite` is set. Anything else is refused, naming the path and what it is: a folder, a
/// symbolic link, a FIFO, a device or a socket (writing through or replacing those is never
/// what the user meant: `/dev/null` replaced by a file breaks the system), or an existing file
/// without `overwrite`.
///
/// # Errors
/// As above.
pub fn check_output_target(path: &Path, overwrite: bool) -> SimResult<()> {
    match fs::symlink_metadata(path) {
        Err(_) => Ok(()),
        Ok(m) if m.file_type().is_file() => {
            if overwrite {
                Ok(())
            } else {
                Err(SimError::Exists(format!(
                    "output file {} already exists",
                    path.display()
                )))
            }
        }
        Ok(m) => Err(SimError::Inconsistent(format!(
            "cannot write output file {}: it is {}, not a regular file (refusing to write through or replace it)",
            path.display(),
            describe_file_type(m.file_type())
        ))),
    }
}

/// Fails early (before a long run) if `path` cannot be an output file: its folder does not
/// exist, or it exists and is not a regular file ([`check_output_target`] with replacing
/// allowed).
///
/// # Errors
/// The folder is missing; the path is a folder, a link, a FIFO, a device or a socket.
pub fn check_output_folder(path: &Path) -> SimResult<()> {
    check_output_target(path, true)?;
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() && !p.is_dir() => {
            Err(SimError::Inconsistent(format!(
                "cannot write output file {}: folder {} does not exist",
                path.display(),
                p.display()
            )))
        }
        _ => Ok(()),
    }
}

/// `path` made absolute without requiring it to exist: its folder canonicalised, its name kept.
fn normalised(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = fs::canonicalize(path) {
        return Some(p);
    }
    let name = path.file_name()?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(fs::canonicalize(parent).ok()?.join(name))
}

/// Whether `a` and `b` name the same file: the same (device, inode) if both exist, else the
/// same canonicalised path.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (fs::metadata(a), fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    match (normalised(a), normalised(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// Refuses an output path that is one of the inputs (the same file under any name: compared by
/// device and inode, or canonicalised path), before anything is read or written: `road analyze
/// p.csv --psd-out p.csv`, `drive --vehicle v.json --summary-json v.json`. Give it every input
/// file of the command (vehicle, tire, road, model files); names that are not files (built-in
/// presets) never match an existing output.
///
/// ```
/// use ridesim_sim::output::ensure_not_input;
/// use std::path::Path;
/// let here = Path::new("Cargo.toml");
/// assert!(ensure_not_input(Path::new("out.json"), &[here]).is_ok());
/// assert!(ensure_not_input(Path::new("./Cargo.toml"), &[here]).is_err());
/// ```
///
/// # Errors
/// The output is one of the inputs, naming both.
pub fn ensure_not_input<P: AsRef<Path>>(output: &Path, inputs: &[P]) -> SimResult<()> {
    for input in inputs {
        let input = input.as_ref();
        if same_file(output, input) {
            return Err(SimError::Inconsistent(format!(
                "output {} is the input {}: refusing to overwrite an input",
                output.display(),
                input.display()
            )));
        }
    }
    Ok(())
}

/// Refuses two outputs of one command that name the same file (`--mcap a --timeseries a`).
///
/// # Errors
/// Two outputs are the same file, naming it.
pub fn ensure_distinct_outputs<P: AsRef<Path>>(outputs: &[P]) -> SimResult<()> {
    for (i, a) in outputs.iter().enumerate() {
        for b in &outputs[i + 1..] {
            if same_file(a.as_ref(), b.as_ref()) {
                return Err(SimError::Inconsistent(format!(
                    "output {} is named twice: give each output its own file",
                    b.as_ref().display()
                )));
            }
        }
    }
    Ok(())
}

/// Removes a stale entry at a temporary path of ours (same name and process id: left by a dead
/// process whose id was reused, or an earlier output of this one), without following links.
fn remove_stale(temp: &Path) {
    if let Ok(m) = fs::symlink_metadata(temp) {
        if m.is_dir() {
            let _ = fs::remove_dir_all(temp);
        } else {
            let _ = fs::remove_file(temp);
        }
    }
}

/// Creates the temporary file for `target` exclusively (never through a link or over another
/// file) and registers it.
///
/// # Errors
/// The file cannot be created; [`SimError::Cancelled`] once the program is aborting.
pub fn create_temp_file(
    target: &Path,
    cancel: Option<&CancelToken>,
) -> SimResult<(File, PathBuf, TemporaryGuard)> {
    let temp = temp_path_for(target);
    let (file, guard) = create_temporary(cancel, &temp, || {
        remove_stale(&temp);
        OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|e| SimError::io(format!("cannot write output file {}", target.display()), e))
    })?;
    Ok((file, temp, guard))
}

/// Moves the finished temporary file `temp` to `target`: replacing only a regular file, and
/// only when `overwrite` is set (else a no-replace hard link, so a file that appeared meanwhile
/// is never replaced).
///
/// # Errors
/// The target became something else than a regular file, or (without `overwrite`) exists, or
/// the move fails.
pub fn install_file(temp: &Path, target: &Path, overwrite: bool) -> SimResult<()> {
    check_output_target(target, overwrite)?;
    let err = |e| SimError::io(format!("cannot write output file {}", target.display()), e);
    if overwrite {
        return fs::rename(temp, target).map_err(err);
    }
    match fs::hard_link(temp, target) {
        Ok(()) => {
            let _ = fs::remove_file(temp);
            Ok(())
        }
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => check_output_target(target, false),
        // A file system without hard links: check, then rename (a small window remains).
        Err(_) => {
            check_output_target(target, false)?;
            fs::rename(temp, target).map_err(err)
        }
    }
}

/// Writes `bytes` to `path` atomically, replacing an existing regular file (see
/// [`write_file`]).
///
/// # Errors
/// If the folder does not exist or is not writable, or the path is not a regular file, naming
/// the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> SimResult<()> {
    write_file(path, bytes, true, None)
}

/// Writes `bytes` to `path` atomically through a registered temporary file: an existing regular
/// file is replaced only with `overwrite`; anything but a regular file is refused.
///
/// # Errors
/// As [`AtomicFile::create`] and [`AtomicFile::commit`].
pub fn write_file(
    path: &Path,
    bytes: &[u8],
    overwrite: bool,
    cancel: Option<&CancelToken>,
) -> SimResult<()> {
    let mut f = AtomicFile::create(path, overwrite, cancel)?;
    f.write_all(bytes)
        .map_err(|e| SimError::io(format!("cannot write output file {}", path.display()), e))?;
    f.commit()
}

/// A file being written under a temporary name; [`AtomicFile::commit`] moves it into place,
/// dropping it without a commit removes it.
pub struct AtomicFile {
    writer: Option<BufWriter<File>>,
    temp: PathBuf,
    target: PathBuf,
    overwrite: bool,
    _guard: TemporaryGuard,
}

impl AtomicFile {
    /// Starts writing `path`: refused if it exists and `overwrite` is false, or is anything but
    /// a regular file ([`check_output_target`]). The temporary file is created exclusively and
    /// registered (owned by `cancel`, if given) so that an abort removes it.
    ///
    /// # Errors
    /// As above, and a missing or unwritable folder.
    pub fn create(path: &Path, overwrite: bool, cancel: Option<&CancelToken>) -> SimResult<Self> {
        check_output_target(path, overwrite)?;
        check_output_folder(path)?;
        let (file, temp, guard) = create_temp_file(path, cancel)?;
        Ok(AtomicFile {
            writer: Some(BufWriter::with_capacity(256 * 1024, file)),
            _guard: guard,
            temp,
            target: path.to_path_buf(),
            overwrite,
        })
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// Flushes, syncs and moves the file into place ([`install_file`]).
    ///
    /// # Errors
    /// Any write error (disk full, ...) or a target that may not be replaced; the temporary
    /// file is then removed.
    pub fn commit(mut self) -> SimResult<()> {
        let target = self.target.clone();
        let err = |e| SimError::io(format!("cannot write output file {}", target.display()), e);
        let w = self.writer.take().expect("committed once");
        let result = (|| {
            let file = w.into_inner().map_err(|e| err(e.into_error()))?;
            file.sync_all().map_err(err)?;
            drop(file);
            install_file(&self.temp, &self.target, self.overwrite)
        })();
        if result.is_err() {
            let _ = fs::remove_file(&self.temp);
        }
        result
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.as_mut().expect("not committed").write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.as_mut().expect("not committed").flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            self.writer = None;
            let _ = fs::remove_file(&self.temp);
        }
    }
}

/// A report folder being built in a temporary folder beside its target, under a lock file
/// beside the target (`.NAME.lock`, holding the writer's process id) so that two runs never
/// write the same folder at once.
#[derive(Debug)]
pub struct StagedDir {
    temp: PathBuf,
    target: PathBuf,
    parent: PathBuf,
    lock: PathBuf,
    replace: bool,
    installed: bool,
    cancel: Option<CancelToken>,
    _guard: TemporaryGuard,
    _lock_guard: TemporaryGuard,
}

/// The files listed by the marker of `dir`, if it has a readable one.
fn read_marker(dir: &Path) -> Option<Vec<String>> {
    let text = fs::read_to_string(dir.join(REPORT_MARKER)).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("files")?
        .as_array()?
        .iter()
        .map(|f| f.as_str().map(str::to_string))
        .collect()
}

/// Whether `dir` holds a ridesim report (a readable [`REPORT_MARKER`]).
pub fn holds_report(dir: &Path) -> bool {
    read_marker(dir).is_some()
}

/// The entries of `dir`, sorted by name.
fn sorted_entries(dir: &Path) -> SimResult<Vec<fs::DirEntry>> {
    let mut v: Vec<fs::DirEntry> = fs::read_dir(dir)
        .and_then(|d| d.collect::<io::Result<Vec<_>>>())
        .map_err(|e| SimError::io(format!("cannot read output folder {}", dir.display()), e))?;
    v.sort_by_key(|e| e.file_name());
    Ok(v)
}

/// The first entry under `dir` (as `prefix/name`) that is not one of `files` (or a folder of
/// them), if any.
fn unexpected_entry(dir: &Path, prefix: &str, files: &[String]) -> SimResult<Option<String>> {
    for e in sorted_entries(dir)? {
        let name = e.file_name().to_string_lossy().into_owned();
        if prefix.is_empty() && name == REPORT_MARKER {
            continue;
        }
        if name.starts_with(PROBE_PREFIX) {
            continue; // a removability probe left by a killed run: removed with the report
        }
        let rel = format!("{prefix}{name}");
        let t = e
            .file_type()
            .map_err(|err| SimError::io(format!("cannot read {}", e.path().display()), err))?;
        if t.is_dir() {
            let inner = format!("{rel}/");
            if !files.iter().any(|f| f.starts_with(&inner)) {
                return Ok(Some(inner));
            }
            if let Some(bad) = unexpected_entry(&e.path(), &inner, files)? {
                return Ok(Some(bad));
            }
        } else if !t.is_file() {
            return Ok(Some(format!("{rel} ({})", describe_file_type(t))));
        } else if !files.contains(&rel) {
            return Ok(Some(rel));
        }
    }
    Ok(None)
}

/// Every regular file under `dir`, as relative paths with `/`, sorted.
fn list_files(dir: &Path, prefix: &str, out: &mut Vec<String>) -> SimResult<()> {
    for e in sorted_entries(dir)? {
        let name = format!("{prefix}{}", e.file_name().to_string_lossy());
        let t = e
            .file_type()
            .map_err(|err| SimError::io(format!("cannot read {}", e.path().display()), err))?;
        if t.is_dir() {
            list_files(&e.path(), &format!("{name}/"), out)?;
        } else if name != REPORT_MARKER {
            out.push(name);
        }
    }
    Ok(())
}

/// Checks that the folder `target` may be replaced by a report: it does not exist, is empty,
/// or (with `replace`) holds only files that ridesim wrote, as its [`REPORT_MARKER`] lists.
///
/// # Errors
/// A path that is not a folder (naming what it is); a folder without the marker, or with an
/// entry the marker does not list (naming the entry); a report without `replace`; with
/// `replace`, an entry that could not be removed (a read-only or immutable folder, an
/// immutable or append-only file: every folder is probed and every file linked), found before
/// anything is moved.
pub fn check_replaceable(target: &Path, replace: bool) -> SimResult<()> {
    let Ok(meta) = fs::symlink_metadata(target) else {
        return Ok(());
    };
    if !meta.is_dir() {
        return Err(SimError::Inconsistent(format!(
            "output folder {} exists and is {}: refusing to replace it",
            target.display(),
            describe_file_type(meta.file_type())
        )));
    }
    let entries = sorted_entries(target)?;
    let Some(first) = entries.first() else {
        return Ok(());
    };
    let Some(files) = read_marker(target) else {
        return Err(SimError::Inconsistent(format!(
            "output folder {} is not a ridesim report folder (no {REPORT_MARKER} marker) and holds `{}`: refusing to replace it",
            target.display(),
            first.file_name().to_string_lossy()
        )));
    };
    if let Some(bad) = unexpected_entry(target, "", &files)? {
        return Err(SimError::Inconsistent(format!(
            "output folder {} holds `{bad}`, which ridesim did not write (its {REPORT_MARKER} does not list it): refusing to replace it",
            target.display()
        )));
    }
    if !replace {
        return Err(SimError::Exists(format!(
            "output folder {} already holds a report",
            target.display()
        )));
    }
    check_removable(target, target)
}

/// Checks, before anything is moved, that every entry under `dir` (a folder of the report
/// `target`) can be removed, so that replacing the report never stops half-way and leaves the
/// old one behind: a probe file is created and removed in each folder (refused in a folder
/// that is read-only to us or immutable), and each file is linked and unlinked (refused for
/// an immutable or append-only file, which could not be removed either).
fn check_removable(target: &Path, dir: &Path) -> SimResult<()> {
    let refuse = |what: &Path, e: io::Error| {
        SimError::io(
            format!(
                "cannot replace output folder {}: {} cannot be removed",
                target.display(),
                what.display()
            ),
            e,
        )
    };
    // The probe's two names are registered, so that a second signal removes them; a probe
    // left by a killed run is skipped by `unexpected_entry`.
    let (probe, link) = probe_names(dir);
    let ((), _probe_guard) = create_temporary(None, &probe, || Ok(()))?;
    let ((), _link_guard) = create_temporary(None, &link, || Ok(()))?;
    // Where the folder has no hard links, its probe is all that can be checked.
    let links = probe_folder(dir).map_err(|(what, e)| refuse(&what, e))?;
    for e in sorted_entries(dir)? {
        let path = e.path();
        let t = e
            .file_type()
            .map_err(|err| SimError::io(format!("cannot read {}", path.display()), err))?;
        if t.is_dir() {
            check_removable(target, &path)?;
        } else if links {
            fs::hard_link(&path, &link).map_err(|err| refuse(&path, err))?;
            fs::remove_file(&link).map_err(|err| refuse(&link, err))?;
        }
    }
    Ok(())
}

/// The name prefix of the probe files of [`probe_folder`].
const PROBE_PREFIX: &str = ".ridesim-probe-";

/// The probe file of `dir` and the name it is linked to ([`probe_folder`]).
fn probe_names(dir: &Path) -> (PathBuf, PathBuf) {
    let pid = std::process::id();
    (
        dir.join(format!("{PROBE_PREFIX}{pid}")),
        dir.join(format!("{PROBE_PREFIX}{pid}-link")),
    )
}

/// Creates and removes a probe file in `dir` ([`probe_names`]) and links it once: whether the
/// folder has hard links (a link between two files of ours fails where it has none). It
/// takes no registry lock (the lock file is made while the registry is held): a caller that
/// may be interrupted registers the names itself.
///
/// # Errors
/// The entry that could not be created or removed (the folder is read-only to us or
/// immutable) and why.
fn probe_folder(dir: &Path) -> Result<bool, (PathBuf, io::Error)> {
    let (probe, link) = probe_names(dir);
    remove_stale(&probe);
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(|e| (dir.to_path_buf(), e))?;
    remove_stale(&link);
    let links = fs::hard_link(&probe, &link).is_ok();
    let _ = fs::remove_file(&link);
    fs::remove_file(&probe).map_err(|e| (probe.clone(), e))?;
    Ok(links)
}

/// The owner recorded in a lock file: `PID START` (the process id and its start time, in clock
/// ticks since boot as `/proc/PID/stat` gives it; `0` where there is no `/proc`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LockOwner {
    pid: u32,
    start: u64,
}

impl LockOwner {
    /// This process.
    fn me() -> LockOwner {
        let pid = std::process::id();
        LockOwner {
            pid,
            start: process_start(pid).unwrap_or(0),
        }
    }

    /// The text of a lock file: `PID START` and a newline.
    fn text(self) -> String {
        format!("{} {}\n", self.pid, self.start)
    }

    /// Parses a lock file's text (`PID START`; a bare `PID` as older ridesim wrote it has
    /// start time 0, unknown).
    fn parse(text: &str) -> Option<LockOwner> {
        let mut words = text.split_ascii_whitespace();
        let pid = words.next()?.parse().ok()?;
        let start = match words.next() {
            Some(w) => w.parse().ok()?,
            None => 0,
        };
        words.next().is_none().then_some(LockOwner { pid, start })
    }

    /// Whether the owner still runs: its process exists and, where both start times are
    /// known, started when the lock says (so a reused process id is not taken for the owner).
    /// Without `/proc` every owner is assumed alive.
    fn alive(self) -> bool {
        if !Path::new("/proc/self").exists() {
            return true;
        }
        // Our own id too is compared by start time: in a container every run may be PID 1,
        // and a lock left by a killed earlier run must not look like ours.
        match process_start(self.pid) {
            None => false,
            Some(start) => self.start == 0 || start == self.start,
        }
    }
}

/// The start time of process `pid` (field 22 of `/proc/PID/stat`, clock ticks since boot), if
/// it exists (Linux).
fn process_start(pid: u32) -> Option<u64> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after the last `)`.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_ascii_whitespace().nth(19)?.parse().ok()
}

/// How long a lock file that names no owner (empty or unreadable: never written by this
/// version, which writes its lock whole) is taken for one being written, s; older, it is stale.
const UNREADABLE_LOCK_GRACE_S: u64 = 10;

/// Creates the lock file `lock` holding `owner`, whole or not at all: the text is written to
/// a temporary file beside it, then linked to `lock` (a link never replaces an existing file),
/// so the lock is never seen empty and a failed write (a full disk) leaves no lock behind.
///
/// On a file system without hard links (vfat, some network and FUSE mounts) the lock is
/// created exclusively in place and then written: a lock seen empty for that moment is taken
/// for one being written ([`UNREADABLE_LOCK_GRACE_S`]), and a failed write removes it.
fn create_lock_file(lock: &Path, owner: LockOwner) -> io::Result<()> {
    let write_whole = |path: &Path| -> io::Result<()> {
        let mut f = OpenOptions::new().write(true).create_new(true).open(path)?;
        let written = f
            .write_all(owner.text().as_bytes())
            .and_then(|()| f.sync_all());
        if written.is_err() {
            let _ = fs::remove_file(path);
        }
        written
    };
    let temp = temp_path_for(lock);
    remove_stale(&temp);
    let linked = write_whole(&temp).and_then(|()| fs::hard_link(&temp, lock));
    let _ = fs::remove_file(&temp);
    match linked {
        Err(e) if e.kind() != io::ErrorKind::AlreadyExists && without_links(lock) => {
            write_whole(lock)
        }
        r => r,
    }
}

/// Whether the folder of `path` has no hard links ([`probe_folder`]).
fn without_links(path: &Path) -> bool {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    matches!(probe_folder(dir), Ok(false))
}

/// Whether the lock file `lock` may be taken over, with the text it was judged by: its owner
/// is gone (or it is gone itself), or it names no owner and is older than
/// [`UNREADABLE_LOCK_GRACE_S`]; else who holds it.
fn stale_lock(lock: &Path) -> Result<Option<String>, String> {
    let text = match fs::read_to_string(lock) {
        // Gone meanwhile (its run just ended): nothing to wait for.
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        r => r.unwrap_or_default(),
    };
    match LockOwner::parse(&text) {
        Some(owner) if owner.alive() => Err(format!("PID {}", owner.pid)),
        Some(_) => Ok(Some(text)),
        None => {
            let age = fs::symlink_metadata(lock)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .map_or(0, |d| d.as_secs());
            if age >= UNREADABLE_LOCK_GRACE_S {
                Ok(Some(text))
            } else {
                Err("process unknown: the lock file names no process yet".into())
            }
        }
    }
}

/// Removes the stale lock `lock`, judged stale by its text `judged`, without removing another
/// run's fresh lock: the lock is renamed aside first (one run wins the rename) and removed only
/// if what was renamed is still the judged text; otherwise it is put back (a run that replaced
/// the stale lock meanwhile keeps its lock) and `false` returned.
fn remove_stale_lock(lock: &Path, judged: &str) -> bool {
    let name = lock
        .file_name()
        .map_or(".lock".into(), |n| n.to_string_lossy().into_owned());
    let aside = lock.with_file_name(format!("{name}.stale-{}", std::process::id()));
    remove_stale(&aside);
    if fs::rename(lock, &aside).is_err() {
        return true; // gone already: try to create it
    }
    if fs::read_to_string(&aside).is_ok_and(|now| now == judged) {
        let _ = fs::remove_file(&aside);
        return true;
    }
    if fs::hard_link(&aside, lock).is_ok() {
        let _ = fs::remove_file(&aside);
    } else {
        let _ = fs::rename(&aside, lock);
    }
    false
}

/// Takes the lock file `lock` of `target`: created whole ([`create_lock_file`]) holding our
/// process id and start time; a stale lock ([`stale_lock`]: its owner is gone, or it is an
/// old lock naming no owner) is removed and the lock taken once more.
fn acquire_lock(
    lock: &Path,
    target: &Path,
    cancel: Option<&CancelToken>,
) -> SimResult<TemporaryGuard> {
    let owner = LockOwner::me();
    for attempt in 0..2 {
        let created = create_temporary(cancel, lock, || {
            create_lock_file(lock, owner)
                .map_err(|e| SimError::io(format!("cannot create lock file {}", lock.display()), e))
        });
        match created {
            Ok(((), guard)) => return Ok(guard),
            Err(SimError::Io { source, .. }) if source.kind() == io::ErrorKind::AlreadyExists => {
                let verdict = match stale_lock(lock) {
                    Ok(None) => Ok(()),
                    Ok(Some(judged)) if remove_stale_lock(lock, &judged) => Ok(()),
                    Ok(Some(_)) => Err("taken by another run just now".to_string()),
                    Err(holder) => Err(holder),
                };
                match verdict {
                    Ok(()) if attempt == 0 => {}
                    Ok(()) => break,
                    Err(holder) => {
                        return Err(SimError::Inconsistent(format!(
                            "output folder {} is being written by another ridesim run ({holder}, lock file {}): wait for it to finish, or remove the lock file if no ridesim runs",
                            target.display(),
                            lock.display()
                        )));
                    }
                }
            }
            Err(e) => return Err(e),
        }
    }
    Err(SimError::Inconsistent(format!(
        "cannot lock output folder {}: its lock file {} was taken again by another run",
        target.display(),
        lock.display()
    )))
}

impl StagedDir {
    /// Prepares to write the folder `target`: takes its lock, then refuses it unless
    /// [`check_replaceable`] allows it (missing, empty, or a ridesim report with `replace`).
    /// The temporary folder and the lock are registered (owned by `cancel`, if given).
    ///
    /// # Errors
    /// As above, and a missing parent folder or an uncreatable temporary folder.
    pub fn create(target: &Path, replace: bool, cancel: Option<&CancelToken>) -> SimResult<Self> {
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_path_buf();
        if !parent.is_dir() {
            return Err(SimError::Inconsistent(format!(
                "cannot create output folder {}: {} does not exist",
                target.display(),
                parent.display()
            )));
        }
        let name = target
            .file_name()
            .map_or("report".into(), |n| n.to_string_lossy().into_owned());
        let lock = parent.join(format!(".{name}.lock"));
        let lock_guard = acquire_lock(&lock, target, cancel)?;
        let unlock = |e: SimError| {
            let _ = fs::remove_file(&lock);
            e
        };
        check_replaceable(target, replace).map_err(unlock)?;
        let temp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
        let ((), guard) = create_temporary(cancel, &temp, || {
            remove_stale(&temp);
            fs::create_dir(&temp).map_err(|e| {
                SimError::io(
                    format!("cannot create output folder {}", target.display()),
                    e,
                )
            })
        })
        .map_err(unlock)?;
        Ok(StagedDir {
            _guard: guard,
            _lock_guard: lock_guard,
            temp,
            target: target.to_path_buf(),
            parent,
            lock,
            replace,
            installed: false,
            cancel: cancel.cloned(),
        })
    }

    /// The temporary folder to write into.
    pub fn path(&self) -> &Path {
        &self.temp
    }

    /// The target folder.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes the [`REPORT_MARKER`] (every file in the folder) and moves the finished folder into
    /// place, replacing the old report, if any, after checking it again (it may have changed
    /// during the run).
    ///
    /// # Errors
    /// The target may no longer be replaced; a write or rename that fails (the temporary folder
    /// is then removed, the old report kept).
    pub fn install(mut self) -> SimResult<()> {
        check_replaceable(&self.target, self.replace)?;
        let mut files = Vec::new();
        list_files(&self.temp, "", &mut files)?;
        let marker = serde_json::json!({
            "written_by": concat!("ridesim-sim ", env!("CARGO_PKG_VERSION")),
            "about": "the files ridesim wrote into this report folder: `ridesim compare --force` replaces the folder only while every entry in it is listed here",
            "files": files,
        });
        let text = serde_json::to_string_pretty(&marker).unwrap_or_default();
        fs::write(self.temp.join(REPORT_MARKER), text + "\n").map_err(|e| {
            SimError::io(
                format!("cannot write the report into {}", self.temp.display()),
                e,
            )
        })?;
        let out = self.target.clone();
        let mv = |from: &Path| {
            fs::rename(from, &out).map_err(|e| {
                SimError::io(format!("cannot move the report into {}", out.display()), e)
            })
        };
        if fs::symlink_metadata(&out).is_ok() {
            let name = out
                .file_name()
                .map_or("report".into(), |n| n.to_string_lossy().into_owned());
            let old = self
                .parent
                .join(format!(".{name}.old-{}", std::process::id()));
            let ((), old_guard) = create_temporary(self.cancel.as_ref(), &old, || {
                remove_stale(&old);
                fs::rename(&out, &old)
                    .map_err(|e| SimError::io(format!("cannot replace {}", out.display()), e))
            })?;
            if let Err(e) = mv(&self.temp) {
                let _ = fs::rename(&old, &out);
                return Err(e);
            }
            // check_replaceable found every entry removable; should that have changed since,
            // say what is left rather than leave it unannounced.
            let removed = fs::remove_dir_all(&old);
            drop(old_guard);
            removed.map_err(|e| {
                SimError::io(
                    format!(
                        "the report is in {}, but the old report moved to {} could not be removed",
                        out.display(),
                        old.display()
                    ),
                    e,
                )
            })?;
        } else {
            mv(&self.temp)?;
        }
        self.installed = true;
        Ok(())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.installed {
            let _ = fs::remove_dir_all(&self.temp);
        }
        let _ = fs::remove_file(&self.lock);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ridesim-sim-out-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn an_uncommitted_file_leaves_nothing() {
        let d = scratch("atomic");
        let p = d.join("a.csv");
        {
            let mut f = AtomicFile::create(&p, false, None).unwrap();
            f.write_all(b"x").unwrap();
        }
        assert_eq!(fs::read_dir(&d).unwrap().count(), 0);
        let mut f = AtomicFile::create(&p, false, None).unwrap();
        f.write_all(b"y").unwrap();
        f.commit().unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"y");
        let e = AtomicFile::create(&p, false, None).err().unwrap();
        assert!(e.to_string().contains("already exists"), "{e}");
        // Front-end neutral: each front end says how to ask for replacing (`--force`,
        // `overwrite=True`).
        assert!(
            e.refuses_replacing() && !e.to_string().contains("--force"),
            "{e}"
        );
        // A file that appears while writing is not replaced without overwrite.
        let q = d.join("b.csv");
        let mut f = AtomicFile::create(&q, false, None).unwrap();
        fs::write(&q, "theirs").unwrap();
        f.write_all(b"ours").unwrap();
        assert!(f.commit().is_err());
        assert_eq!(fs::read(&q).unwrap(), b"theirs");
        assert_eq!(names(&d), ["a.csv", "b.csv"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn only_regular_files_are_outputs() {
        let d = scratch("kinds");
        let target = d.join("t.txt");
        fs::write(&target, "keep").unwrap();
        let link = d.join("l.json");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        for (p, what) in [
            (link.as_path(), "symbolic link"),
            (Path::new("/dev/null"), "character device"),
            (d.as_path(), "folder"),
        ] {
            let e = write_file(p, b"x", true, None).unwrap_err().to_string();
            assert!(
                e.contains(what) && e.contains(&p.display().to_string()),
                "{e}"
            );
        }
        assert_eq!(fs::read(&target).unwrap(), b"keep");
        assert!(ensure_not_input(&link, &[&target]).is_err(), "same inode");
        assert!(ensure_not_input(&d.join("new.json"), &[&target]).is_ok());
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_folder_with_user_files_is_never_replaced() {
        let d = scratch("staged");
        let out = d.join("r");
        fs::create_dir_all(&out).unwrap();
        fs::write(out.join("thesis.tex"), "x").unwrap();
        let e = StagedDir::create(&out, true, None).unwrap_err();
        assert!(e.to_string().contains("refusing"), "{e}");
        // A report written by ridesim is replaced, but not once a user file is added to it.
        let rep = d.join("rep");
        let s = StagedDir::create(&rep, false, None).unwrap();
        fs::create_dir(s.path().join("mcap")).unwrap();
        fs::write(s.path().join("mcap/a.mcap"), "m").unwrap();
        fs::write(s.path().join("report.md"), "r").unwrap();
        s.install().unwrap();
        assert_eq!(read_marker(&rep).unwrap(), ["mcap/a.mcap", "report.md"]);
        let e = StagedDir::create(&rep, false, None).unwrap_err();
        assert!(e.refuses_replacing(), "{e}");
        assert!(e.to_string().ends_with("already holds a report"), "{e}");
        StagedDir::create(&rep, true, None)
            .unwrap()
            .install()
            .unwrap();
        assert_eq!(read_marker(&rep).unwrap(), Vec::<String>::new());
        fs::write(rep.join("notes.txt"), "mine").unwrap();
        let e = StagedDir::create(&rep, true, None).unwrap_err();
        assert!(e.to_string().contains("`notes.txt`"), "{e}");
        assert_eq!(names(&d), ["r", "rep"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_locked_folder_is_refused() {
        let d = scratch("lock");
        let out = d.join("rep");
        let first = StagedDir::create(&out, false, None).unwrap();
        let e = StagedDir::create(&out, false, None).unwrap_err();
        assert!(e.to_string().contains("another ridesim run"), "{e}");
        drop(first);
        assert_eq!(names(&d), Vec::<String>::new(), "no lock left behind");
        let lock = d.join(".rep.lock");
        let take = |text: &str| {
            fs::write(&lock, text).unwrap();
            let r = StagedDir::create(&out, true, None).map(drop);
            let _ = fs::remove_file(&lock);
            r
        };
        if Path::new("/proc/self").exists() {
            // A stale lock (a process that is gone, in the old form and the new) is taken over.
            take("4000000000\n").unwrap();
            take("4000000000 17\n").unwrap();
            // A live process id that started at another time is a reused id: stale.
            let parent = std::os::unix::process::parent_id();
            let start = process_start(parent).unwrap();
            take(&format!("{parent} {}\n", start + 1)).unwrap();
            // Our own id with another start time: a killed earlier run (PID 1 in a container).
            let me = LockOwner::me();
            take(&format!("{} {}\n", me.pid, me.start + 1)).unwrap();
            let e = take(&format!("{parent} {start}\n"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(&format!("PID {parent}")), "{e}");
            // A lock naming no owner is being written for a moment, then stale.
            let e = take("").unwrap_err().to_string();
            assert!(e.contains("names no process"), "{e}");
            fs::write(&lock, "").unwrap();
            let old = std::time::SystemTime::now()
                - std::time::Duration::from_secs(UNREADABLE_LOCK_GRACE_S + 5);
            File::options()
                .write(true)
                .open(&lock)
                .unwrap()
                .set_modified(old)
                .unwrap();
            StagedDir::create(&out, true, None).unwrap();
        }
        assert_eq!(names(&d), Vec::<String>::new(), "no lock left behind");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_lock_is_written_whole_with_its_owner() {
        let d = scratch("lockfile");
        let lock = d.join(".x.lock");
        let me = LockOwner::me();
        create_lock_file(&lock, me).unwrap();
        assert_eq!(
            LockOwner::parse(&fs::read_to_string(&lock).unwrap()),
            Some(me)
        );
        if Path::new("/proc/self").exists() {
            assert_ne!(me.start, 0, "the start time is known on Linux");
        }
        // A second lock is refused and leaves the first as it was, and no temporary.
        let e = create_lock_file(&lock, LockOwner { pid: 1, start: 2 }).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::AlreadyExists);
        assert_eq!(
            LockOwner::parse(&fs::read_to_string(&lock).unwrap()),
            Some(me)
        );
        assert_eq!(names(&d), [".x.lock"]);
        for bad in ["", "x", "12 y", "1 2 3", "-1 0"] {
            assert_eq!(LockOwner::parse(bad), None, "{bad:?}");
        }
        // Taking over a stale lock removes only the lock that was judged stale: a lock that
        // another run put there meanwhile stays.
        fs::write(&lock, "another run's lock\n").unwrap();
        assert!(!remove_stale_lock(&lock, "4000000000 1\n"));
        assert_eq!(fs::read_to_string(&lock).unwrap(), "another run's lock\n");
        assert!(remove_stale_lock(&lock, "another run's lock\n"));
        assert!(!lock.exists());
        assert!(remove_stale_lock(&lock, "x"), "a lock gone already");
        assert_eq!(names(&d), Vec::<String>::new());
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_probe_left_by_a_killed_run_does_not_block_replacing() {
        let d = scratch("probe");
        let rep = d.join("rep");
        StagedDir::create(&rep, false, None)
            .unwrap()
            .install()
            .unwrap();
        fs::write(rep.join(format!("{PROBE_PREFIX}99999")), "").unwrap();
        fs::create_dir(rep.join("sub")).unwrap();
        let e = StagedDir::create(&rep, true, None).unwrap_err().to_string();
        assert!(e.contains("`sub/`"), "a user's folder still blocks: {e}");
        fs::remove_dir(rep.join("sub")).unwrap();
        StagedDir::create(&rep, true, None)
            .unwrap()
            .install()
            .unwrap();
        assert_eq!(names(&rep), [REPORT_MARKER]);
        assert_eq!(names(&d), ["rep"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn numbers_and_names_stay_readable() {
        assert_eq!(fmt_value(1e308), "1e308");
        assert_eq!(fmt_value(0.5), "0.5");
        assert_eq!(fmt_value(0.0), "0");
        assert_eq!(escape_control("x\u{7}\ty"), "x\\u{7}\\ty");
    }
}
