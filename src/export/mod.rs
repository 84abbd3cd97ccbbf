//! Outputs: the JSON documents of FORMATS.md, SVG figures, CSV tracks, ground-station exports
//! (GeoJSON, QGroundControl `.plan`, MAVLink WPL 110: [`ground`]), and atomic file writing.
//!
//! Every writer turns a finished plan or simulation into bytes; [`write_atomic`] is the one place
//! bytes reach the disk, through a temporary file in the destination directory renamed into
//! place, so a failed or refused run never leaves a partial file.

pub mod csv;
pub mod densify;
pub mod geojson;
pub mod ground;
pub mod json;
mod pretty;
pub mod qgc;
pub mod sim;
pub mod svg;
pub mod wpl;

use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically: a temporary file beside it, flushed, then renamed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    staged(path, bytes)?.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// `bytes` in a temporary file beside `path`, synced to the disk, not yet renamed into place.
fn staged(path: &Path, bytes: &[u8]) -> std::io::Result<tempfile::NamedTempFile> {
    staged_parts(path, &[bytes])
}

/// [`staged`] with the file's bytes given as consecutive parts.
fn staged_parts(path: &Path, parts: &[impl AsRef<[u8]>]) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new().prefix(".uavcoop-").suffix(".tmp").tempfile_in(dir)?;
    for part in parts {
        tmp.write_all(part.as_ref())?;
    }
    // Temporary files are created 0600; outputs are ordinary files (0644 before the umask).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    tmp.as_file().sync_all()?;
    Ok(tmp)
}

/// Write several files atomically each, only after all of them have been produced in memory.
/// Creates `dir`, and the subdirectories that names like `qgc/U1.plan` need.
///
/// Every file is staged (written to its temporary file and synced) in parallel, so the disk
/// syncs overlap; the renames follow only once all are staged, so a failure leaves none of the
/// files new (the temporary files are removed).
pub fn write_all(dir: &Path, files: &[(String, Vec<u8>)]) -> std::io::Result<()> {
    use rayon::prelude::*;
    let staging = Staging::new(dir)?;
    files.par_iter().try_for_each(|(name, bytes)| staging.stage(name, bytes))?;
    staging.commit()
}

/// Output files staged as soon as each is produced, while others are still being made: each is
/// written to a temporary file beside its place and synced, and [`Staging::commit`] renames
/// them all into place once every one is staged. Dropped without a commit (a failure on the
/// way), it removes its temporary files and no output file is new.
pub struct Staging {
    dir: std::path::PathBuf,
    staged: std::sync::Mutex<Vec<(std::path::PathBuf, tempfile::NamedTempFile)>>,
}

impl Staging {
    /// Staging into `dir` (created if missing).
    pub fn new(dir: &Path) -> std::io::Result<Staging> {
        std::fs::create_dir_all(dir)?;
        Ok(Staging { dir: dir.to_path_buf(), staged: std::sync::Mutex::new(Vec::new()) })
    }

    /// Stage file `name` (relative to the directory; subdirectories are created) with `bytes`.
    /// Safe to call from several threads at once.
    pub fn stage(&self, name: &str, bytes: &[u8]) -> std::io::Result<()> {
        self.stage_parts(name, &[bytes])
    }

    /// [`Staging::stage`] with the file's bytes given as consecutive parts (written in order,
    /// never joined in memory).
    pub fn stage_parts(&self, name: &str, parts: &[impl AsRef<[u8]>]) -> std::io::Result<()> {
        let path = self.dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        let tmp = staged_parts(&path, parts)?;
        self.staged.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push((path, tmp));
        Ok(())
    }

    /// Rename every staged file into place.
    pub fn commit(self) -> std::io::Result<()> {
        let staged = self.staged.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        for (path, tmp) in staged {
            tmp.persist(&path).map_err(|e| e.error)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1);
    }
}
