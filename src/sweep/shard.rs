//! Shards: `--shard K/N` runs the runs whose id ≡ K (mod N) — a deterministic, balanced subset —
//! into `shards/` of a shared output directory; [`merge`](super::merge) checks the set and
//! writes the same files an unsharded run writes.

use crate::error::{Error, Result};

/// One shard of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Shard {
    /// This shard's index, 0 ≤ k < n.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
}

/// The environment variables a job array gives each task its index in: SLURM's, then a
/// Kubernetes indexed job's.
pub const TASK_INDEX_VARIABLES: [&str; 2] = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"];

impl Shard {
    /// Parses `K/N`, or `auto/N` with K from the job array's task index (plus `offset`, for
    /// sweeps split over several arrays). N is always given: a resubmitted single task sees an
    /// array of one.
    pub fn parse(text: &str, offset: u64) -> Result<Shard> {
        let bad = |why: String| {
            Error::Input(format!(
                "--shard {text:?}: {why} (expected K/N with 0 <= K < N, e.g. 0/4, or auto/N in a job array)"
            ))
        };
        let (k, n) = text.split_once('/').ok_or_else(|| bad("no '/'".into()))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a positive integer".into()))?;
        let k: u64 = if k.trim() == "auto" {
            let (var, value) = TASK_INDEX_VARIABLES
                .iter()
                .find_map(|v| std::env::var(v).ok().map(|x| (*v, x)))
                .ok_or_else(|| {
                    bad(format!(
                        "K = auto needs a job array's task index in {}",
                        TASK_INDEX_VARIABLES.join(" or ")
                    ))
                })?;
            let index: u64 = value
                .trim()
                .parse()
                .map_err(|_| bad(format!("{var}={value:?} is not a task index")))?;
            index + offset
        } else {
            k.trim()
                .parse::<u64>()
                .map_err(|_| bad("K is not a non-negative integer".into()))?
                + offset
        };
        if n == 0 {
            return Err(bad("N must be at least 1".into()));
        }
        if k >= n {
            return Err(bad(format!("K = {k} must be less than N")));
        }
        Ok(Shard { k, n })
    }

    /// The shard of a file stem `shard-K-of-N`.
    pub fn from_stem(stem: &str) -> Option<Shard> {
        let (k, n) = stem.strip_prefix("shard-")?.split_once("-of-")?;
        let (k, n) = (k.parse().ok()?, n.parse().ok()?);
        (k < n).then_some(Shard { k, n })
    }

    /// Whether `name` (in `shards/`) is a shard's file.
    pub fn owns_file_name(name: &str) -> bool {
        ["jsonl", "csv", "json", "lock"].iter().any(|ext| {
            name.strip_suffix(ext)
                .and_then(|s| s.strip_suffix('.'))
                .and_then(Shard::from_stem)
                .is_some()
        })
    }

    /// Whether run `run_id` belongs to this shard.
    pub fn owns(&self, run_id: u64) -> bool {
        run_id % self.n == self.k
    }

    /// Number of runs of this shard in a sweep of `total` runs.
    pub fn size(&self, total: u64) -> u64 {
        total / self.n + u64::from(self.k < total % self.n)
    }

    /// The file name of this shard's file with extension `ext` (in `shards/`).
    pub fn file_name(&self, ext: &str) -> String {
        format!("shard-{}-of-{}.{ext}", self.k, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_spec_is_parsed_and_checked() {
        assert_eq!(Shard::parse("2/8", 0).unwrap(), Shard { k: 2, n: 8 });
        assert_eq!(Shard::parse("2/8", 3).unwrap(), Shard { k: 5, n: 8 });
        assert!(Shard::parse("8/8", 0).is_err());
        assert!(Shard::parse("1", 0).is_err());
        assert!(Shard::parse("a/3", 0).is_err());
        assert!(Shard::parse("0/0", 0).is_err());
    }

    #[test]
    fn shards_partition_the_runs_and_know_their_size() {
        let shards: Vec<Shard> = (0..3).map(|k| Shard { k, n: 3 }).collect();
        for id in 0..100 {
            assert_eq!(shards.iter().filter(|s| s.owns(id)).count(), 1);
        }
        for s in &shards {
            assert_eq!(s.size(100), (0..100).filter(|&i| s.owns(i)).count() as u64);
        }
    }

    #[test]
    fn shard_file_names_are_recognised() {
        assert!(Shard::owns_file_name("shard-2-of-8.jsonl"));
        assert!(Shard::owns_file_name("shard-2-of-8.lock"));
        assert!(!Shard::owns_file_name("README"));
        assert!(!Shard::owns_file_name("shard-9-of-8.csv"));
        assert_eq!(Shard::from_stem("shard-3-of-4"), Some(Shard { k: 3, n: 4 }));
    }
}
