//! The ledger: the append-only record of finished runs, one JSON line each, written the moment a
//! run finishes. It is what `--resume` continues and `merge` collects; a run killed mid-write
//! leaves at most a partial last line, which is ignored and cut off.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader, Seek, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

use super::experiment::FinishedRun;
use super::record::RunRecord;

/// One line of the ledger: a finished run's metrics and its block-mean curves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LedgerEntry {
    /// The metrics.
    pub record: RunRecord,
    /// One block-mean curve per curve metric.
    pub curves: Vec<Vec<f64>>,
}

impl LedgerEntry {
    /// The entry of a finished run.
    pub fn new(run: FinishedRun) -> Self {
        LedgerEntry {
            record: run.record,
            curves: run.curves,
        }
    }

    /// The entry as one ledger line, newline included.
    pub fn to_line(&self) -> String {
        let mut line = serde_json::to_string(self).expect("a ledger entry serialises");
        line.push('\n');
        line
    }
}

/// What a ledger holds: its complete entries, and the byte length up to the last complete line.
#[derive(Debug, Default)]
pub struct Ledger {
    /// Entries by run id.
    pub entries: BTreeMap<u64, LedgerEntry>,
    /// Bytes of complete lines.
    pub complete_len: u64,
}

/// Reads a ledger line by line; a missing file is an empty ledger.
pub fn read_ledger(path: &Path) -> Result<Ledger> {
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Ledger::default()),
        Err(e) => return Err(Error::io(format!("reading {}", path.display()), e)),
    };
    let mut reader = BufReader::new(file);
    let mut ledger = Ledger::default();
    let mut line = String::new();
    let mut number = 0usize;
    loop {
        line.clear();
        let n = reader
            .read_line(&mut line)
            .map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
        if n == 0 || !line.ends_with('\n') {
            // End of file, or a partial last line from a run killed mid-write.
            break;
        }
        number += 1;
        ledger.complete_len += n as u64;
        if line.trim().is_empty() {
            continue;
        }
        let entry: LedgerEntry = serde_json::from_str(&line).map_err(|e| {
            Error::Failed(format!(
                "{}:{number}:{}: corrupt ledger line: {e}",
                path.display(),
                e.column()
            ))
        })?;
        let id = entry.record.run_id;
        if let Some(previous) = ledger.entries.get(&id)
            && previous != &entry
        {
            return Err(Error::Failed(format!(
                "{}:{number}: run {id} appears twice with different results",
                path.display()
            )));
        }
        ledger.entries.insert(id, entry);
    }
    Ok(ledger)
}

/// Appends ledger lines, one `write` call per run, so a finished run is on disk at once.
#[derive(Debug)]
pub struct LedgerWriter {
    file: File,
    path: PathBuf,
}

impl LedgerWriter {
    /// Opens `path` for appending after cutting it to `complete_len` bytes (dropping a partial
    /// last line). The file is opened in append mode and never through a symlink.
    pub fn open(path: &Path, complete_len: u64) -> Result<Self> {
        let context = |what: &str| format!("{what} {}", path.display());
        let mut file =
            crate::files::open_append(path).map_err(|e| Error::io(context("opening"), e))?;
        let len = file
            .seek(std::io::SeekFrom::End(0))
            .map_err(|e| Error::io(context("reading the length of"), e))?;
        if len != complete_len {
            file.set_len(complete_len)
                .map_err(|e| Error::io(context("truncating"), e))?;
        }
        Ok(LedgerWriter {
            file,
            path: path.to_path_buf(),
        })
    }

    /// The ledger's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one serialised line (see [`LedgerEntry::to_line`]) in a single `write`.
    pub fn append(&mut self, line: &str) -> std::io::Result<()> {
        let written = self.file.write(line.as_bytes())?;
        if written == line.len() {
            Ok(())
        } else {
            // A short write (disk full): never leave a partial record behind a complete one.
            Err(std::io::Error::new(
                std::io::ErrorKind::WriteZero,
                format!("wrote {written} of {} bytes", line.len()),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(run_id: u64) -> LedgerEntry {
        LedgerEntry {
            record: RunRecord {
                run_id,
                cell_id: 0,
                replicate: run_id as u32,
                seed: 7,
                episodes: 10,
                e_conv: Some(4),
                e_find: None,
                total_steps: 99,
                cartpole: None,
            },
            curves: vec![vec![1.5, 0.1 + 0.2]],
        }
    }

    #[test]
    fn a_partial_last_line_is_ignored_and_cut_before_appending() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ledger.jsonl");
        let whole = entry(0).to_line();
        let partial = &entry(1).to_line()[..20];
        std::fs::write(&path, format!("{whole}{partial}")).unwrap();
        let ledger = read_ledger(&path).unwrap();
        assert_eq!(ledger.entries.len(), 1);
        assert_eq!(ledger.complete_len, whole.len() as u64);
        let mut writer = LedgerWriter::open(&path, ledger.complete_len).unwrap();
        writer.append(&entry(2).to_line()).unwrap();
        drop(writer);
        let again = read_ledger(&path).unwrap();
        assert_eq!(
            again.entries.keys().copied().collect::<Vec<_>>(),
            vec![0, 2]
        );
        // Floats survive the round trip exactly.
        assert_eq!(again.entries[&0], entry(0));
    }

    #[test]
    fn a_corrupt_complete_line_is_an_error_with_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ledger.jsonl");
        std::fs::write(&path, format!("{}not json\n", entry(0).to_line())).unwrap();
        let err = read_ledger(&path).unwrap_err().to_string();
        assert!(err.contains("ledger.jsonl:2:"), "{err}");
    }
}
