//! What collecting a sweep's learning curves costs: folding each finished run's block sums into
//! its cell's histograms, one run at a time (as a resume or a merge reads a ledger) and a
//! worker's batch at a time (as the workers of `srl-sweep run` do), and what the end of a
//! stage adds: a worker's last, partial batch and the merge of two workers' sums. The runs are
//! the 10 000 real trainings of `sweeps/epsilon.toml`, in schedule order, so the histograms
//! have the distinct values of a real sweep (about 59 000 per worker).

use std::hint::black_box;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use srl::spec::{Section, Spec, canonical};
use srl::sweep::experiment::Experiment;
use srl::sweep::finalize::{Collection, WorkerFold};
use srl::sweep::ledger::LedgerEntry;

/// `sweeps/epsilon.toml` and the ledger entries of its runs in schedule order.
fn epsilon_sweep() -> (Experiment, Vec<LedgerEntry>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sweeps/epsilon.toml");
    let spec = Spec::from_file(&path, &Section::ALL, &[]).expect("sweeps/epsilon.toml reads");
    let experiment = Experiment::new(spec).expect("a valid experiment");
    let hash = canonical::hash(experiment.spec());
    let ids: Vec<u64> = experiment
        .planned_ids(&experiment.base_plan())
        .into_iter()
        .map(|(_, id)| id)
        .collect();
    let never = AtomicBool::new(false);
    let entries = ids
        .par_iter()
        .map(|&id| LedgerEntry::new(&hash, experiment.run(id, &never).expect("not abandoned")))
        .collect();
    (experiment, entries)
}

/// A collection and one fold per part of `parts`, each part's runs added to its fold (its full
/// batches handed to the collection as they fill, as a worker does).
fn two_folds(experiment: &Experiment, parts: &[Vec<LedgerEntry>]) -> (Collection, Vec<WorkerFold>) {
    let mut collection = Collection::new(experiment, false);
    let folds = parts
        .iter()
        .map(|part| {
            let mut fold = WorkerFold::new(experiment);
            for entry in part.iter().cloned() {
                if fold.add(entry) {
                    collection.take(fold.take_batch());
                }
            }
            fold
        })
        .collect();
    (collection, folds)
}

fn curve_sums(c: &mut Criterion) {
    let (experiment, entries) = epsilon_sweep();
    let mut group = c.benchmark_group("curve_sums");
    group.throughput(Throughput::Elements(entries.len() as u64));
    group.sample_size(20);
    group.measurement_time(Duration::from_secs(8));
    group.bench_function("fold/one_run_at_a_time", |b| {
        b.iter_batched(
            || (Collection::new(&experiment, false), entries.clone()),
            |(mut collection, entries)| {
                for entry in entries {
                    collection.add(entry);
                }
                black_box(collection)
            },
            BatchSize::LargeInput,
        )
    });
    group.bench_function("fold/a_batch_at_a_time", |b| {
        b.iter_batched(
            || {
                let collection = Collection::new(&experiment, false);
                (collection, WorkerFold::new(&experiment), entries.clone())
            },
            |(mut collection, mut fold, entries)| {
                for entry in entries {
                    if fold.add(entry) {
                        collection.take(fold.take_batch());
                    }
                }
                collection.merge(vec![fold]);
                black_box(collection)
            },
            BatchSize::LargeInput,
        )
    });
    // The end of a `--jobs 2` stage. A worker that ends folds its last, partial batch (here
    // 5 000 runs: 19 batches of 256 and 136 left) and hands it over; the stage then merges the
    // two workers' sums, on a pool of two threads as there.
    let halves: Vec<Vec<LedgerEntry>> = (0..2)
        .map(|k| entries.iter().skip(k).step_by(2).cloned().collect())
        .collect();
    group.bench_function("stage_end/last_partial_batch", |b| {
        b.iter_batched(
            || two_folds(&experiment, &halves[..1]),
            |(mut collection, mut folds)| {
                collection.take(folds[0].take_batch());
                black_box((collection, folds))
            },
            BatchSize::LargeInput,
        )
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a pool of two threads");
    group.bench_function("stage_end/merge_two_workers", |b| {
        b.iter_batched(
            || {
                let (mut collection, mut folds) = two_folds(&experiment, &halves);
                for fold in &mut folds {
                    collection.take(fold.take_batch());
                }
                (collection, folds)
            },
            |(mut collection, folds)| {
                pool.install(|| collection.merge(folds));
                black_box(collection)
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, curve_sums);
criterion_main!(benches);
