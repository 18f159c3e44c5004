//! Output files and folders written so that a failed or interrupted run never leaves a
//! half-written result at the target path: files are written under a temporary name in the same
//! folder and renamed into place ([`AtomicFile`], [`write_atomic`]); report folders are built in
//! a temporary folder beside the target and swapped in at the end ([`StagedDir`]), replacing
//! only an empty folder or an earlier ridesim report.

use crate::CancelToken;
use crate::cancel::TemporaryGuard;
use crate::error::{SimError, SimResult};
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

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

/// Fails early if `path`'s folder does not exist (before a long run).
///
/// # Errors
/// The folder is missing.
pub fn check_output_folder(path: &Path) -> SimResult<()> {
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

/// Writes `bytes` to `path` atomically.
///
/// # Errors
/// If the folder does not exist or is not writable, naming the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> SimResult<()> {
    let mut f = AtomicFile::create(path, true, None)?;
    f.write_all(bytes)
        .map_err(|e| SimError::io(format!("cannot write output file {}", path.display()), e))?;
    f.commit()
}

/// A file being written under a temporary name; [`AtomicFile::commit`] renames it into place,
/// dropping it without a commit removes it.
pub struct AtomicFile {
    writer: Option<BufWriter<File>>,
    temp: PathBuf,
    target: PathBuf,
    _guard: Option<TemporaryGuard>,
}

impl AtomicFile {
    /// Starts writing `path` (refused if it exists and `overwrite` is false, or is a folder).
    /// The temporary file is registered with `cancel` so an abort can remove it.
    ///
    /// # Errors
    /// An existing file without `overwrite`, a folder at the path, a missing or unwritable folder.
    pub fn create(path: &Path, overwrite: bool, cancel: Option<&CancelToken>) -> SimResult<Self> {
        if path.is_dir() {
            return Err(SimError::Inconsistent(format!(
                "cannot write output file {}: it is a folder",
                path.display()
            )));
        }
        if !overwrite && path.exists() {
            return Err(SimError::Inconsistent(format!(
                "output file {} already exists (use --force to replace it)",
                path.display()
            )));
        }
        check_output_folder(path)?;
        let temp = temp_path_for(path);
        let file = File::create(&temp)
            .map_err(|e| SimError::io(format!("cannot write output file {}", path.display()), e))?;
        Ok(AtomicFile {
            writer: Some(BufWriter::with_capacity(256 * 1024, file)),
            _guard: cancel.map(|c| c.track_temporary(&temp)),
            temp,
            target: path.to_path_buf(),
        })
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// Flushes, syncs and renames the file into place.
    ///
    /// # Errors
    /// Any write error (disk full, ...); the temporary file is then removed.
    pub fn commit(mut self) -> SimResult<()> {
        let target = self.target.clone();
        let err = |e| SimError::io(format!("cannot write output file {}", target.display()), e);
        let w = self.writer.take().expect("committed once");
        let file = w.into_inner().map_err(|e| err(e.into_error()))?;
        file.sync_all().map_err(err)?;
        drop(file);
        fs::rename(&self.temp, &self.target).map_err(err)?;
        Ok(())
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

/// A report folder being built in a temporary folder beside its target.
#[derive(Debug)]
pub struct StagedDir {
    temp: PathBuf,
    target: PathBuf,
    parent: PathBuf,
    installed: bool,
    _guard: Option<TemporaryGuard>,
}

/// Whether `dir` holds a ridesim report (its `report.md` and `summary.json`).
pub fn holds_report(dir: &Path) -> bool {
    dir.join("report.md").is_file() && dir.join("summary.json").is_file()
}

impl StagedDir {
    /// Prepares to write the folder `target`: refused if it exists and is not a folder, holds
    /// anything but a ridesim report, or holds a report and `replace` is false. The temporary
    /// folder is registered with `cancel`.
    ///
    /// # Errors
    /// As above, and a missing parent folder or an uncreatable temporary folder.
    pub fn create(target: &Path, replace: bool, cancel: Option<&CancelToken>) -> SimResult<Self> {
        let holds = holds_report(target);
        if target.exists() {
            if !target.is_dir() {
                return Err(SimError::Inconsistent(format!(
                    "output folder {} exists and is not a folder",
                    target.display()
                )));
            }
            let empty = fs::read_dir(target)
                .map(|mut d| d.next().is_none())
                .unwrap_or(false);
            if holds && !replace {
                return Err(SimError::Inconsistent(format!(
                    "output folder {} already holds a report (use --force to replace it)",
                    target.display()
                )));
            }
            if !holds && !empty {
                return Err(SimError::Inconsistent(format!(
                    "output folder {} exists and does not hold a ridesim report: refusing to replace it",
                    target.display()
                )));
            }
        }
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
        let temp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
        let _ = fs::remove_dir_all(&temp);
        fs::create_dir_all(&temp).map_err(|e| {
            SimError::io(
                format!("cannot create output folder {}", target.display()),
                e,
            )
        })?;
        Ok(StagedDir {
            _guard: cancel.map(|c| c.track_temporary(&temp)),
            temp,
            target: target.to_path_buf(),
            parent,
            installed: false,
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

    /// Moves the finished folder into place (replacing the old report, if any).
    ///
    /// # Errors
    /// A rename that fails; the temporary folder is then removed.
    pub fn install(mut self) -> SimResult<()> {
        let out = self.target.clone();
        let mv = |from: &Path| {
            fs::rename(from, &out).map_err(|e| {
                SimError::io(format!("cannot move the report into {}", out.display()), e)
            })
        };
        if out.exists() {
            let name = out
                .file_name()
                .map_or("report".into(), |n| n.to_string_lossy().into_owned());
            let old = self
                .parent
                .join(format!(".{name}.old-{}", std::process::id()));
            fs::rename(&out, &old)
                .map_err(|e| SimError::io(format!("cannot replace {}", out.display()), e))?;
            mv(&self.temp)?;
            let _ = fs::remove_dir_all(&old);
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
        fs::remove_dir_all(&d).unwrap();
    }
}
