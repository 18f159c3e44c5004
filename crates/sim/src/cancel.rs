//! Cancellation shared by every long call: a [`CancelToken`] is cheap to clone, is checked by
//! drives (every few thousand steps) and studies (before and during each run), and remembers the
//! temporary files of work in progress so that an abort (a second Ctrl-C) can remove them.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

#[derive(Debug, Default)]
struct Inner {
    cancelled: AtomicBool,
    temporary: Mutex<Vec<PathBuf>>,
}

/// A shared cancellation flag (e.g. set by a Ctrl-C handler) plus the list of temporary files
/// and folders that the work holding it has in progress.
///
/// ```
/// let token = ridesim_sim::CancelToken::new();
/// let other = token.clone();
/// assert!(!token.is_cancelled());
/// other.cancel();
/// assert!(token.is_cancelled());
/// ```
#[derive(Clone, Debug, Default)]
pub struct CancelToken(Arc<Inner>);

impl CancelToken {
    /// A token that is not cancelled.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every holder to stop as soon as it can.
    pub fn cancel(&self) {
        self.0.cancelled.store(true, Ordering::SeqCst);
    }

    /// Whether [`CancelToken::cancel`] was called.
    #[inline]
    pub fn is_cancelled(&self) -> bool {
        self.0.cancelled.load(Ordering::Relaxed)
    }

    /// Registers a temporary file or folder of work in progress; the returned guard removes the
    /// registration when dropped (the file itself is the owner's business).
    pub fn track_temporary(&self, path: &Path) -> TemporaryGuard {
        if let Ok(mut v) = self.0.temporary.lock() {
            v.push(path.to_path_buf());
        }
        TemporaryGuard {
            token: self.clone(),
            path: path.to_path_buf(),
        }
    }

    /// The temporary files and folders registered now.
    pub fn temporaries(&self) -> Vec<PathBuf> {
        self.0
            .temporary
            .lock()
            .map(|v| v.clone())
            .unwrap_or_default()
    }

    /// Removes every registered temporary file or folder (for an abort that exits at once).
    pub fn remove_temporaries(&self) {
        for p in self.temporaries() {
            if p.is_dir() {
                let _ = std::fs::remove_dir_all(&p);
            } else {
                let _ = std::fs::remove_file(&p);
            }
        }
    }
}

/// Keeps a temporary path registered with a [`CancelToken`] while it lives.
#[derive(Debug)]
pub struct TemporaryGuard {
    token: CancelToken,
    path: PathBuf,
}

impl Drop for TemporaryGuard {
    fn drop(&mut self) {
        if let Ok(mut v) = self.token.0.temporary.lock()
            && let Some(i) = v.iter().position(|p| *p == self.path)
        {
            v.swap_remove(i);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporaries_are_tracked_while_the_guard_lives() {
        let t = CancelToken::new();
        let g = t.track_temporary(Path::new("/tmp/x"));
        assert_eq!(t.temporaries(), [PathBuf::from("/tmp/x")]);
        drop(g);
        assert!(t.temporaries().is_empty());
    }
}
