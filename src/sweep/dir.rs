//! A sweep directory: where a sweep's files live, whether a directory holds one, and the spec it
//! was run with.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::spec::{Section, Spec, canonical};

use super::experiment::Experiment;

/// The file names a sweep owns inside its output directory.
pub const SWEEP_FILES: [&str; 12] = [
    "spec.toml",
    "ledger.jsonl",
    "runs.csv",
    "curves.csv",
    "curves_runs.csv",
    "manifest.json",
    "summary.csv",
    "comparisons.csv",
    "report.md",
    "report.json",
    "figures",
    "shards",
];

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

    /// Whether the directory holds a sweep's files.
    pub fn holds_sweep(&self) -> bool {
        ["spec.toml", "ledger.jsonl", "runs.csv"]
            .iter()
            .any(|f| self.file(f).exists())
    }

    /// The spec recorded in the directory, if there is one.
    pub fn recorded_spec(&self) -> Result<Option<Spec>> {
        let path = self.spec_path();
        if !path.exists() {
            return Ok(None);
        }
        Ok(Some(Spec::from_file(&path, &Section::ALL, &[])?))
    }

    /// The experiment recorded in the directory.
    pub fn recorded_experiment(&self) -> Result<Experiment> {
        let spec = self.recorded_spec()?.ok_or_else(|| {
            Error::Input(format!(
                "{}: no spec.toml; is this a sweep directory?",
                self.root.display()
            ))
        })?;
        Ok(Experiment::new(spec)?)
    }

    /// Checks that the recorded spec (if any) runs the same experiment as `spec`; returns
    /// whether one is recorded.
    pub fn check_recorded(&self, spec: &Spec) -> Result<bool> {
        let Some(old) = self.recorded_spec()? else {
            return Ok(false);
        };
        if canonical::encode(&old) != canonical::encode(spec) {
            return Err(Error::Input(format!(
                "{}: the spec differs from the one this directory was run with ({}); use another --out, or --force to discard the old results",
                self.root.display(),
                self.spec_path().display()
            )));
        }
        Ok(true)
    }

    /// Removes the sweep's files (`--force`).
    pub fn remove_sweep_files(&self) -> Result<()> {
        for f in SWEEP_FILES {
            let p = self.file(f);
            let removed = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            if let Err(e) = removed
                && e.kind() != std::io::ErrorKind::NotFound
            {
                return Err(Error::io(format!("removing {}", p.display()), e));
            }
        }
        Ok(())
    }
}
