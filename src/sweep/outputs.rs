//! The sweep's tables: `runs.csv`, `curves.csv` and the long-format per-run curves. Everything
//! is written in run order from sorted records, so the bytes never depend on thread count,
//! shards or resumes.

use crate::error::Result;
use crate::format::{csv_bytes, num, opt};
use crate::named::Named;
use crate::spec::Axis;

use super::cell::Cell;
use super::curve::BlockHistogram;
use super::experiment::Experiment;
use super::record::RunRecord;

/// The swept values of a cell as CSV fields, in [`Axis`] order.
pub fn cell_fields(cell: &Cell) -> Vec<String> {
    Axis::ALL.iter().map(|&a| cell.value_text(a)).collect()
}

/// The [`Axis`] column names.
pub fn axis_columns() -> impl Iterator<Item = &'static str> {
    Axis::ALL.iter().map(|a| a.name())
}

/// The columns of `runs.csv` for grid-world and cart-pole sweeps.
const RUN_COLUMNS: [&str; 7] = [
    "replicate",
    "seed",
    "episodes",
    "converged",
    "e_conv",
    "e_find",
    "total_steps",
];
const CARTPOLE_COLUMNS: [&str; 5] = [
    "recovery_2deg",
    "recovery_5deg",
    "perturbation_failed",
    "final_steps_upright",
    "final_longest_upright",
];

/// The header of `runs.csv`.
pub fn runs_header(experiment: &Experiment) -> Vec<&'static str> {
    let mut header: Vec<&str> = vec!["run_id", "cell_id", "task"];
    header.extend(axis_columns());
    header.extend(RUN_COLUMNS);
    if experiment.spec().task.cartpole().is_some() {
        header.extend(CARTPOLE_COLUMNS);
    }
    header
}

/// One row of `runs.csv`.
pub fn run_row(experiment: &Experiment, r: &RunRecord) -> Vec<String> {
    let task = experiment.spec().task.name();
    let mut row = vec![
        r.run_id.to_string(),
        r.cell_id.to_string(),
        task.to_string(),
    ];
    row.extend(cell_fields(&experiment.cells()[r.cell_id]));
    row.extend([
        r.replicate.to_string(),
        r.seed.to_string(),
        r.episodes.to_string(),
        u8::from(r.e_conv.is_some()).to_string(),
        opt(r.e_conv),
        opt(r.e_find),
        r.total_steps.to_string(),
    ]);
    if let Some(c) = &r.cartpole {
        row.extend([
            opt(c.recovery_2deg),
            opt(c.recovery_5deg),
            u8::from(c.perturbation_failed).to_string(),
            c.final_steps_upright.to_string(),
            c.final_longest_upright.to_string(),
        ]);
    }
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

/// The bytes of `curves.csv` from the per-(cell, metric, block) histograms of block sums
/// (indexed `(cell × metrics + metric) × blocks + block`): per block, the distribution over runs
/// of the runs' block means — n, mean with its 95% t-interval, median and quartiles (type 7).
pub fn curves_csv(experiment: &Experiment, histograms: &[BlockHistogram]) -> Result<Vec<u8>> {
    let layout = experiment.curve_layout();
    let metrics = experiment.curve_metrics();
    let mut header: Vec<&str> = vec!["cell_id"];
    header.extend(axis_columns());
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
            for b in 0..layout.blocks {
                let index = (cell.id * metrics.len() + m) * layout.blocks as usize + b as usize;
                let Some(s) = histograms[index].summary(layout.len_of(b), CURVE_CONFIDENCE) else {
                    continue;
                };
                let (first, last) = layout.episodes_of(b);
                let mut row = vec![cell.id.to_string()];
                row.extend(cell_fields(cell));
                row.extend([
                    metric.name().to_string(),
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
    let layout = experiment.curve_layout();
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
            for (b, &sum) in curves.get(m).into_iter().flatten().enumerate() {
                let b = b as u32;
                let (first, last) = layout.episodes_of(b);
                rows.push(vec![
                    record.run_id.to_string(),
                    record.cell_id.to_string(),
                    record.replicate.to_string(),
                    metric.name().to_string(),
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
