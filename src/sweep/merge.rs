//! Finishing shards and merging them: a shard is idempotent — run again (a requeued or
//! resubmitted array task) it continues from its ledger, or does nothing when complete — and
//! [`merge`] streams every shard's ledger into the files an unsharded run writes.

use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime};

use serde_json::Value;

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::spec::canonical;

use super::dir::SweepDir;
use super::experiment::Experiment;
use super::finalize::{Collection, Timing, finalize, manifest, merged_manifest, pretty};
use super::ledger::{Expectation, scan};
use super::lock::Lock;
use super::outputs::runs_csv;
use super::shard::Shard;

/// The files of one shard in a sweep directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardFiles<'d> {
    dir: &'d SweepDir,
    shard: Shard,
}

impl<'d> ShardFiles<'d> {
    /// The files of `shard` in `dir`.
    pub fn new(dir: &'d SweepDir, shard: Shard) -> Self {
        ShardFiles { dir, shard }
    }

    fn path(&self, ext: &str) -> PathBuf {
        self.dir.shards_dir().join(self.shard.file_name(ext))
    }

    /// The shard's append-only ledger.
    pub fn ledger_path(&self) -> PathBuf {
        self.path("jsonl")
    }

    /// The shard's rows of runs.csv, written when it completes.
    pub fn csv_path(&self) -> PathBuf {
        self.path("csv")
    }

    /// The shard's manifest, written when it completes.
    pub fn manifest_path(&self) -> PathBuf {
        self.path("json")
    }

    /// The shard's lock file.
    pub fn lock_path(&self) -> PathBuf {
        self.path("lock")
    }

    /// Removes this shard's files (`--force`).
    pub fn remove_files(&self) -> Result<()> {
        for p in [self.ledger_path(), self.csv_path(), self.manifest_path()] {
            if let Err(e) = std::fs::remove_file(&p)
                && e.kind() != std::io::ErrorKind::NotFound
            {
                return Err(Error::io(format!("removing {}", p.display()), e));
            }
        }
        Ok(())
    }

    /// The shard's manifest, when the shard is complete for this experiment and its number of
    /// replicates.
    pub fn completed(&self, experiment: &Experiment) -> Option<Value> {
        let text = std::fs::read_to_string(self.manifest_path()).ok()?;
        let value: Value = serde_json::from_str(&text).ok()?;
        let spec = experiment.spec();
        (value["spec_hash"].as_str() == Some(canonical::hash(spec).as_str())
            && value["replicates"].as_u64() == Some(u64::from(spec.replicates))
            && self.csv_path().exists())
        .then_some(value)
    }

    /// Writes the completed shard's CSV and manifest (the manifest last: it marks completion)
    /// from `collection`, every run of its ledger.
    pub fn finish(
        &self,
        experiment: &Experiment,
        collection: &Collection,
        timing: &Timing,
    ) -> Result<()> {
        write_atomic(
            &self.csv_path(),
            &runs_csv(experiment, collection.records())?,
        )?;
        let m = manifest(
            experiment,
            &experiment.base_plan(),
            timing,
            collection.runs(),
            collection.env_steps(),
            Some((self.shard.k, self.shard.n)),
        );
        write_atomic(&self.manifest_path(), pretty(&m).as_bytes())
    }
}

/// Where one shard stands.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardStatus {
    /// The shard.
    pub shard: Shard,
    /// Runs in its ledger.
    pub done: u64,
    /// Runs it owns.
    pub total: u64,
    /// Whether it completed (its manifest is written, for this spec).
    pub complete: bool,
    /// Whether a process is writing it now (its lock is held).
    pub running: bool,
    /// When its ledger was last written.
    pub last_write: Option<SystemTime>,
}

/// Where every shard of a sharded sweep stands.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepStatus {
    /// Number of shards.
    pub n: u64,
    /// One entry per shard, 0..n.
    pub shards: Vec<ShardStatus>,
}

impl SweepStatus {
    /// Shards neither complete nor running: the ones to resubmit.
    pub fn to_resubmit(&self) -> Vec<u64> {
        self.shards
            .iter()
            .filter(|s| !s.complete && !s.running)
            .map(|s| s.shard.k)
            .collect()
    }

    /// Whether every shard is complete.
    pub fn complete(&self) -> bool {
        self.shards.iter().all(|s| s.complete)
    }

    /// `2,5`: a list of shards in SLURM's `--array` syntax.
    pub fn array_list(shards: &[u64]) -> String {
        shards
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// The number of shards of `dir`'s sweep: from its shard files, else `n`.
fn split_of(dir: &SweepDir, n: Option<u64>) -> Result<u64> {
    let mut splits: Vec<u64> = dir.shard_ledgers().iter().map(|s| s.n).collect();
    splits.extend(n);
    splits.sort_unstable();
    splits.dedup();
    match splits.as_slice() {
        [n] => Ok(*n),
        [] => Err(Error::Input(format!(
            "{}: no shards found (shards/shard-K-of-N.jsonl); give the number of shards",
            dir.root().display()
        ))),
        many => Err(Error::Input(format!(
            "{}: shards of different splits are mixed (N = {}); a sweep has one split",
            dir.shards_dir().display(),
            SweepStatus::array_list(many)
        ))),
    }
}

/// Where every shard of `dir` stands (`n`: the number of shards, when no shard has a file yet).
pub fn status(dir: &SweepDir, experiment: &Experiment, n: Option<u64>) -> Result<SweepStatus> {
    let n = split_of(dir, n)?;
    let total = experiment.n_runs();
    let mut shards = Vec::new();
    for k in 0..n {
        let shard = Shard { k, n };
        let files = ShardFiles::new(dir, shard);
        let expect = Expectation::new(experiment, Some(shard));
        let done = scan(&files.ledger_path(), &expect, |_| Ok(()))?.records;
        let last_write = std::fs::metadata(files.ledger_path())
            .and_then(|m| m.modified())
            .ok();
        shards.push(ShardStatus {
            shard,
            done,
            total: shard.size(total),
            complete: files.completed(experiment).is_some(),
            running: Lock::is_held(&files.lock_path()),
            last_write,
        });
    }
    Ok(SweepStatus { n, shards })
}

/// What [`merge`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Merged {
    /// Shards merged.
    pub shards: u64,
    /// Runs written.
    pub runs: u64,
}

/// Why a merge cannot run yet: the sweep's status.
#[derive(Debug, Clone, PartialEq)]
pub struct Unfinished(pub SweepStatus);

/// Waits up to `wait` while some shard of `dir` is unfinished but running; returns the status.
pub fn wait_for_shards(
    dir: &SweepDir,
    experiment: &Experiment,
    wait: Duration,
) -> Result<SweepStatus> {
    let start = Instant::now();
    loop {
        let status = status(dir, experiment, None)?;
        let waiting = status.shards.iter().any(|s| !s.complete && s.running);
        if status.complete() || !waiting || start.elapsed() >= wait {
            return Ok(status);
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// Checks the shards of `dir` and writes its runs.csv, curves.csv and manifest.json, streaming
/// every shard's ledger; a shard that is not complete makes it refuse with the sweep's status.
/// The caller holds the directory's lock.
pub fn merge(
    dir: &SweepDir,
    experiment: &Experiment,
) -> Result<std::result::Result<Merged, Unfinished>> {
    let status = status(dir, experiment, None)?;
    if !status.complete() {
        return Ok(Err(Unfinished(status)));
    }
    let mut collection = Collection::new(experiment, false);
    let mut manifests = Vec::new();
    for s in &status.shards {
        let files = ShardFiles::new(dir, s.shard);
        let expect = Expectation::new(experiment, Some(s.shard));
        scan(&files.ledger_path(), &expect, |e| {
            collection.add(e);
            Ok(())
        })?;
        manifests.push(files.completed(experiment).expect("checked complete"));
    }
    let manifest = merged_manifest(experiment, &collection, &manifests);
    finalize(
        dir,
        experiment,
        &experiment.base_plan(),
        collection,
        &manifest,
    )?;
    Ok(Ok(Merged {
        shards: status.n,
        runs: experiment.n_runs(),
    }))
}
