//! The sweep's tables: `runs.csv`, `curves.csv`, the long-format per-run curves and the world's
//! trace file. Everything is written in run order from sorted records, so the bytes never
//! depend on thread count, shards or resumes. The columns of `runs.csv` come from the record's
//! one declaration ([`crate::world::record`]).

use crate::error::Result;
use crate::format::{csv_bytes, num};
use crate::named::Named;
use crate::spec::{Axis, Cell, Spec, Task};
use crate::world::record::RUN_COLUMNS;
use crate::world::{RunRecord, TraceInfo};

use super::curve::BlockHistogram;
use super::experiment::Experiment;

/// The values of a cell of `spec` as CSV fields, in [`Axis::for_task`] order.
pub fn cell_fields(spec: &Spec, cell: &Cell) -> Vec<String> {
    fields_of(spec.task, spec.episodes, cell)
}

/// The values of a cell of `task` with a budget of `episodes` as CSV fields.
pub fn fields_of(task: Task, episodes: u32, cell: &Cell) -> Vec<String> {
    Axis::for_task(task)
        .iter()
        .map(|&a| cell.value_text(a, episodes))
        .collect()
}

/// The axis column names of `task`.
pub fn axis_columns(task: Task) -> impl Iterator<Item = &'static str> {
    Axis::for_task(task).iter().map(|a| a.name())
}

/// The columns of `runs.csv` with the pandas dtype of each: the run and its cell, the cell's
/// parameters, the common columns, then the world's. `manifest.json` records it (as
/// `runs_columns`), so that a reader needs no list of its own.
pub fn runs_schema(experiment: &Experiment) -> Vec<(&'static str, &'static str)> {
    let mut schema = vec![
        ("run_id", "Int64"),
        ("cell_id", "Int64"),
        ("task", "string"),
    ];
    schema.extend(
        Axis::for_task(experiment.spec().task)
            .iter()
            .map(|a| (a.name(), a.dtype())),
    );
    schema.extend(RUN_COLUMNS);
    schema.extend(
        experiment
            .columns()
            .iter()
            .map(|c| (c.name, c.kind.dtype())),
    );
    schema
}

/// The header of `runs.csv` (the names of [`runs_schema`]).
pub fn runs_header(experiment: &Experiment) -> Vec<&'static str> {
    runs_schema(experiment)
        .into_iter()
        .map(|(name, _)| name)
        .collect()
}

/// One row of `runs.csv`.
pub fn run_row(experiment: &Experiment, r: &RunRecord) -> Vec<String> {
    let task = experiment.spec().task.name();
    let mut row = vec![
        r.run_id.to_string(),
        r.cell_id.to_string(),
        task.to_string(),
    ];
    row.extend(cell_fields(
        experiment.spec(),
        &experiment.cells()[r.cell_id],
    ));
    row.extend(r.fields());
    row
}

/// The bytes of `runs.csv` for `records`, which must come in run-id order.
pub fn runs_csv<'r>(
    experiment: &Experiment,
    records: impl IntoIterator<Item = &'r RunRecord>,
) -> Result<Vec<u8>> {
    let rows = records.into_iter().map(|r| run_row(experiment, r));
    csv_bytes(&runs_header(experiment), rows)
}

/// The confidence level of the learning-curve bands in `curves.csv`.
pub const CURVE_CONFIDENCE: f64 = 0.95;

/// The bytes of `curves.csv` from the histograms of block sums, one list of blocks per (cell,
/// metric) indexed `cell × metrics + metric`: per block, the distribution over runs of the runs'
/// block means — n, mean with its 95% t-interval, median and quartiles (type 7).
pub fn curves_csv(experiment: &Experiment, histograms: &[Vec<BlockHistogram>]) -> Result<Vec<u8>> {
    let metrics = experiment.curve_metrics();
    let task = experiment.spec().task;
    let mut header: Vec<&str> = vec!["cell_id"];
    header.extend(axis_columns(task));
    header.extend([
        "metric",
        "block",
        "episode_first",
        "episode_last",
        "n",
        "mean",
        "mean_lo",
        "mean_hi",
        "median",
        "q1",
        "q3",
    ]);
    let mut rows = Vec::new();
    for cell in experiment.cells() {
        for (m, metric) in metrics.iter().enumerate() {
            let layout = experiment.curve_layout(m);
            for b in 0..layout.blocks {
                let blocks = &histograms[cell.id * metrics.len() + m];
                let Some(s) = blocks[b as usize].summary(layout.len_of(b), CURVE_CONFIDENCE) else {
                    continue;
                };
                let (first, last) = layout.episodes_of(b);
                let mut row = vec![cell.id.to_string()];
                row.extend(cell_fields(experiment.spec(), cell));
                row.extend([
                    metric.name.to_string(),
                    b.to_string(),
                    first.to_string(),
                    last.to_string(),
                    s.n.to_string(),
                    num(s.mean),
                    num(s.mean_lo),
                    num(s.mean_hi),
                    num(s.median),
                    num(s.q1),
                    num(s.q3),
                ]);
                rows.push(row);
            }
        }
    }
    csv_bytes(&header, rows)
}

/// The bytes of `curves_runs.csv` (`--save-curves`): every run's block means in long format;
/// `runs` are (run record, block sums per metric) in run-id order.
pub fn curves_runs_csv(
    experiment: &Experiment,
    runs: &[(RunRecord, Vec<Vec<u64>>)],
) -> Result<Vec<u8>> {
    let metrics = experiment.curve_metrics();
    let header = [
        "run_id",
        "cell_id",
        "replicate",
        "metric",
        "block",
        "episode_first",
        "episode_last",
        "value",
    ];
    let mut rows = Vec::new();
    for (record, curves) in runs {
        for (m, metric) in metrics.iter().enumerate() {
            let layout = experiment.curve_layout(m);
            for (b, &sum) in curves.get(m).into_iter().flatten().enumerate() {
                let b = b as u32;
                let (first, last) = layout.episodes_of(b);
                rows.push(vec![
                    record.run_id.to_string(),
                    record.cell_id.to_string(),
                    record.replicate.to_string(),
                    metric.name.to_string(),
                    b.to_string(),
                    first.to_string(),
                    last.to_string(),
                    num(sum as f64 / f64::from(layout.len_of(b))),
                ]);
            }
        }
    }
    csv_bytes(&header, rows)
}

/// The bytes of the world's trace file (the cart-pole's `impulse.csv`): per cell and step, the
/// median and quartiles over the runs of each of the trace's two series. A run whose trace
/// ended early (a failure) keeps its last state from then on; `alive` counts the runs whose
/// trace had not ended by that step. `traces[cell]` holds the cell's runs' traces.
pub fn trace_csv(
    experiment: &Experiment,
    trace: &TraceInfo,
    traces: &[Vec<Vec<(f32, f32)>>],
) -> Result<Vec<u8>> {
    let task = experiment.spec().task;
    let mut header: Vec<String> = vec!["cell_id".into()];
    header.extend(axis_columns(task).map(String::from));
    header.extend(["step", "t", "n", "alive"].map(String::from));
    for series in trace.series {
        header.extend(["median", "q1", "q3"].map(|q| format!("{series}_{q}")));
    }
    let steps = trace.steps;
    let mut rows = Vec::new();
    for (cell, runs) in experiment.cells().iter().zip(traces) {
        if runs.is_empty() {
            continue;
        }
        for k in 0..=steps {
            let mut first = Vec::with_capacity(runs.len());
            let mut second = Vec::with_capacity(runs.len());
            let mut alive = 0;
            for run in runs {
                let Some(&(a, b)) = run.get(k).or(run.last()) else {
                    continue;
                };
                alive += usize::from(k + 1 < run.len() || run.len() == steps + 1);
                first.push(f64::from(a));
                second.push(f64::from(b));
            }
            first.sort_by(f64::total_cmp);
            second.sort_by(f64::total_cmp);
            let q = |v: &[f64], p: f64| num(crate::stats::quantile(v, p));
            let mut row = vec![cell.id.to_string()];
            row.extend(cell_fields(experiment.spec(), cell));
            row.extend([
                k.to_string(),
                num(k as f64 * trace.dt),
                first.len().to_string(),
                alive.to_string(),
                q(&first, 0.5),
                q(&first, 0.25),
                q(&first, 0.75),
                q(&second, 0.5),
                q(&second, 0.25),
                q(&second, 0.75),
            ]);
            rows.push(row);
        }
    }
    csv_bytes(&header, rows)
}
