//! Every write of the command line to its standard streams goes through here, so that a closed
//! or full stdout is an error like any other instead of a panic:
//!
//! - [`print()`] (readable text: control characters from user-supplied names are escaped) and
//!   [`print_data`] (JSON, CSV: written as they are) return an error. A reader that has gone
//!   (`ridesim modes | head -1`: EPIPE) gives [`StdoutClosed`], which `main` turns into a quiet
//!   exit with 141 (128 + SIGPIPE, what a shell reports for a program killed by the broken
//!   pipe); any other failure (`> /dev/full`: ENOSPC) is a one-line error with exit 1.
//! - [`eprint()`] writes a message line to stderr and never fails (a closed stderr is ignored):
//!   errors and the notices of an interruption. [`status()`] does the same for status lines
//!   (`wrote …`, timings), which `--quiet` silences ([`set_quiet`]).
//!
//! Data goes to stdout, everything else to stderr. An output file named `-` is standard output
//! ([`is_stdout`]); binary data is written there only when stdout is not a terminal
//! ([`check_binary_stdout`]).

use anyhow::bail;
use ridesim_sim::output::escape_control;
use std::io::{self, IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether `--quiet` was given.
static QUIET: AtomicBool = AtomicBool::new(false);

/// Sets `--quiet`: no status lines ([`status()`]) and no progress bars.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether `--quiet` was given.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// Whether an output path is `-`, standard output.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Refuses binary data (`what`, given by `flag`) on standard output when stdout is a terminal.
///
/// # Errors
/// Stdout is a terminal.
pub fn check_binary_stdout(flag: &str, what: &str) -> anyhow::Result<()> {
    if io::stdout().is_terminal() {
        bail!(
            "{flag} -: refusing to write {what} (binary) to a terminal; redirect standard output (`> file`, `| program`) or give a file name"
        );
    }
    Ok(())
}

/// Standard output was closed by its reader (broken pipe): exit quietly with 141.
#[derive(Debug)]
pub struct StdoutClosed;

impl std::fmt::Display for StdoutClosed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("standard output closed")
    }
}

impl std::error::Error for StdoutClosed {}

/// `text` with control characters escaped, line breaks kept.
pub fn escape_text(text: &str) -> String {
    text.split('\n')
        .map(escape_control)
        .collect::<Vec<_>>()
        .join("\n")
}

/// Writes `bytes` to stdout and flushes.
///
/// # Errors
/// [`StdoutClosed`] on a broken pipe; otherwise the I/O error, naming standard output.
pub fn print_data(bytes: &[u8]) -> anyhow::Result<()> {
    let mut out = io::stdout().lock();
    match out.write_all(bytes).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(e) => Err(anyhow::Error::new(e).context("cannot write to standard output")),
    }
}

/// Copies everything `reader` yields to stdout and flushes (a file of any size, streamed).
///
/// # Errors
/// As [`print_data`]; a read error of `reader`.
pub fn copy_to_stdout(reader: &mut impl io::Read) -> anyhow::Result<()> {
    let mut out = io::stdout().lock();
    match io::copy(reader, &mut out).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(e) => Err(anyhow::Error::new(e).context("cannot write to standard output")),
    }
}

/// Writes readable text to stdout (control characters escaped, see [`escape_text`]).
///
/// # Errors
/// As [`print_data`].
pub fn print(text: impl AsRef<str>) -> anyhow::Result<()> {
    print_data(escape_text(text.as_ref()).as_bytes())
}

/// Writes one message line to stderr (control characters escaped); never fails. For errors
/// and interruption notices, which `--quiet` keeps.
pub fn eprint(line: impl AsRef<str>) {
    let mut err = io::stderr().lock();
    let _ = writeln!(err, "{}", escape_text(line.as_ref()));
}

/// Writes one status line to stderr, as [`eprint()`], unless `--quiet` was given.
pub fn status(line: impl AsRef<str>) {
    if !quiet() {
        eprint(line);
    }
}
