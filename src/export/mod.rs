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

/// Whether outputs are synced to the disk before they are renamed into place ([`sync_outputs`]).
static SYNC: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Make every output written from now on durable before it is renamed into place (`fsync`),
/// or not (the default). Either way a file appears whole or not at all to every program that
/// reads it while the machine runs, and a failed run never leaves a partial file; what `fsync`
/// adds is that a power cut just after a run cannot leave a renamed file without its bytes.
/// The price is waiting for the disk: at 20,000 threats the `plan` process writes 32 MB, and
/// syncing them took 30–50 ms more than writing them on the machine of the README's figures.
pub fn sync_outputs(on: bool) {
    SYNC.store(on, std::sync::atomic::Ordering::Relaxed);
}

fn syncing() -> bool {
    SYNC.load(std::sync::atomic::Ordering::Relaxed)
}

/// Write `bytes` to `path` atomically: a temporary file beside it, then renamed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    staged(path, bytes)?.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// `bytes` in a temporary file beside `path` (synced when [`sync_outputs`] says so), not yet
/// renamed into place.
fn staged(path: &Path, bytes: &[u8]) -> std::io::Result<tempfile::NamedTempFile> {
    let mut file = StagedFile::new(path)?;
    file.write(bytes)?;
    file.finish()
}

/// A temporary file beside its destination being written: its bytes go to the disk as they
/// come ([`start_writeback`]), and [`StagedFile::finish`] syncs it when [`sync_outputs`] says
/// so.
struct StagedFile {
    tmp: tempfile::NamedTempFile,
    written: usize,
    /// Bytes whose writeback has been started (a multiple of [`WRITEBACK_CHUNK`]).
    started: usize,
}

impl StagedFile {
    fn new(path: &Path) -> std::io::Result<StagedFile> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let tmp = tempfile::Builder::new().prefix(".uavcoop-").suffix(".tmp").tempfile_in(dir)?;
        Ok(StagedFile { tmp, written: 0, started: 0 })
    }

    /// Append `bytes`, and start the writeback of every whole [`WRITEBACK_CHUNK`] now written:
    /// whole chunks only, so that no page is sent to the disk while it is still being filled
    /// (a streamed file comes in parts as small as a few bytes).
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.tmp.write_all(bytes)?;
        self.written += bytes.len();
        let whole = self.written - self.written % WRITEBACK_CHUNK;
        if whole > self.started {
            start_writeback(self.tmp.as_file(), self.started, whole - self.started);
            self.started = whole;
        }
        Ok(())
    }

    /// The file with its final permissions (synced to the disk when [`sync_outputs`] says so),
    /// not yet renamed into place.
    fn finish(self) -> std::io::Result<tempfile::NamedTempFile> {
        // Temporary files are created 0600; outputs are ordinary files (0644 before the umask).
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            self.tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644))?;
        }
        if syncing() {
            self.tmp.as_file().sync_all()?;
        }
        Ok(self.tmp)
    }
}

/// Bytes of a file written between two requests to start their writeback ([`start_writeback`]).
const WRITEBACK_CHUNK: usize = 1 << 21;

/// Ask the kernel to start writing `len` bytes at `offset` of `file` to the disk now, without
/// waiting (Linux `sync_file_range(SYNC_FILE_RANGE_WRITE)`), so that the final `fsync` finds
/// most of a large file already on its way and waits for little more than the last chunk (at
/// 20,000 threats plan.json's sync took 50–60 ms after its 24 MB were written), and a rename
/// that replaces a file on ext4, which flushes the new one, finds little to flush. Elsewhere,
/// and on any error, nothing: the `fsync` still makes the file durable.
fn start_writeback(file: &std::fs::File, offset: usize, len: usize) {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: a plain system call on an open descriptor; it reads no memory of ours.
        unsafe {
            libc::sync_file_range(file.as_raw_fd(), offset as libc::off64_t, len as libc::off64_t, libc::SYNC_FILE_RANGE_WRITE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (file, offset, len);
}

/// Write several files atomically each, only after all of them have been produced in memory.
/// Creates `dir`, and the subdirectories that names like `qgc/U1.plan` need.
///
/// Every file is staged (written to its temporary file, synced when [`sync_outputs`] says so)
/// in parallel, so the disk syncs overlap; the renames follow only once all are staged, so a
/// failure leaves none of the files new (the temporary files are removed).
pub fn write_all(dir: &Path, files: &[(String, Vec<u8>)]) -> std::io::Result<()> {
    use rayon::prelude::*;
    let staging = Staging::new(dir)?;
    files.par_iter().try_for_each(|(name, bytes)| staging.stage(name, bytes))?;
    staging.commit()
}

/// Output files staged as soon as each is produced, while others are still being made: each is
/// written to a temporary file beside its place (synced when [`sync_outputs`] says so), and
/// [`Staging::commit`] renames them all into place once every one is staged. Dropped without a
/// commit (a failure on the way), it removes its temporary files and no output file is new.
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
        self.stage_with(name, |file| file.write(bytes))
    }

    /// [`Staging::stage`] with the file's `count` parts arriving numbered, in any order, from
    /// `parts`: each is written as soon as every part before it is (and dropped). An error if
    /// `parts` ends before all of them came (their producer failed).
    pub fn stage_stream(&self, name: &str, count: usize, parts: impl IntoIterator<Item = (usize, Vec<u8>)>) -> std::io::Result<()> {
        self.stage_with(name, |file| {
            let mut waiting = std::collections::BTreeMap::new();
            let mut next = 0;
            for (k, bytes) in parts {
                waiting.insert(k, bytes);
                while let Some(bytes) = waiting.remove(&next) {
                    file.write(&bytes)?;
                    next += 1;
                }
            }
            if next != count || !waiting.is_empty() {
                return Err(std::io::Error::other(format!("{name}: {next} of {count} parts were produced")));
            }
            Ok(())
        })
    }

    /// Stage file `name` with the bytes `write` gives its temporary file.
    fn stage_with(&self, name: &str, write: impl FnOnce(&mut StagedFile) -> std::io::Result<()>) -> std::io::Result<()> {
        let path = self.dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        let mut file = StagedFile::new(&path)?;
        write(&mut file)?;
        let tmp = file.finish()?;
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

    #[test]
    fn a_streamed_file_is_its_parts_in_order_whatever_their_arrival() {
        let d = tempfile::tempdir().unwrap();
        // Parts large enough to take several writeback chunks, arriving out of order.
        let parts: Vec<Vec<u8>> = (0..5u8).map(|k| vec![b'a' + k; (k as usize) * WRITEBACK_CHUNK / 2 + 3]).collect();
        let staging = Staging::new(d.path()).unwrap();
        let order = [3, 0, 4, 1, 2];
        staging.stage_stream("s/f.json", parts.len(), order.iter().map(|&k| (k, parts[k].clone()))).unwrap();
        // One part missing: refused, and nothing of it is committed.
        let short = staging.stage_stream("g.json", 3, [(0, b"x".to_vec()), (2, b"z".to_vec())]);
        assert!(short.unwrap_err().to_string().contains("1 of 3 parts"));
        staging.commit().unwrap();
        assert_eq!(std::fs::read(d.path().join("s/f.json")).unwrap(), parts.concat());
        let mut names: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        names.sort();
        assert_eq!(names, ["s"]);
    }
}
