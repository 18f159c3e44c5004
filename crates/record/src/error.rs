//! The recorder's error type.

use std::path::PathBuf;

/// Everything that can go wrong while recording.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The MCAP writer failed (I/O error, disk full, ...). The message includes the cause.
    #[error("MCAP write failed: {}", chain(.0))]
    Mcap(mcap::McapError),
    /// A file-system operation on the output failed.
    #[error("{what} {}: {source}", path.display())]
    Io {
        /// What was being done ("cannot create MCAP file", ...).
        what: &'static str,
        /// The path concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The target file exists and overwriting was not allowed. The message is front-end
    /// neutral: the front end says how to allow it (the command line's `--force`, the Python
    /// package's `overwrite=True`).
    #[error("MCAP file {} already exists", path.display())]
    Exists {
        /// The existing file.
        path: PathBuf,
    },
    /// A value to record is NaN or infinite (JSON would turn it into `null`).
    #[error(
        "refusing to record non-finite value {value} in {topic} field `{field}` at log time {log_time_ns} ns"
    )]
    NonFinite {
        /// Topic of the message.
        topic: &'static str,
        /// Field name.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// Log time of the message, ns.
        log_time_ns: u64,
    },
    /// Log times must start above zero and never decrease.
    #[error(
        "log time {log_time_ns} ns is invalid: it must be > 0 ns and >= the previous log time {previous_ns} ns"
    )]
    BadLogTime {
        /// The rejected log time, ns.
        log_time_ns: u64,
        /// The last accepted log time, ns (0 before the first message).
        previous_ns: u64,
    },
    /// A log time whose seconds do not fit the CDR timestamp (`int32 sec`: 68 years).
    #[error(
        "log time {log_time_ns} ns of {topic} does not fit the CDR timestamp (int32 seconds, 68 years); record with the JSON encoding (--mcap-encoding json)"
    )]
    CdrLogTime {
        /// Topic of the message.
        topic: &'static str,
        /// The log time, ns.
        log_time_ns: u64,
    },
    /// Invalid recorder setup (geometry, road profile, rates).
    #[error("invalid recorder setup: {0}")]
    Setup(String),
    /// A live-view address that is not `HOST:PORT`.
    #[error("invalid live address {addr:?}: {reason}")]
    LiveAddress {
        /// The address as given.
        addr: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The live-view server could not listen on its address (in use, not on this machine, ...).
    #[error("cannot listen on {addr}: {reason}")]
    Listen {
        /// The address, `HOST:PORT`.
        addr: String,
        /// Why, in words ("address in use", ...).
        reason: String,
    },
    /// The live-view server failed (a channel or the server could not be set up).
    #[error("live view failed: {0}")]
    Live(String),
}

/// Result alias of the recorder.
pub type RecordResult<T> = Result<T, RecordError>;

impl RecordError {
    /// The error of a write to the MCAP file `path`, naming the file: an MCAP writer error
    /// becomes [`RecordError::Io`] (`cannot write MCAP file PATH: No space left on device`),
    /// keeping its I/O error (and so its kind); every other error is returned as it is.
    pub fn for_file(self, path: &std::path::Path) -> RecordError {
        match self {
            RecordError::Mcap(e) => RecordError::Io {
                what: "cannot write MCAP file",
                path: path.to_owned(),
                source: match e {
                    mcap::McapError::Io(io) => io,
                    e => std::io::Error::other(chain(&e)),
                },
            },
            e => e,
        }
    }
}

impl From<mcap::McapError> for RecordError {
    fn from(e: mcap::McapError) -> Self {
        RecordError::Mcap(unwrap_binrw_io(e))
    }
}

/// The `mcap` crate writes a record's fixed fields with binrw and wraps binrw's error in an
/// `io::Error` of kind `Other` (`io::Error::other(binrw::Error::Io(e))`), so a full disk or a
/// file-size limit that strikes during those fields would lose its kind (and a caller its exit
/// code). Which write meets the failure depends on when the compressor flushes its output, so
/// unwrap it: the I/O error itself, with its kind.
fn unwrap_binrw_io(e: mcap::McapError) -> mcap::McapError {
    match e {
        mcap::McapError::Io(io) if io.get_ref().is_some_and(|i| i.is::<binrw::Error>()) => {
            let inner = io.into_inner().expect("checked above");
            match inner.downcast::<binrw::Error>() {
                Ok(b) => match *b {
                    binrw::Error::Io(io) => mcap::McapError::Io(io),
                    other => mcap::McapError::Io(std::io::Error::other(other)),
                },
                Err(inner) => mcap::McapError::Io(std::io::Error::other(inner)),
            }
        }
        e => e,
    }
}

/// An error and its sources, joined by ": " (the MCAP error alone says only "I/O error").
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_errors_wrapped_by_binrw_keep_their_kind() {
        let full = std::io::Error::from(std::io::ErrorKind::StorageFull);
        let wrapped = mcap::McapError::Io(std::io::Error::other(binrw::Error::Io(full)));
        match RecordError::from(wrapped) {
            RecordError::Mcap(mcap::McapError::Io(io)) => {
                assert_eq!(io.kind(), std::io::ErrorKind::StorageFull);
            }
            e => panic!("{e:?}"),
        }
        // Named for its file, the kind kept.
        let full = std::io::Error::from(std::io::ErrorKind::StorageFull);
        let named = RecordError::Mcap(mcap::McapError::Io(full)).for_file("/x/a.mcap".as_ref());
        assert!(
            named
                .to_string()
                .starts_with("cannot write MCAP file /x/a.mcap: "),
            "{named}"
        );
        match named {
            RecordError::Io { source, .. } => {
                assert_eq!(source.kind(), std::io::ErrorKind::StorageFull)
            }
            e => panic!("{e:?}"),
        }
        let plain = mcap::McapError::Io(std::io::Error::other("other"));
        assert!(matches!(
            RecordError::from(plain),
            RecordError::Mcap(mcap::McapError::Io(_))
        ));
    }
}
