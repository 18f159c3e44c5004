//! Cancellation shared by every long call, and the one registry of temporary files.
//!
//! A [`CancelToken`] is cheap to clone and is checked by drives (every few thousand steps) and
//! studies (before and during each run). Every temporary file or folder that ridesim creates
//! (an [`crate::output::AtomicFile`], a [`crate::output::StagedDir`], the MCAP recorder's
//! temporary file, a report folder's lock) is registered in one process-wide registry while it
//! exists, tagged with the token of the work that owns it (if any). A program that must exit at
//! once (a second signal) calls [`remove_all_temporaries`]: it removes every registered path and
//! refuses any new registration, so nothing created afterwards can be left behind either.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use crate::error::{SimError, SimResult};

#[derive(Debug)]
struct Inner {
    id: u64,
    cancelled: AtomicBool,
}

impl Default for Inner {
    fn default() -> Self {
        static NEXT: AtomicU64 = AtomicU64::new(1);
        Inner {
            id: NEXT.fetch_add(1, Ordering::Relaxed),
            cancelled: AtomicBool::new(false),
        }
    }
}

/// The process-wide registry of temporary paths: (owner token id or 0, path).
#[derive(Debug, Default)]
struct Registry {
    entries: Vec<(u64, PathBuf)>,
    /// Set by [`remove_all_temporaries`]: no new temporary may be created.
    aborting: bool,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    entries: Vec::new(),
    aborting: false,
});

fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

/// A shared cancellation flag (e.g. set by a signal handler), the owner of the temporary files
/// and folders of the work holding it.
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

    /// Registers an existing temporary file or folder of work in progress; the returned guard
    /// removes the registration when dropped (the file itself is the owner's business). Prefer
    /// [`create_temporary`], which creates and registers in one step.
    pub fn track_temporary(&self, path: &Path) -> TemporaryGuard {
        registry().entries.push((self.0.id, path.to_path_buf()));
        TemporaryGuard {
            owner: self.0.id,
            path: path.to_path_buf(),
        }
    }

    /// The temporary files and folders registered now by the work holding this token.
    pub fn temporaries(&self) -> Vec<PathBuf> {
        registry()
            .entries
            .iter()
            .filter(|(id, _)| *id == self.0.id)
            .map(|(_, p)| p.clone())
            .collect()
    }

    /// Removes the temporary files and folders registered by the work holding this token.
    pub fn remove_temporaries(&self) {
        let reg = registry();
        for (id, p) in &reg.entries {
            if *id == self.0.id {
                let _ = remove_path(p);
            }
        }
    }
}

/// Removes a file or folder (never following a link); whether there was one.
fn remove_path(p: &Path) -> bool {
    match std::fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => std::fs::remove_dir_all(p).is_ok(),
        Ok(_) => std::fs::remove_file(p).is_ok(),
        Err(_) => false,
    }
}

/// Creates a temporary file or folder with `create` and registers `path` (with `cancel` as its
/// owner, if given), as one step: [`remove_all_temporaries`] either runs before (and `create`
/// is then refused with [`SimError::Cancelled`]) or after (and removes what `create` made).
///
/// # Errors
/// [`SimError::Cancelled`] once [`remove_all_temporaries`] was called; `create`'s error.
pub fn create_temporary<T>(
    cancel: Option<&CancelToken>,
    path: &Path,
    create: impl FnOnce() -> SimResult<T>,
) -> SimResult<(T, TemporaryGuard)> {
    let mut reg = registry();
    if reg.aborting {
        return Err(SimError::Cancelled);
    }
    let value = create()?;
    let owner = cancel.map_or(0, |c| c.0.id);
    reg.entries.push((owner, path.to_path_buf()));
    Ok((
        value,
        TemporaryGuard {
            owner,
            path: path.to_path_buf(),
        },
    ))
}

/// Removes every registered temporary file and folder of the process, whatever its owner, and
/// refuses new ones from then on: for a program about to exit at once (a second signal).
/// Returns how many paths it removed.
pub fn remove_all_temporaries() -> usize {
    let mut reg = registry();
    reg.aborting = true;
    reg.entries.iter().filter(|(_, p)| remove_path(p)).count()
}

/// Keeps a temporary path registered while it lives.
#[derive(Debug)]
pub struct TemporaryGuard {
    owner: u64,
    path: PathBuf,
}

impl TemporaryGuard {
    /// The registered path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for TemporaryGuard {
    fn drop(&mut self) {
        let mut reg = registry();
        if let Some(i) = reg
            .entries
            .iter()
            .position(|(o, p)| *o == self.owner && *p == self.path)
        {
            reg.entries.swap_remove(i);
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
        assert!(CancelToken::new().temporaries().is_empty(), "per owner");
        drop(g);
        assert!(t.temporaries().is_empty());
        let ((), g) = create_temporary(Some(&t), Path::new("/tmp/y"), || Ok(())).unwrap();
        assert_eq!(g.path(), Path::new("/tmp/y"));
        assert_eq!(t.temporaries(), [PathBuf::from("/tmp/y")]);
    }
}
