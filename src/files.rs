//! How the program writes files, so that a crash, a second process or a planted symlink never
//! leaves a half-written file or writes outside its own.
//!
//! * Whole files go to a temporary file created exclusively (`O_EXCL`, a random name, never the
//!   PID: tasks in containers share PIDs) in the target's own directory, are flushed to disk and
//!   then renamed over the target. A rename replaces a symlink at the target; it never follows
//!   it.
//! * Append-only files are opened with `O_APPEND | O_NOFOLLOW`, and each record goes out in one
//!   `write`.

use std::fs::File;
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

fn temp_in(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map_or_else(|| "srl".into(), |n| n.to_string_lossy().into_owned());
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // The mode of an ordinary new file (the umask applies), not tempfile's private 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    builder.tempfile_in(dir)
}

/// Writes `bytes` to `path` through an exclusive temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let result = (|| {
        let mut tmp = temp_in(path)?;
        tmp.write_all(bytes)?;
        tmp.as_file().sync_all()?;
        tmp.persist(path).map_err(|e| e.error)?;
        Ok(())
    })();
    result.map_err(|e| Error::io(format!("writing {}", path.display()), e))
}

/// Writes `bytes` to `path` only if nothing is there yet (a hard link of a complete temporary
/// file, so a concurrent writer never sees a partial file). Returns whether it wrote.
pub fn write_new(path: &Path, bytes: &[u8]) -> Result<bool> {
    let result = (|| {
        let mut tmp = temp_in(path)?;
        tmp.write_all(bytes)?;
        tmp.as_file().sync_all()?;
        match tmp.persist_noclobber(path) {
            Ok(_) => Ok(true),
            Err(e) if e.error.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(e.error),
        }
    })();
    result.map_err(|e| Error::io(format!("writing {}", path.display()), e))
}

/// Opens `path` for appending, creating it if needed, refusing to follow a symlink.
pub fn open_append(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.append(true).create(true).read(true);
    no_follow(&mut options);
    options.open(path)
}

/// Opens `path` for reading and writing without truncating, creating it if needed, refusing to
/// follow a symlink (lock files).
pub fn open_rw(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    no_follow(&mut options);
    options.open(path)
}

#[cfg(unix)]
fn no_follow(options: &mut std::fs::OpenOptions) {
    use std::os::unix::fs::OpenOptionsExt;
    options.custom_flags(libc::O_NOFOLLOW);
}

#[cfg(not(unix))]
fn no_follow(_: &mut std::fs::OpenOptions) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_writes_replace_a_symlink_instead_of_following_it() {
        let dir = tempfile::tempdir().unwrap();
        let outside = dir.path().join("outside.txt");
        std::fs::write(&outside, "precious").unwrap();
        let inside = dir.path().join("report.md");
        std::os::unix::fs::symlink(&outside, &inside).unwrap();
        write_atomic(&inside, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "precious");
        assert_eq!(std::fs::read_to_string(&inside).unwrap(), "new");
        assert!(!inside.symlink_metadata().unwrap().file_type().is_symlink());
    }

    #[test]
    fn appends_refuse_a_symlink() {
        let dir = tempfile::tempdir().unwrap();
        let outside = dir.path().join("outside.txt");
        std::fs::write(&outside, "precious").unwrap();
        let ledger = dir.path().join("ledger.jsonl");
        std::os::unix::fs::symlink(&outside, &ledger).unwrap();
        assert!(open_append(&ledger).is_err());
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "precious");
    }

    #[test]
    fn write_new_never_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("spec.toml");
        assert!(write_new(&p, b"first").unwrap());
        assert!(!write_new(&p, b"second").unwrap());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "first");
        let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(leftovers, 1, "no temporary file is left behind");
    }
}
