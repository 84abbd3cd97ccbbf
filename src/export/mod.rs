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
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new().prefix(".uavcoop-").suffix(".tmp").tempfile_in(dir)?;
    tmp.write_all(bytes)?;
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
    std::fs::create_dir_all(dir)?;
    let paths: Vec<std::path::PathBuf> = files.iter().map(|(name, _)| dir.join(name)).collect();
    for parent in paths.iter().filter_map(|p| p.parent()) {
        std::fs::create_dir_all(parent)?;
    }
    let staged: Vec<tempfile::NamedTempFile> =
        paths.par_iter().zip(files.par_iter()).map(|(path, (_, bytes))| staged(path, bytes)).collect::<Result<_, _>>()?;
    for (tmp, path) in staged.into_iter().zip(&paths) {
        tmp.persist(path).map_err(|e| e.error)?;
    }
    Ok(())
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
