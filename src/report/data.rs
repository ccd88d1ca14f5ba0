//! Reading a sweep's `runs.csv` and `curves.csv` back (the report needs nothing else but the
//! recorded spec), with positioned errors.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::named::Named;
use crate::spec::{Axis, Task};
use crate::sweep::outputs::runs_header;
use crate::sweep::{CartPoleRecord, CurveMetric, Experiment, RunRecord};

/// One row of `runs.csv` as written (cart-pole columns absent for the grid world).
#[derive(Debug, Deserialize)]
struct RunRow {
    run_id: u64,
    cell_id: usize,
    task: String,
    epsilon: String,
    alpha: String,
    gamma: String,
    supervisor_fraction: String,
    waypoints: String,
    replicate: u32,
    seed: u64,
    episodes: u32,
    converged: u8,
    e_conv: Option<u32>,
    e_find: Option<u32>,
    total_steps: u64,
    #[serde(default)]
    recovery_2deg: Option<u32>,
    #[serde(default)]
    recovery_5deg: Option<u32>,
    #[serde(default)]
    perturbation_failed: Option<u8>,
    #[serde(default)]
    final_steps_upright: Option<u32>,
    #[serde(default)]
    final_longest_upright: Option<u32>,
}

impl RunRow {
    /// The problem with this row of `experiment`'s runs.csv, if any.
    fn check(&self, experiment: &Experiment) -> Option<String> {
        let spec = experiment.spec();
        if self.run_id >= experiment.n_runs() {
            return Some(format!(
                "run_id: {} is outside this sweep's runs 0..{}",
                self.run_id,
                experiment.n_runs()
            ));
        }
        let (cell, replicate) = experiment.locate(self.run_id);
        if self.cell_id != cell.id {
            return Some(format!(
                "cell_id: {}, but run {} belongs to cell {}",
                self.cell_id, self.run_id, cell.id
            ));
        }
        if self.replicate != replicate {
            return Some(format!(
                "replicate: {}, but run {} is replicate {replicate}",
                self.replicate, self.run_id
            ));
        }
        if self.task != spec.task.name() {
            return Some(format!(
                "task: {:?}, the spec's is {:?}",
                self.task,
                spec.task.name()
            ));
        }
        let fields = [
            (Axis::Epsilon, &self.epsilon),
            (Axis::Alpha, &self.alpha),
            (Axis::Gamma, &self.gamma),
            (Axis::SupervisorFraction, &self.supervisor_fraction),
            (Axis::Waypoints, &self.waypoints),
        ];
        for (axis, value) in fields {
            if *value != cell.value_text(axis) {
                return Some(format!(
                    "{}: {value:?}, but cell {} has {:?}",
                    axis.name(),
                    cell.id,
                    cell.value_text(axis)
                ));
            }
        }
        if self.episodes != spec.episodes {
            return Some(format!(
                "episodes: {}, the spec's budget is {}",
                self.episodes, spec.episodes
            ));
        }
        if self.converged != u8::from(self.e_conv.is_some()) {
            return Some(format!(
                "converged: {}, but e_conv is {}",
                self.converged,
                self.e_conv
                    .map_or("empty (censored)".into(), |v| v.to_string())
            ));
        }
        for (name, v) in [("e_conv", self.e_conv), ("e_find", self.e_find)] {
            if let Some(v) = v
                && (v == 0 || v > self.episodes)
            {
                return Some(format!(
                    "{name}: {v} is outside the budget 1..={}",
                    self.episodes
                ));
            }
        }
        if spec.task == Task::Gridworld {
            match (self.e_find, self.e_conv) {
                (Some(f), Some(c)) if f > c => {
                    return Some(format!("e_find: {f} is after e_conv {c}"));
                }
                (None, Some(c)) => {
                    return Some(format!("e_find: empty, but e_conv is {c}"));
                }
                _ => {}
            }
        }
        if spec.task.cartpole().is_some() != self.perturbation_failed.is_some() {
            return Some("perturbation_failed: the cart-pole columns do not match the task".into());
        }
        None
    }

    fn into_record(self) -> RunRecord {
        let cartpole = self.perturbation_failed.map(|failed| CartPoleRecord {
            recovery_2deg: self.recovery_2deg,
            recovery_5deg: self.recovery_5deg,
            perturbation_failed: failed == 1,
            final_steps_upright: self.final_steps_upright.unwrap_or(0),
            final_longest_upright: self.final_longest_upright.unwrap_or(0),
        });
        RunRecord {
            run_id: self.run_id,
            cell_id: self.cell_id,
            replicate: self.replicate,
            seed: self.seed,
            episodes: self.episodes,
            e_conv: self.e_conv,
            e_find: self.e_find,
            total_steps: self.total_steps,
            cartpole,
        }
    }
}

/// One row of `curves.csv`: a block of one cell's learning curve.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CurveRow {
    /// Cell id.
    pub cell_id: usize,
    /// Metric name.
    pub metric: String,
    /// Last episode of the block.
    pub episode_last: u32,
    /// Mean over runs.
    #[serde(deserialize_with = "float_or_nan")]
    pub mean: f64,
    /// Lower end of the mean's 95% interval.
    #[serde(deserialize_with = "float_or_nan")]
    pub mean_lo: f64,
    /// Upper end.
    #[serde(deserialize_with = "float_or_nan")]
    pub mean_hi: f64,
    /// Median over runs.
    #[serde(deserialize_with = "float_or_nan")]
    pub median: f64,
}

impl CurveRow {
    /// Whether this row is of `metric`.
    pub fn is(&self, metric: CurveMetric) -> bool {
        CurveMetric::parse(&self.metric) == Some(metric)
    }
}

fn float_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn read_csv<T: serde::de::DeserializeOwned>(
    path: &Path,
    columns: &[&str],
) -> Result<Vec<(u64, T)>> {
    let shown = path.display();
    let mut reader = csv::Reader::from_path(path)
        .map_err(|e| Error::Input(format!("{shown}: cannot read: {e}")))?;
    let header = reader
        .headers()
        .map_err(|e| Error::Input(format!("{shown}:1: {e}")))?
        .clone();
    if let Some(missing) = columns.iter().find(|c| !header.iter().any(|h| h == **c)) {
        return Err(Error::Input(format!(
            "{shown}:1: missing column `{missing}`"
        )));
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(1, |p| p.line());
            Error::Input(format!("{shown}:{line}: {e}"))
        })?;
        let line = record.position().map_or(1, |p| p.line());
        let row: T = record.deserialize(Some(&header)).map_err(|e| {
            let detail = match e.kind() {
                csv::ErrorKind::Deserialize { err, .. } => {
                    let column = err
                        .field()
                        .and_then(|i| header.get(i as usize))
                        .map_or(String::new(), |name| format!("{name}: "));
                    format!("{column}{}", err.kind())
                }
                other => format!("{other:?}"),
            };
            Error::Input(format!("{shown}:{line}: {detail}"))
        })?;
        rows.push((line, row));
    }
    Ok(rows)
}

/// Reads `runs.csv` and checks every row against `experiment`: columns present, run ids
/// complete and unique, cells and parameters matching the spec, `converged` consistent with
/// `e_conv`, values within the budget. A problem is reported at its line (exit code 2).
pub fn read_runs(path: &Path, experiment: &Experiment) -> Result<Vec<RunRecord>> {
    let shown = path.display();
    let columns = runs_header(experiment);
    let rows = read_csv::<RunRow>(path, &columns)?;
    let n = experiment.n_runs() as usize;
    let mut records: Vec<Option<RunRecord>> = vec![None; n];
    for (line, row) in rows {
        if let Some(problem) = row.check(experiment) {
            return Err(Error::Input(format!("{shown}:{line}: {problem}")));
        }
        let id = row.run_id as usize;
        if records[id].is_some() {
            return Err(Error::Input(format!(
                "{shown}:{line}: run_id: run {id} appears twice"
            )));
        }
        records[id] = Some(row.into_record());
    }
    if let Some(missing) = records.iter().position(Option::is_none) {
        let present = records.iter().flatten().count();
        return Err(Error::Input(format!(
            "{shown}: has {present} of the spec's {n} runs (first missing: run {missing}); run or merge the sweep first"
        )));
    }
    Ok(records.into_iter().flatten().collect())
}

/// Reads `curves.csv`; a file with no rows is an error.
pub fn read_curves(path: &Path) -> Result<Vec<CurveRow>> {
    let rows: Vec<CurveRow> = read_csv(
        path,
        &[
            "cell_id",
            "metric",
            "episode_last",
            "mean",
            "mean_lo",
            "mean_hi",
            "median",
        ],
    )?
    .into_iter()
    .map(|(_, r)| r)
    .collect();
    if rows.is_empty() {
        return Err(Error::Input(format!(
            "{}: has no rows; run or merge the sweep first",
            path.display()
        )));
    }
    Ok(rows)
}
