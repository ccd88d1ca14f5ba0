//! Finishing a sweep: `runs.csv`, `curves.csv` and `manifest.json` from the ledger's records.

use std::time::SystemTime;

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::named::Named;
use crate::spec::canonical;

use super::dir::SweepDir;
use super::experiment::Experiment;
use super::ledger::LedgerEntry;
use super::outputs::{curves_csv, curves_runs_csv, runs_csv};

/// Timing of one invocation, for manifest.json.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// When it started.
    pub start_time: SystemTime,
    /// When it ended.
    pub end_time: SystemTime,
    /// Wall seconds.
    pub wall_seconds: f64,
    /// Runs computed by this invocation.
    pub runs_this_invocation: u64,
    /// Environment steps of those runs.
    pub env_steps_this_invocation: u64,
    /// Worker threads.
    pub jobs: usize,
}

/// Checks that every run is present, then writes runs.csv, curves.csv and manifest.json.
pub fn finalize(
    dir: &SweepDir,
    experiment: &Experiment,
    entries: &[&LedgerEntry],
    timing: &Timing,
    save_curves: bool,
) -> Result<()> {
    let total = experiment.n_runs();
    if entries.len() as u64 != total {
        return Err(Error::Failed(format!(
            "{}: {} of {} runs are present",
            dir.root().display(),
            entries.len(),
            total
        )));
    }
    write_atomic(&dir.file("runs.csv"), &runs_csv(experiment, entries)?)?;
    write_atomic(&dir.file("curves.csv"), &curves_csv(experiment, entries)?)?;
    if save_curves {
        write_atomic(
            &dir.file("curves_runs.csv"),
            &curves_runs_csv(experiment, entries)?,
        )?;
    }
    let env_steps: u64 = entries.iter().map(|e| e.record.total_steps).sum();
    let manifest = manifest_json(experiment, timing, total, env_steps, None);
    write_atomic(&dir.file("manifest.json"), manifest.as_bytes())
}

/// The manifest's JSON text.
pub fn manifest_json(
    experiment: &Experiment,
    timing: &Timing,
    runs_completed: u64,
    env_steps_total: u64,
    shard: Option<(u64, u64)>,
) -> String {
    let spec = experiment.spec();
    let commit = env!("SRL_GIT_COMMIT");
    let per_s = |x: u64| {
        if timing.wall_seconds > 0.0 {
            x as f64 / timing.wall_seconds
        } else {
            0.0
        }
    };
    let value = serde_json::json!({
        "srl_version": env!("CARGO_PKG_VERSION"),
        "git_commit": if commit.is_empty() { serde_json::Value::Null } else { commit.into() },
        "spec_hash": canonical::hash(spec),
        "name": spec.name,
        "task": spec.task.name(),
        "master_seed": spec.seed,
        "cells": experiment.cells().len(),
        "replicates": spec.replicates,
        "episodes": spec.episodes,
        "runs_total": experiment.n_runs(),
        "runs_completed": runs_completed,
        "env_steps_total": env_steps_total,
        "shard": shard.map(|(k, n)| serde_json::json!({"k": k, "n": n})),
        "jobs": timing.jobs,
        "start_time": utc_timestamp(timing.start_time),
        "end_time": utc_timestamp(timing.end_time),
        "wall_seconds": timing.wall_seconds,
        "runs_this_invocation": timing.runs_this_invocation,
        "trainings_per_second": per_s(timing.runs_this_invocation),
        "env_steps_per_second": per_s(timing.env_steps_this_invocation),
    });
    let mut s = serde_json::to_string_pretty(&value).expect("serialisable");
    s.push('\n');
    s
}

/// RFC 3339 UTC time of `t`, to the second.
pub fn utc_timestamp(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn timestamps_are_rfc3339_utc() {
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(1_797_138_037);
        assert_eq!(utc_timestamp(t), "2026-12-13T05:00:37Z");
        assert_eq!(
            utc_timestamp(SystemTime::UNIX_EPOCH),
            "1970-01-01T00:00:00Z"
        );
        let leap = SystemTime::UNIX_EPOCH + Duration::from_secs(951_782_400);
        assert_eq!(utc_timestamp(leap), "2000-02-29T00:00:00Z");
    }
}
