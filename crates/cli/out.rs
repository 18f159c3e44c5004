//! Every write of the command line to its standard streams goes through here, so that a closed
//! or full stdout is an error like any other instead of a panic:
//!
//! - [`print()`] (readable text: control characters from user-supplied names are escaped) and
//!   [`print_data`] (JSON, CSV: written as they are) return an error. A reader that has gone
//!   (`ridesim modes | head -1`: EPIPE) gives [`StdoutClosed`], which `main` turns into a quiet
//!   exit with 141 (128 + SIGPIPE, what a shell reports for a program killed by the broken
//!   pipe); any other failure (`> /dev/full`: ENOSPC) is a one-line error with exit 1.
//! - [`eprint()`] writes a message line to stderr and never fails (a closed stderr is ignored).

use ridesim_sim::output::escape_control;
use std::io::{self, Write};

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

/// Writes readable text to stdout (control characters escaped, see [`escape_text`]).
///
/// # Errors
/// As [`print_data`].
pub fn print(text: impl AsRef<str>) -> anyhow::Result<()> {
    print_data(escape_text(text.as_ref()).as_bytes())
}

/// Writes one message line to stderr (control characters escaped); never fails.
pub fn eprint(line: impl AsRef<str>) {
    let mut err = io::stderr().lock();
    let _ = writeln!(err, "{}", escape_text(line.as_ref()));
}
