//! Atomic file replacement: readers of a result file see either the old content or the complete
//! new content, never a partial write (an interrupted run, a full disk, a failed serializer).

use crate::error::{Error, Result};
use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes temporaries of concurrent writes from the same process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Removes the temporary file on drop (error or panic) unless the write was committed.
struct TempFile {
    path: PathBuf,
    committed: bool,
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: the original error is the one worth reporting.
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Write a file atomically: create a temporary file in the same directory (name starting with
/// ".", unique per process and call), let `write` fill it through a `BufWriter`, flush +
/// `sync_all`, then rename over `path`. On any error (including a panic in `write`) the
/// temporary is removed and `path` is left untouched; errors are reported as
/// [`Error::Io`] on `path`.
///
/// The new file gets default permissions (an existing file's permissions are not copied), and
/// a symbolic link at `path` is replaced by a regular file.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<()> {
    let name = path.file_name().ok_or_else(|| {
        Error::io(
            path,
            io::Error::new(io::ErrorKind::InvalidInput, "the path does not name a file"),
        )
    })?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let (file, tmp) = create_temp(dir, name).map_err(|e| Error::io(path, e))?;
    let mut tmp = TempFile {
        path: tmp,
        committed: false,
    };
    let result = (|| {
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp.path, path)
    })();
    match result {
        Ok(()) => {
            tmp.committed = true;
            sync_dir(dir);
            Ok(())
        }
        Err(e) => Err(Error::io(path, e)),
    }
}

/// Create `dir/.<name>.<pid>.<n>.tmp` exclusively, retrying if a stale one is in the way.
fn create_temp(dir: &Path, name: &std::ffi::OsStr) -> io::Result<(File, PathBuf)> {
    let mut last_err = None;
    for _ in 0..16 {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut tmp_name = OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".{}.{n}.tmp", std::process::id()));
        let tmp = dir.join(tmp_name);
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((f, tmp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last_err = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last_err.expect("the loop ran at least once"))
}

/// Make the rename durable (POSIX needs the directory entry synced). Best effort: the data is
/// already complete and visible, so a failure here is not worth failing the write for.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Err(e) = File::open(dir).and_then(|d| d.sync_all()) {
        log::debug!("could not sync directory {}: {e}", dir.display());
    }
    #[cfg(not(unix))]
    let _ = dir;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh, empty directory under the system temp dir, unique to this test and process.
    fn test_dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("softreach-atomic-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_and_replaces() {
        let dir = test_dir("replace");
        let path = dir.join("out.txt");
        write_atomic(&path, |w| w.write_all(b"first")).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "first");
        write_atomic(&path, |w| writeln!(w, "second {}", 2)).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "second 2\n");
        assert_eq!(entries(&dir), vec!["out.txt"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_keeps_old_content_and_leaves_no_temporary() {
        let dir = test_dir("fail");
        let path = dir.join("out.txt");
        let fail = |w: &mut dyn Write| {
            w.write_all(b"partial")?;
            Err(io::Error::other("serializer failed"))
        };
        let e = write_atomic(&path, fail).unwrap_err();
        assert!(
            matches!(&e, Error::Io { path: p, .. } if p == &path),
            "{e:?}"
        );
        assert!(e.to_string().contains("serializer failed"), "{e}");
        assert!(!path.exists());
        assert!(entries(&dir).is_empty(), "{:?}", entries(&dir));

        fs::write(&path, "old").unwrap();
        write_atomic(&path, fail).unwrap_err();
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(entries(&dir), vec!["out.txt"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn panic_in_writer_leaves_no_temporary() {
        let dir = test_dir("panic");
        let path = dir.join("out.txt");
        let r = std::panic::catch_unwind(|| {
            let _ = write_atomic(&path, |w| {
                w.write_all(b"partial")?;
                panic!("writer panicked")
            });
        });
        assert!(r.is_err());
        assert!(entries(&dir).is_empty(), "{:?}", entries(&dir));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_directory_is_an_io_error_on_the_target() {
        let dir = test_dir("missing");
        let path = dir.join("no/such/dir/out.txt");
        let e = write_atomic(&path, |w| w.write_all(b"x")).unwrap_err();
        assert!(
            matches!(&e, Error::Io { path: p, .. } if p == &path),
            "{e:?}"
        );
        assert!(e.to_string().contains("no/such/dir/out.txt"), "{e}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
