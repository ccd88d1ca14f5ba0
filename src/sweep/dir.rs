//! A sweep directory is a small database: one writer at a time (its [`lock`](super::lock)), an
//! inventory of every file srl wrote in it, and nothing outside those files ever touched.

use std::collections::BTreeSet;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::error::{Error, Result};
use crate::files::open_append;
use crate::spec::{Section, Spec, canonical};

use super::experiment::Experiment;
use super::lock::{Lock, Mode};
use super::shard::Shard;
use crate::world::Worlds;

/// The names srl writes at the top of a sweep directory.
pub const SWEEP_FILES: [&str; 13] = [
    "spec.toml",
    "ledger.jsonl",
    "runs.csv",
    "curves.csv",
    "impulse.csv",
    "curves_runs.csv",
    "manifest.json",
    "summary.csv",
    "summary_long.csv",
    "comparisons.csv",
    "report.md",
    "report.json",
    "report.html",
];

/// The lock file of a directory.
pub const LOCK_FILE: &str = ".srl.lock";
/// The inventory: every file srl wrote in the directory, one relative path per line.
pub const INVENTORY_FILE: &str = ".srl-files";

/// The output directory of one sweep.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepDir {
    root: PathBuf,
}

impl SweepDir {
    /// The directory at `root`.
    pub fn new(root: impl Into<PathBuf>) -> Self {
        SweepDir { root: root.into() }
    }

    /// `--out`, else `reports/<name>`.
    pub fn for_spec(spec: &Spec, out: Option<&Path>) -> Self {
        SweepDir::new(out.map_or_else(|| Path::new("reports").join(&spec.name), Path::to_path_buf))
    }

    /// The directory itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// A file in the directory.
    pub fn file(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }

    /// The spec as run.
    pub fn spec_path(&self) -> PathBuf {
        self.file("spec.toml")
    }

    /// The ledger of an unsharded sweep.
    pub fn ledger_path(&self) -> PathBuf {
        self.file("ledger.jsonl")
    }

    /// Where shards keep their files.
    pub fn shards_dir(&self) -> PathBuf {
        self.file("shards")
    }

    /// The shards whose ledgers are in `shards/`, from their file names.
    pub fn shard_ledgers(&self) -> Vec<Shard> {
        let mut found = BTreeSet::new();
        if let Ok(listing) = std::fs::read_dir(self.shards_dir()) {
            for entry in listing.flatten() {
                let name = entry.file_name().to_string_lossy().to_string();
                if let Some(shard) = name.strip_suffix(".jsonl").and_then(Shard::from_stem) {
                    found.insert((shard.n, shard.k));
                }
            }
        }
        found.into_iter().map(|(n, k)| Shard { k, n }).collect()
    }

    /// Whether the directory holds a sweep: srl's inventory, a ledger (its own or a shard's) or
    /// a manifest — not merely a spec.toml.
    pub fn holds_sweep(&self) -> bool {
        self.file(INVENTORY_FILE).exists()
            || self.ledger_path().exists()
            || self.file("manifest.json").exists()
            || !self.shard_ledgers().is_empty()
    }

    /// Files at the names srl writes that srl did not write (its top-level files and the SVG
    /// figures): a run refuses to start over them. Other files (a PNG beside the figures, a
    /// README) are never touched and do not matter.
    pub fn foreign_files(&self) -> Vec<PathBuf> {
        let owned = self.inventory();
        // A spec.toml srl did not write is checked against the spec instead: the same experiment
        // is adopted as it is, another one refused.
        let mut out: Vec<PathBuf> = SWEEP_FILES
            .iter()
            .filter(|f| **f != "spec.toml")
            .filter(|f| !owned.contains(**f) && self.file(f).symlink_metadata().is_ok())
            .map(|f| self.file(f))
            .collect();
        if let Ok(listing) = std::fs::read_dir(self.file("figures")) {
            for entry in listing.flatten() {
                let rel = format!("figures/{}", entry.file_name().to_string_lossy());
                if rel.ends_with(".svg") && !owned.contains(&rel) {
                    out.push(self.file(&rel));
                }
            }
        }
        out
    }

    /// Records that srl wrote `relative` (appended in one `write`, so concurrent shards are safe).
    pub fn own(&self, relative: &str) -> Result<()> {
        if self.inventory().contains(relative) {
            return Ok(());
        }
        let path = self.file(INVENTORY_FILE);
        let mut file =
            open_append(&path).map_err(|e| Error::io(format!("opening {}", path.display()), e))?;
        file.write_all(format!("{relative}\n").as_bytes())
            .map_err(|e| Error::io(format!("writing {}", path.display()), e))
    }

    /// The files srl recorded as written.
    pub fn inventory(&self) -> BTreeSet<String> {
        let Ok(file) = std::fs::File::open(self.file(INVENTORY_FILE)) else {
            return BTreeSet::new();
        };
        std::io::BufReader::new(file)
            .lines()
            .map_while(std::io::Result::ok)
            .filter(|l| !l.is_empty() && !l.contains("..") && !l.starts_with('/'))
            .collect()
    }

    /// Removes what srl wrote (`--force`): the inventory's files and the shards' files, then
    /// `figures/` and `shards/` if they are left empty. Nothing else is touched.
    pub fn remove_sweep_files(&self) -> Result<()> {
        let mut paths: Vec<PathBuf> = self.inventory().iter().map(|r| self.file(r)).collect();
        if let Ok(listing) = std::fs::read_dir(self.shards_dir()) {
            for entry in listing.flatten() {
                let name = entry.file_name().to_string_lossy().to_string();
                if Shard::owns_file_name(&name) && !name.ends_with(".lock") {
                    paths.push(entry.path());
                }
            }
        }
        for p in paths {
            // Only regular files (a symlink is removed, never followed).
            let Ok(meta) = p.symlink_metadata() else {
                continue;
            };
            if meta.is_dir() {
                continue;
            }
            std::fs::remove_file(&p)
                .map_err(|e| Error::io(format!("removing {}", p.display()), e))?;
        }
        for sub in ["figures", "shards"] {
            let _ = std::fs::remove_dir(self.file(sub));
        }
        let inventory = self.file(INVENTORY_FILE);
        match std::fs::remove_file(&inventory) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(Error::io(format!("removing {}", inventory.display()), e))
            }
            _ => Ok(()),
        }
    }

    /// Takes the directory's lock exclusively (an unsharded run, merge, report), waiting up to
    /// `wait`; refuses (exit 2) when another process writes the directory.
    pub fn lock_exclusive(&self, wait: Duration) -> Result<Lock> {
        self.create()?;
        Lock::take(&self.file(LOCK_FILE), Mode::Exclusive, wait)?.ok_or_else(|| self.busy())
    }

    /// Takes the directory's lock shared (a shard), waiting up to `wait`.
    pub fn lock_shared(&self, wait: Duration) -> Result<Lock> {
        self.create()?;
        Lock::take(&self.file(LOCK_FILE), Mode::Shared, wait)?.ok_or_else(|| self.busy())
    }

    /// Who is writing the directory, as an error.
    fn busy(&self) -> Error {
        let running: Vec<String> = self
            .shard_ledgers()
            .into_iter()
            .filter(|s| Lock::is_held(&self.shards_dir().join(s.file_name("lock"))))
            .map(|s| {
                let lock = self.shards_dir().join(s.file_name("lock"));
                format!("shard {}/{} ({})", s.k, s.n, Lock::holder(&lock))
            })
            .collect();
        let who = if running.is_empty() {
            let holder = Lock::holder(&self.file(LOCK_FILE));
            if holder.is_empty() {
                "another process".to_string()
            } else {
                holder
            }
        } else {
            running.join(", ")
        };
        Error::Input(format!(
            "{} is being written by {who}; wait for it to finish (or stop it), or choose another --out",
            self.root.display()
        ))
    }

    /// Creates the directory (and its parents).
    pub fn create(&self) -> Result<()> {
        std::fs::create_dir_all(&self.root)
            .map_err(|e| Error::io(format!("creating {}", self.root.display()), e))
    }

    /// The spec recorded in the directory, if there is one.
    pub fn recorded_spec(&self, worlds: &Worlds) -> Result<Option<Spec>> {
        let path = self.spec_path();
        if !path.exists() {
            return Ok(None);
        }
        let spec_worlds = worlds.spec_worlds();
        Ok(Some(Spec::from_file_with(
            &path,
            &Section::ALL,
            &[],
            &spec_worlds,
        )?))
    }

    /// The experiment recorded in the directory, of a task of one of `worlds`.
    pub fn recorded_experiment(&self, worlds: &Worlds) -> Result<Experiment> {
        let spec = self.recorded_spec(worlds)?.ok_or_else(|| {
            Error::Input(format!(
                "{}: no spec.toml; is this a sweep directory?",
                self.root.display()
            ))
        })?;
        Ok(Experiment::new_in(spec, worlds)?)
    }

    /// Checks that the recorded spec (if any) runs the same experiment as `spec`; returns
    /// whether one is recorded.
    pub fn check_recorded(&self, spec: &Spec, worlds: &Worlds) -> Result<bool> {
        let Some(old) = self.recorded_spec(worlds)? else {
            return Ok(false);
        };
        if canonical::encode(&old) != canonical::encode(spec) {
            return Err(Error::Input(format!(
                "{}: the spec differs from the one this directory was run with ({}, spec hash {} here, {} given); use another --out, or --force to discard the old results",
                self.root.display(),
                self.spec_path().display(),
                canonical::hash(&old),
                canonical::hash(spec),
            )));
        }
        Ok(true)
    }
}
