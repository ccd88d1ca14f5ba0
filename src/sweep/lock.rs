//! One writer at a time: an advisory OS lock (`flock`) on a lock file per sweep directory and
//! per shard. The kernel releases it when the process dies, even by `kill -9`, so a lock is never
//! stale.
//!
//! An unsharded run, `merge` and `report` hold the directory's lock exclusively; a shard holds
//! it shared (shards run side by side) and its own shard lock exclusively. Whoever holds a lock
//! exclusively writes who it is into the lock file, so a refused process can say who is writing.
//!
//! On a shared filesystem the lock needs `flock` support across clients: NFSv4 (Linux maps
//! `flock` onto NFSv4 byte-range locks) and Lustre mounted with `-o flock` provide it; Lustre
//! with `localflock` or NFSv3 without a lock manager only lock within one node.

use std::fs::{File, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use crate::error::{Error, Result};
use crate::files::open_rw;

use crate::format::utc_timestamp;

/// The host name, for lock files and manifests.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown-host".into())
}

/// Who holds a lock: `pid P on HOST since T`.
pub fn holder_text() -> String {
    format!(
        "pid {} on {} since {}",
        std::process::id(),
        host_name(),
        utc_timestamp(SystemTime::now())
    )
}

/// A held lock; released when dropped (or when the process dies).
#[derive(Debug)]
pub struct Lock {
    file: File,
    path: PathBuf,
}

/// How a lock is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// One holder (and no shared holders).
    Exclusive,
    /// Any number of shared holders (and no exclusive one).
    Shared,
}

impl Lock {
    /// Takes the lock at `path` without waiting; `Ok(None)` when someone else holds it.
    pub fn try_take(path: &Path, mode: Mode) -> Result<Option<Lock>> {
        let file =
            open_rw(path).map_err(|e| Error::io(format!("opening {}", path.display()), e))?;
        let taken = match mode {
            Mode::Exclusive => file.try_lock(),
            Mode::Shared => file.try_lock_shared(),
        };
        match taken {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => return Ok(None),
            Err(TryLockError::Error(e)) => {
                return Err(Error::io(format!("locking {}", path.display()), e));
            }
        }
        let mut lock = Lock {
            file,
            path: path.to_path_buf(),
        };
        if mode == Mode::Exclusive {
            lock.write_holder()?;
        }
        Ok(Some(lock))
    }

    /// Takes the lock, waiting up to `wait` for the holder to finish (a requeued SLURM task may
    /// start while its stale copy is still stopping). `Ok(None)` when it is still held then.
    pub fn take(path: &Path, mode: Mode, wait: Duration) -> Result<Option<Lock>> {
        let start = Instant::now();
        loop {
            if let Some(lock) = Lock::try_take(path, mode)? {
                return Ok(Some(lock));
            }
            if start.elapsed() >= wait {
                return Ok(None);
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn write_holder(&mut self) -> Result<()> {
        let text = format!("{}\n", holder_text());
        let io = |e| Error::io(format!("writing {}", self.path.display()), e);
        self.file.set_len(0).map_err(io)?;
        self.file.rewind().map_err(io)?;
        self.file.write_all(text.as_bytes()).map_err(io)
    }

    /// Whether someone holds the lock at `path` right now (it is taken and released at once).
    pub fn is_held(path: &Path) -> bool {
        if !path.exists() {
            return false;
        }
        matches!(Lock::try_take_quietly(path), Ok(false))
    }

    fn try_take_quietly(path: &Path) -> std::io::Result<bool> {
        let file = File::open(path)?;
        match file.try_lock_shared() {
            Ok(()) => Ok(true),
            Err(TryLockError::WouldBlock) => Ok(false),
            Err(TryLockError::Error(e)) => Err(e),
        }
    }

    /// Who last held the lock at `path` exclusively, as written in it (empty when unknown).
    pub fn holder(path: &Path) -> String {
        let mut text = String::new();
        let _ = File::open(path).and_then(|mut f| f.read_to_string(&mut text));
        text.trim().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exclusive_lock_excludes_and_is_released_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(".srl.lock");
        let first = Lock::try_take(&path, Mode::Exclusive).unwrap().unwrap();
        assert!(Lock::try_take(&path, Mode::Exclusive).unwrap().is_none());
        assert!(Lock::try_take(&path, Mode::Shared).unwrap().is_none());
        assert!(Lock::is_held(&path));
        assert!(Lock::holder(&path).starts_with(&format!("pid {}", std::process::id())));
        drop(first);
        assert!(!Lock::is_held(&path));
        assert!(Lock::try_take(&path, Mode::Exclusive).unwrap().is_some());
    }

    #[test]
    fn shared_locks_coexist_but_exclude_an_exclusive_one() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(".srl.lock");
        let a = Lock::try_take(&path, Mode::Shared).unwrap().unwrap();
        let b = Lock::try_take(&path, Mode::Shared).unwrap().unwrap();
        assert!(Lock::try_take(&path, Mode::Exclusive).unwrap().is_none());
        drop((a, b));
        assert!(Lock::try_take(&path, Mode::Exclusive).unwrap().is_some());
    }
}
