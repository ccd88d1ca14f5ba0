//! Finishing a sweep: the ledger's records are folded run by run into what `runs.csv`,
//! `curves.csv` and `manifest.json` need — the records themselves and per-cell histograms of the
//! curves' block sums — so memory does not grow with the curves stored.

use std::time::SystemTime;

use rayon::prelude::*;
use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::format::utc_timestamp;
use crate::spec::canonical;

use super::curve::BlockHistogram;
use super::dir::SweepDir;
use super::experiment::{Experiment, Plan};
use super::ledger::LedgerEntry;
use super::lock::host_name;
use super::outputs::{curves_csv, curves_runs_csv, runs_csv, runs_schema, trace_csv};
use crate::world::RunRecord;

/// Timing of one invocation, for manifest.json.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// When the invocation started (manifest.json `start_time`).
    pub start_time: SystemTime,
    /// When it finished its runs and outputs (`end_time`).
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

/// The runs of a sweep (or of a shard), folded one by one as they are read.
#[derive(Debug)]
pub struct Collection {
    records: Vec<Option<RunRecord>>,
    histograms: Vec<Vec<BlockHistogram>>,
    curves: Option<Vec<(RunRecord, Vec<Vec<u64>>)>>,
    traces: Vec<Vec<Vec<(f32, f32)>>>,
    metrics: usize,
    env_steps: u64,
    runs: u64,
}

/// Adds the block sums of `runs`, all of cell `cell_id`, to that cell's histograms, a
/// histogram at a time: each histogram gets the sums of every run in a row.
fn fold_cell<'a>(
    histograms: &mut [Vec<BlockHistogram>],
    metrics: usize,
    cell_id: usize,
    runs: impl Iterator<Item = &'a LedgerEntry> + Clone,
) {
    for m in 0..metrics {
        let blocks = &mut histograms[cell_id * metrics + m];
        for (b, histogram) in blocks.iter_mut().enumerate() {
            for run in runs.clone() {
                if let Some(&sum) = run.curves.get(m).and_then(|c| c.get(b)) {
                    histogram.add(sum);
                }
            }
        }
    }
}

/// Adds the block sums of `entries` to the histograms of their cells, cell by cell
/// ([`fold_cell`]). Runs come in schedule order, replicate-major, so consecutive runs touch
/// every cell's histograms, more than a core's cache holds (1.4 MB for `sweeps/epsilon.toml`);
/// cell by cell, each part of a histogram is fetched once per batch rather than once per run.
/// Folded one run at a time, the sums took 6% of that sweep's CPU on a 2-core EPYC; a batch
/// at a time, 3%. `order` is scratch space.
fn fold_curves_of(
    histograms: &mut [Vec<BlockHistogram>],
    metrics: usize,
    entries: &[LedgerEntry],
    order: &mut Vec<u32>,
) {
    let cell = |i: u32| entries[i as usize].record.cell_id;
    order.clear();
    order.extend(0..entries.len() as u32);
    order.sort_by_key(|&i| cell(i));
    for group in order.chunk_by(|&a, &b| cell(a) == cell(b)) {
        let runs = group.iter().map(|&i| &entries[i as usize]);
        fold_cell(histograms, metrics, cell(group[0]), runs);
    }
}

/// Adds the histograms `from` into `into`, block by block (the larger table of each pair is
/// kept, so sums merged into an empty collection are moved, not copied).
fn merge_sums(into: &mut [Vec<BlockHistogram>], from: Vec<Vec<BlockHistogram>>) {
    for (mine, theirs) in into.iter_mut().zip(from) {
        for (a, b) in mine.iter_mut().zip(theirs) {
            a.merge(b);
        }
    }
}

fn empty_histograms(experiment: &Experiment) -> Vec<Vec<BlockHistogram>> {
    let metrics = experiment.curve_metrics().len();
    experiment
        .cells()
        .iter()
        .flat_map(|_| 0..metrics)
        .map(|m| vec![BlockHistogram::default(); experiment.curve_layout(m).blocks as usize])
        .collect()
}

/// One worker thread's share of the collecting: the curves' block sums of its runs, and its
/// last few entries, handed to the [`Collection`] a batch at a time. Workers thus touch
/// nothing shared per run (the costliest part, the curves, is folded apart; the collection is
/// locked once per batch), and what is held per worker stays bounded. Histograms are counts
/// and the collection files records by run id, so merging in any order gives the same result.
#[derive(Debug, Clone)]
pub struct WorkerFold {
    histograms: Vec<Vec<BlockHistogram>>,
    metrics: usize,
    /// Entries whose curves are not yet in `histograms`.
    batch: Vec<LedgerEntry>,
    /// Scratch: the batch's entries in the order they are folded.
    order: Vec<u32>,
}

impl WorkerFold {
    /// Entries a worker holds before they go to the collection.
    pub const BATCH: usize = 256;

    /// An empty fold for `experiment`.
    pub fn new(experiment: &Experiment) -> Self {
        WorkerFold {
            histograms: empty_histograms(experiment),
            metrics: experiment.curve_metrics().len(),
            batch: Vec::with_capacity(Self::BATCH),
            order: Vec::with_capacity(Self::BATCH),
        }
    }

    /// Holds one written entry; returns whether the batch is full (hand it over:
    /// [`WorkerFold::take_batch`]).
    pub fn add(&mut self, entry: LedgerEntry) -> bool {
        self.batch.push(entry);
        self.batch.len() >= Self::BATCH
    }

    /// Folds the curves of the entries it holds into its sums, cell by cell, and hands the
    /// entries over (to [`Collection::take`]). A worker calls it before it locks the
    /// collection, so the folding never waits on the other workers.
    pub fn take_batch(&mut self) -> std::vec::Drain<'_, LedgerEntry> {
        fold_curves_of(
            &mut self.histograms,
            self.metrics,
            &self.batch,
            &mut self.order,
        );
        self.batch.drain(..)
    }
}

impl Collection {
    /// An empty collection for `experiment`; `keep_curves` keeps every run's curve (for
    /// `--save-curves`).
    pub fn new(experiment: &Experiment, keep_curves: bool) -> Self {
        let metrics = experiment.curve_metrics();
        Collection {
            records: vec![None; experiment.id_space() as usize],
            histograms: empty_histograms(experiment),
            curves: keep_curves.then(Vec::new),
            traces: vec![Vec::new(); experiment.cells().len()],
            metrics: metrics.len(),
            env_steps: 0,
            runs: 0,
        }
    }

    /// Folds in one checked ledger entry.
    pub fn add(&mut self, entry: LedgerEntry) {
        let cell_id = entry.record.cell_id;
        fold_cell(
            &mut self.histograms,
            self.metrics,
            cell_id,
            std::iter::once(&entry),
        );
        self.add_folded(entry);
    }

    /// Folds in one checked ledger entry whose curves were folded into a [`WorkerFold`]'s sums.
    fn add_folded(&mut self, entry: LedgerEntry) {
        let r = entry.record;
        if let Some(trace) = entry.trace {
            self.traces[r.cell_id].push(trace);
        }
        self.env_steps += r.total_steps;
        self.runs += 1;
        let id = r.run_id as usize;
        if let Some(curves) = &mut self.curves {
            curves.push((r.clone(), entry.curves));
        }
        self.records[id] = Some(r);
    }

    /// Takes entries whose curves a [`WorkerFold`] has folded ([`WorkerFold::take_batch`]).
    pub fn take(&mut self, entries: impl IntoIterator<Item = LedgerEntry>) {
        for entry in entries {
            self.add_folded(entry);
        }
    }

    /// Merges the workers' folds, their sums and the entries they still hold (none where each
    /// worker handed over its last batch as it ended), into the collection. The sums are
    /// merged pairwise in parallel on the current rayon pool (a tree: ⌈log₂ jobs⌉ rounds of
    /// one merge each, where one after another would take jobs − 1), then into the
    /// collection's. Run as the stage's last step, on its workers, this is the only part of
    /// the collecting that is not spread over the runs.
    pub fn merge(&mut self, folds: Vec<WorkerFold>) {
        let mut sums = Vec::with_capacity(folds.len());
        for mut fold in folds {
            self.take(fold.take_batch());
            sums.push(fold.histograms);
        }
        let merged = sums.into_par_iter().reduce_with(|mut a, b| {
            merge_sums(&mut a, b);
            a
        });
        if let Some(merged) = merged {
            merge_sums(&mut self.histograms, merged);
        }
    }

    /// Whether run `run_id` was collected.
    pub fn has(&self, run_id: u64) -> bool {
        self.records[run_id as usize].is_some()
    }

    /// Runs collected.
    pub fn runs(&self) -> u64 {
        self.runs
    }

    /// Environment steps of the runs collected.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// The first run of `plan` not collected, as (cell, replicate), if any.
    pub fn first_missing(&self, experiment: &Experiment, plan: &Plan) -> Option<(usize, u32)> {
        experiment.cells().iter().find_map(|c| {
            (0..plan.replicates(c.id))
                .find(|&r| self.records[experiment.run_id(c, r) as usize].is_none())
                .map(|r| (c.id, r))
        })
    }

    /// Whether a run beyond `plan` was collected (the directory holds more than the plan).
    pub fn beyond(&self, plan: &Plan) -> Option<(usize, u32)> {
        self.records().find_map(|r| {
            (r.replicate >= plan.replicates(r.cell_id)).then_some((r.cell_id, r.replicate))
        })
    }

    /// The collected records in run-id order.
    pub fn records(&self) -> impl Iterator<Item = &RunRecord> {
        self.records.iter().flatten()
    }
}

/// Checks that every run is present, then writes runs.csv, curves.csv, curves_runs.csv (when
/// kept) and manifest.json, recording them in the directory's inventory.
pub fn finalize(
    dir: &SweepDir,
    experiment: &Experiment,
    plan: &Plan,
    mut collection: Collection,
    manifest: &Value,
) -> Result<()> {
    if let Some((cell, replicate)) = collection.first_missing(experiment, plan) {
        return Err(Error::Failed(format!(
            "{}: {} of {} runs are present (first missing: replicate {replicate} of cell {cell})",
            dir.root().display(),
            collection.runs,
            plan.total()
        )));
    }
    if let Some((cell, replicate)) = collection.beyond(plan) {
        return Err(Error::Input(format!(
            "{}: the ledger holds replicate {replicate} of cell {cell}, beyond the {} replicates the spec plans for it; raise replicates (or use another --out)",
            dir.root().display(),
            plan.replicates(cell)
        )));
    }
    let write = |name: &str, bytes: &[u8]| -> Result<()> {
        dir.own(name)?;
        write_atomic(&dir.file(name), bytes)
    };
    write("runs.csv", &runs_csv(experiment, collection.records())?)?;
    write(
        "curves.csv",
        &curves_csv(experiment, &collection.histograms)?,
    )?;
    if let Some(curves) = &mut collection.curves {
        curves.sort_by_key(|(r, _)| r.run_id);
        write("curves_runs.csv", &curves_runs_csv(experiment, curves)?)?;
    }
    if let Some(trace) = experiment.world().trace() {
        // Quantiles per step: the order in which the traces arrived does not matter.
        write(
            trace.file,
            &trace_csv(experiment, &trace, &collection.traces)?,
        )?;
    }
    write("manifest.json", pretty(manifest).as_bytes())
}

/// A JSON value as pretty text with a final newline.
pub fn pretty(value: &Value) -> String {
    let mut s = serde_json::to_string_pretty(value).expect("serialisable");
    s.push('\n');
    s
}

fn unix(t: SystemTime) -> f64 {
    t.duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The manifest of an invocation that computed runs (an unsharded sweep or a shard).
pub fn manifest(
    experiment: &Experiment,
    plan: &Plan,
    timing: &Timing,
    runs_completed: u64,
    env_steps_total: u64,
    shard: Option<(u64, u64)>,
) -> Value {
    let spec = experiment.spec();
    let commit = env!("SRL_GIT_COMMIT");
    let per_s = |x: u64| {
        if timing.wall_seconds > 0.0 {
            x as f64 / timing.wall_seconds
        } else {
            0.0
        }
    };
    json!({
        "srl_version": env!("CARGO_PKG_VERSION"),
        "git_commit": if commit.is_empty() { Value::Null } else { commit.into() },
        "spec_hash": canonical::hash(spec),
        "name": spec.name,
        "task": spec.task.name(),
        "master_seed": spec.seed.to_string(),
        "cells": experiment.cells().len(),
        "replicates": spec.replicates,
        "episodes": spec.episodes,
        "replicates_per_cell": plan.per_cell(),
        "runs_total": plan.total(),
        "runs_completed": runs_completed,
        "env_steps_total": env_steps_total,
        "shard": shard.map(|(k, n)| json!({"k": k, "n": n})),
        "host": host_name(),
        "jobs": timing.jobs,
        "start_time": utc_timestamp(timing.start_time),
        "end_time": utc_timestamp(timing.end_time),
        "start_unix": unix(timing.start_time),
        "end_unix": unix(timing.end_time),
        "wall_seconds": timing.wall_seconds,
        "runs_this_invocation": timing.runs_this_invocation,
        "trainings_per_second": per_s(timing.runs_this_invocation),
        "env_steps_per_second": per_s(timing.env_steps_this_invocation),
        "runs_columns": runs_schema(experiment)
            .into_iter()
            .map(|(name, dtype)| json!({"name": name, "dtype": dtype}))
            .collect::<Vec<_>>(),
    })
}

/// One invocation's provenance, as its manifest records it.
fn invocation_of(manifest: &Value) -> Value {
    json!({
        "srl_version": manifest["srl_version"],
        "git_commit": manifest["git_commit"],
        "host": manifest["host"],
        "jobs": manifest["jobs"],
        "start_time": manifest["start_time"],
        "end_time": manifest["end_time"],
        "wall_seconds": manifest["wall_seconds"],
        "runs_this_invocation": manifest["runs_this_invocation"],
    })
}

/// Adds to the manifest of an invocation the invocations before it, from the manifest it
/// replaces (`previous`, that of the same sweep directory): `invocations` lists every one that
/// finished, oldest first, so a resumed sweep keeps where and how each part of it ran.
/// An invocation that was interrupted wrote no manifest; its saved runs are counted in
/// `runs_unrecorded` (runs completed less those of the listed invocations). A previous manifest
/// of another sweep (another spec hash) or of an older srl without the list contributes only
/// its own invocation, or nothing when it is of another sweep.
pub fn with_history(mut manifest: Value, previous: Option<&Value>) -> Value {
    let mut invocations: Vec<Value> = match previous {
        Some(p) if p["spec_hash"] == manifest["spec_hash"] && p.get("shards").is_none() => {
            match p["invocations"].as_array() {
                Some(list) => list.clone(),
                None => vec![invocation_of(p)],
            }
        }
        _ => Vec::new(),
    };
    invocations.push(invocation_of(&manifest));
    let recorded: u64 = invocations
        .iter()
        .map(|i| i["runs_this_invocation"].as_u64().unwrap_or(0))
        .sum();
    let completed = manifest["runs_completed"].as_u64().unwrap_or(0);
    manifest["runs_unrecorded"] = completed.saturating_sub(recorded).into();
    manifest["invocations"] = Value::Array(invocations);
    manifest
}

/// The manifest of a merge: the sweep's totals and each shard's provenance (host, jobs, wall,
/// start and end), from the shards' own manifests.
pub fn merged_manifest(
    experiment: &Experiment,
    collection: &Collection,
    shard_manifests: &[Value],
) -> Value {
    let get = |m: &Value, key: &str| m[key].as_f64().unwrap_or(0.0);
    let start = shard_manifests
        .iter()
        .map(|m| get(m, "start_unix"))
        .fold(f64::INFINITY, f64::min);
    let end = shard_manifests
        .iter()
        .map(|m| get(m, "end_unix"))
        .fold(f64::NEG_INFINITY, f64::max);
    let span = if end > start { end - start } else { 0.0 };
    let computed: u64 = shard_manifests
        .iter()
        .map(|m| m["runs_this_invocation"].as_u64().unwrap_or(0))
        .sum();
    let jobs: u64 = shard_manifests
        .iter()
        .map(|m| m["jobs"].as_u64().unwrap_or(0))
        .sum();
    let at = |secs: f64| SystemTime::UNIX_EPOCH + std::time::Duration::from_secs_f64(secs.max(0.0));
    let provenance: Vec<Value> = shard_manifests
        .iter()
        .map(|m| {
            json!({
                "shard": m["shard"],
                "host": m["host"],
                "jobs": m["jobs"],
                "start_time": m["start_time"],
                "end_time": m["end_time"],
                "wall_seconds": m["wall_seconds"],
                "runs_this_invocation": m["runs_this_invocation"],
                "trainings_per_second": m["trainings_per_second"],
            })
        })
        .collect();
    let timing = Timing {
        start_time: if start.is_finite() {
            at(start)
        } else {
            SystemTime::now()
        },
        end_time: if end.is_finite() {
            at(end)
        } else {
            SystemTime::now()
        },
        wall_seconds: span,
        runs_this_invocation: computed,
        env_steps_this_invocation: collection.env_steps,
        jobs: jobs as usize,
    };
    let mut value = manifest(
        experiment,
        &experiment.base_plan(),
        &timing,
        collection.runs,
        collection.env_steps,
        None,
    );
    value["merged_by"] = json!({"host": host_name(), "time": utc_timestamp(SystemTime::now())});
    value["shards"] = Value::Array(provenance);
    value
}

#[cfg(test)]
mod tests {
    use super::*;

    fn invocation(hash: &str, host: &str, now: u64, completed: u64) -> Value {
        json!({"spec_hash": hash, "host": host, "jobs": 2, "runs_this_invocation": now,
               "runs_completed": completed, "start_time": "t", "end_time": "t",
               "wall_seconds": 1.0, "srl_version": "v", "git_commit": null})
    }

    /// A grid experiment of 3 epsilons (with and without the supervisor: 6 cells), 7 episodes
    /// in blocks of 3 (the last one short).
    fn six_cells() -> Experiment {
        let text = "task = \"gridworld\"\nreplicates = 400\nepisodes = 7\ncurve_points = 3\n\
                    [sweep]\nepsilon = [0.05, 0.1, 0.2]\n";
        let spec =
            crate::spec::Spec::parse(text, std::path::Path::new("t.toml"), &[], &[]).unwrap();
        Experiment::new(spec).unwrap()
    }

    /// Run `k`'s ledger entry, in schedule order (cells in turn), with made-up block sums:
    /// many repeats, some wide, a few curves cut short.
    fn entry(experiment: &Experiment, k: u64) -> LedgerEntry {
        let cells = experiment.cells().len() as u64;
        let cell = &experiment.cells()[(k % cells) as usize];
        let replicate = (k / cells) as u32;
        let blocks = if k.is_multiple_of(17) { 2 } else { 3 };
        let curve = (0..blocks)
            .map(|b| match (k * 7 + b) % 5 {
                0 => 1 << 33,
                1 | 2 => 9 + b,
                _ => (k * 31 + b) % 23,
            })
            .collect();
        LedgerEntry {
            spec_hash: "h".into(),
            record: RunRecord {
                run_id: experiment.run_id(cell, replicate),
                cell_id: cell.id,
                replicate,
                seed: 0,
                episodes: 7,
                e_conv: None,
                e_find: None,
                total_steps: 1,
                values: Vec::new(),
            },
            curves: vec![curve],
            trace: None,
        }
    }

    #[test]
    fn workers_folding_a_batch_at_a_time_count_what_one_run_at_a_time_counts() {
        // 1000 runs over 6 cells through two workers' folds (full batches of 256 handed over,
        // the rest merged at the end) against the same runs added one by one; and the counts
        // of one histogram against a plain tally of its sums.
        let e = six_cells();
        assert_eq!(e.cells().len(), 6);
        let mut one_by_one = Collection::new(&e, false);
        let mut batched = Collection::new(&e, false);
        let mut folds = vec![WorkerFold::new(&e), WorkerFold::new(&e)];
        for k in 0..1000 {
            one_by_one.add(entry(&e, k));
            let fold = &mut folds[usize::from(k.is_multiple_of(3))];
            if fold.add(entry(&e, k)) {
                batched.take(fold.take_batch());
            }
        }
        assert!(
            folds.iter().all(|f| !f.batch.is_empty()),
            "runs left for the merge"
        );
        batched.merge(folds);
        assert_eq!(batched.runs(), 1000);
        assert_eq!(batched.histograms, one_by_one.histograms);
        let cells = e.cells().len() as u64;
        let mut tally = std::collections::BTreeMap::<u64, u64>::new();
        for k in (0..1000).filter(|k| k % cells == 1) {
            if let Some(&sum) = entry(&e, k).curves[0].get(2) {
                *tally.entry(sum).or_default() += 1;
            }
        }
        let mut expected = BlockHistogram::default();
        for (&sum, &count) in &tally {
            for _ in 0..count {
                expected.add(sum);
            }
        }
        assert_eq!(batched.histograms[1][2], expected);
        assert_eq!(expected.n(), tally.values().sum::<u64>());
    }

    #[test]
    fn the_history_grows_by_one_invocation_and_counts_the_unrecorded_runs() {
        let first = with_history(invocation("h", "a", 30, 40), None);
        assert_eq!(first["runs_unrecorded"], 10);
        let second = with_history(invocation("h", "b", 60, 100), Some(&first));
        let hosts: Vec<&str> = second["invocations"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| i["host"].as_str().unwrap())
            .collect();
        assert_eq!(hosts, ["a", "b"]);
        assert_eq!(second["runs_unrecorded"], 10);
    }

    #[test]
    fn an_older_manifest_gives_its_own_invocation_and_another_sweeps_none() {
        let old = invocation("h", "a", 40, 40);
        let next = with_history(invocation("h", "b", 60, 100), Some(&old));
        assert_eq!(next["invocations"].as_array().unwrap().len(), 2);
        assert_eq!(next["runs_unrecorded"], 0);
        let foreign = with_history(invocation("other", "b", 60, 100), Some(&old));
        assert_eq!(foreign["invocations"].as_array().unwrap().len(), 1);
        assert_eq!(foreign["runs_unrecorded"], 40);
    }
}
