//! Shards: `--shard K/N` runs the runs whose id ≡ K (mod N) — a deterministic, balanced subset —
//! into `shards/` of a shared output directory; [`merge`] checks the set and writes the same
//! `runs.csv` an unsharded run writes.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::spec::canonical;

use super::dir::SweepDir;
use super::experiment::Experiment;
use super::finalize::{Timing, finalize, manifest_json};
use super::ledger::{LedgerEntry, read_ledger};
use super::outputs::runs_csv;

/// One shard of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index, 0 ≤ k < n.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
}

impl Shard {
    /// Parses `K/N`.
    pub fn parse(text: &str) -> Result<Shard> {
        let bad = |why: &str| {
            Error::Input(format!(
                "--shard {text:?}: {why} (expected K/N with 0 <= K < N, e.g. 0/4)"
            ))
        };
        let (k, n) = text.split_once('/').ok_or_else(|| bad("no '/'"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a non-negative integer"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a positive integer"))?;
        if n == 0 {
            return Err(bad("N must be at least 1"));
        }
        if k >= n {
            return Err(bad("K must be less than N"));
        }
        Ok(Shard { k, n })
    }

    /// Whether run `run_id` belongs to this shard.
    pub fn owns(&self, run_id: u64) -> bool {
        run_id % self.n == self.k
    }

    fn stem(&self) -> String {
        format!("shard-{}-of-{}", self.k, self.n)
    }

    /// The shard's append-only ledger.
    pub fn ledger_path(&self, dir: &SweepDir) -> PathBuf {
        dir.shards_dir().join(format!("{}.jsonl", self.stem()))
    }

    /// The shard's rows of runs.csv, written when it completes.
    pub fn csv_path(&self, dir: &SweepDir) -> PathBuf {
        dir.shards_dir().join(format!("{}.csv", self.stem()))
    }

    /// The shard's manifest, written when it completes.
    pub fn manifest_path(&self, dir: &SweepDir) -> PathBuf {
        dir.shards_dir().join(format!("{}.json", self.stem()))
    }

    /// Removes this shard's files (`--force`).
    pub fn remove_files(&self, dir: &SweepDir) -> Result<()> {
        for p in [
            self.ledger_path(dir),
            self.csv_path(dir),
            self.manifest_path(dir),
        ] {
            if let Err(e) = std::fs::remove_file(&p)
                && e.kind() != std::io::ErrorKind::NotFound
            {
                return Err(Error::io(format!("removing {}", p.display()), e));
            }
        }
        Ok(())
    }

    /// Writes the completed shard's CSV and manifest.
    pub fn finish(&self, dir: &SweepDir, experiment: &Experiment, timing: &Timing) -> Result<()> {
        let entries = read_ledger(&self.ledger_path(dir))?.entries;
        let mine: Vec<&LedgerEntry> = entries.values().collect();
        write_atomic(&self.csv_path(dir), &runs_csv(experiment, &mine)?)?;
        let steps = mine.iter().map(|e| e.record.total_steps).sum();
        let manifest = manifest_json(
            experiment,
            timing,
            mine.len() as u64,
            steps,
            Some((self.k, self.n)),
        );
        write_atomic(&self.manifest_path(dir), manifest.as_bytes())
    }
}

/// What [`merge`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Merged {
    /// Shards merged.
    pub shards: u64,
    /// Runs written.
    pub runs: u64,
}

/// Checks the completed shards of `dir` and writes its runs.csv, curves.csv and manifest.json.
pub fn merge(dir: &SweepDir) -> Result<Merged> {
    let experiment = dir.recorded_experiment()?;
    let hash = canonical::hash(experiment.spec());
    let shards_dir = dir.shards_dir();
    let listing = std::fs::read_dir(&shards_dir)
        .map_err(|e| Error::Input(format!("{}: cannot list shards: {e}", shards_dir.display())))?;
    let mut found: BTreeMap<u64, Vec<Shard>> = BTreeMap::new();
    for entry in listing {
        let entry = entry.map_err(|e| Error::io(format!("listing {}", shards_dir.display()), e))?;
        let name = entry.file_name().to_string_lossy().to_string();
        let Some(stem) = name
            .strip_prefix("shard-")
            .and_then(|s| s.strip_suffix(".json"))
        else {
            continue;
        };
        let Some((k, n)) = stem.split_once("-of-") else {
            continue;
        };
        let (Ok(k), Ok(n)) = (k.parse::<u64>(), n.parse::<u64>()) else {
            continue;
        };
        let manifest: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(entry.path())
                .map_err(|e| Error::io(format!("reading {}", entry.path().display()), e))?,
        )
        .map_err(|e| {
            Error::Input(format!(
                "{}: not a shard manifest: {e}",
                entry.path().display()
            ))
        })?;
        if manifest["spec_hash"].as_str() != Some(hash.as_str()) {
            return Err(Error::Input(format!(
                "{}: this shard was run from a different spec (hash {} vs {hash} in spec.toml)",
                entry.path().display(),
                manifest["spec_hash"]
            )));
        }
        found.entry(n).or_default().push(Shard { k, n });
    }
    if found.is_empty() {
        return Err(Error::Input(format!(
            "{}: no completed shards (shard-K-of-N.json) found",
            shards_dir.display()
        )));
    }
    if found.len() > 1 {
        let splits: Vec<String> = found.keys().map(|n| format!("{n}")).collect();
        return Err(Error::Input(format!(
            "{}: shards of different splits are mixed (N = {}); merge needs one split",
            shards_dir.display(),
            splits.join(", ")
        )));
    }
    let (&n, shards) = found.iter().next().expect("one split");
    let missing: Vec<String> = (0..n)
        .filter(|k| !shards.iter().any(|s| s.k == *k))
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(Error::Input(format!(
            "{}: shards {} of {n} are missing or unfinished; run them with --shard K/{n}",
            shards_dir.display(),
            missing.join(", ")
        )));
    }
    let mut all: BTreeMap<u64, LedgerEntry> = BTreeMap::new();
    for shard in shards {
        let ledger = read_ledger(&shard.ledger_path(dir))?;
        for (id, entry) in ledger.entries {
            if !shard.owns(id) || id >= experiment.n_runs() {
                return Err(Error::Input(format!(
                    "{}: run {id} does not belong to shard {}/{n}",
                    shard.ledger_path(dir).display(),
                    shard.k
                )));
            }
            if all.insert(id, entry).is_some() {
                return Err(Error::Input(format!("run {id} appears in two shards")));
            }
        }
    }
    let total = experiment.n_runs();
    if all.len() as u64 != total {
        let missing = (0..total).find(|id| !all.contains_key(id)).unwrap_or(0);
        return Err(Error::Input(format!(
            "{}: {} of {total} runs are present (first missing: run {missing}, shard {}/{n}); resume that shard with --resume",
            dir.root().display(),
            all.len(),
            missing % n
        )));
    }
    let now = std::time::SystemTime::now();
    let timing = Timing {
        start_time: now,
        end_time: now,
        wall_seconds: 0.0,
        runs_this_invocation: 0,
        env_steps_this_invocation: 0,
        jobs: 0,
    };
    let entries: Vec<&LedgerEntry> = all.values().collect();
    finalize(dir, &experiment, &entries, &timing, false)?;
    Ok(Merged {
        shards: n,
        runs: total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_spec_is_parsed_and_checked() {
        assert_eq!(Shard::parse("2/8").unwrap(), Shard { k: 2, n: 8 });
        assert!(Shard::parse("8/8").is_err());
        assert!(Shard::parse("1").is_err());
        assert!(Shard::parse("a/3").is_err());
        assert!(Shard::parse("0/0").is_err());
    }

    #[test]
    fn shards_partition_the_runs() {
        let shards: Vec<Shard> = (0..3).map(|k| Shard { k, n: 3 }).collect();
        for id in 0..100 {
            assert_eq!(shards.iter().filter(|s| s.owns(id)).count(), 1);
        }
    }
}
