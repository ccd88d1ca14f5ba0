//! Reading a sweep's `runs.csv` and `curves.csv` back (the report needs nothing else but the
//! recorded spec), with positioned errors.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::named::Named;
use crate::spec::{Axis, Task};
use crate::sweep::outputs::runs_header;
use crate::sweep::{CartPoleRecord, CurveMetric, Experiment, RunRecord};

/// One row of `runs.csv` as written (the columns of the task's axes and metrics).
#[derive(Debug, Deserialize)]
struct RunRow {
    run_id: u64,
    cell_id: usize,
    task: String,
    epsilon: String,
    alpha: String,
    gamma: String,
    supervisor_fraction: String,
    #[serde(default)]
    advice_episodes: Option<String>,
    #[serde(default)]
    waypoints: Option<String>,
    #[serde(default)]
    boxes: Option<String>,
    replicate: u32,
    seed: u64,
    episodes: u32,
    converged: u8,
    e_conv: Option<u32>,
    e_find: Option<u32>,
    total_steps: u64,
    #[serde(default)]
    auc: Option<f64>,
    #[serde(default)]
    final_score: Option<f64>,
    #[serde(default)]
    balance_steps: Option<f64>,
    #[serde(default)]
    impulse_failed: Option<u8>,
    #[serde(default)]
    catch_steps: Option<u32>,
    #[serde(default)]
    recovery_2deg: Option<u32>,
    #[serde(default)]
    recovery_5deg: Option<u32>,
    #[serde(default)]
    tolerance_pos: Option<u32>,
    #[serde(default)]
    tolerance_neg: Option<u32>,
    #[serde(default)]
    swingup_steps_upright: Option<u32>,
    #[serde(default)]
    entry_lq_command: Option<f64>,
}

impl RunRow {
    /// The problem with this row of `experiment`'s runs.csv, if any.
    fn check(&self, experiment: &Experiment) -> Option<String> {
        let spec = experiment.spec();
        if self.run_id >= experiment.id_space() {
            return Some(format!(
                "run_id: {} is outside this sweep's runs 0..{}",
                self.run_id,
                experiment.id_space()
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
        let empty = String::new();
        for &axis in Axis::for_task(spec.task) {
            let value = match axis {
                Axis::Epsilon => &self.epsilon,
                Axis::Alpha => &self.alpha,
                Axis::Gamma => &self.gamma,
                Axis::SupervisorFraction => &self.supervisor_fraction,
                Axis::AdviceEpisodes => self.advice_episodes.as_ref().unwrap_or(&empty),
                Axis::Waypoints => self.waypoints.as_ref().unwrap_or(&empty),
                Axis::Boxes => self.boxes.as_ref().unwrap_or(&empty),
            };
            if *value != cell.value_text(axis, spec.episodes) {
                return Some(format!(
                    "{}: {value:?}, but cell {} has {:?}",
                    axis.name(),
                    cell.id,
                    cell.value_text(axis, spec.episodes)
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
        if spec.task.cartpole().is_some() != self.impulse_failed.is_some() {
            return Some("impulse_failed: the cart-pole columns do not match the task".into());
        }
        None
    }

    fn into_record(self) -> RunRecord {
        let cartpole = self.impulse_failed.map(|failed| CartPoleRecord {
            auc: self.auc.unwrap_or(f64::NAN),
            final_score: self.final_score.unwrap_or(f64::NAN),
            balance_steps: self.balance_steps.unwrap_or(f64::NAN),
            impulse_failed: failed == 1,
            catch_steps: self.catch_steps,
            recovery_2deg: self.recovery_2deg,
            recovery_5deg: self.recovery_5deg,
            tolerance_pos: self.tolerance_pos.unwrap_or(0),
            tolerance_neg: self.tolerance_neg.unwrap_or(0),
            swingup_steps_upright: self.swingup_steps_upright.unwrap_or(0),
            entry_lq_command: self.entry_lq_command,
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
    let mut rows = Vec::new();
    each_csv_row(path, columns, |line, row| {
        rows.push((line, row));
        Ok(())
    })?;
    Ok(rows)
}

/// Reads a CSV file row by row, handing each row with its line number to `visit`: nothing is
/// held but the row in hand.
fn each_csv_row<T: serde::de::DeserializeOwned>(
    path: &Path,
    columns: &[&str],
    mut visit: impl FnMut(u64, T) -> Result<()>,
) -> Result<()> {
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
        visit(line, row)?;
    }
    Ok(())
}

/// Reads `runs.csv` and checks every row against `experiment`: columns present, run ids
/// complete and unique, cells and parameters matching the spec, `converged` consistent with
/// `e_conv`, values within the budget. A problem is reported at its line (exit code 2).
pub fn read_runs(path: &Path, experiment: &Experiment) -> Result<Vec<RunRecord>> {
    let shown = path.display();
    let columns = runs_header(experiment);
    let n = experiment.id_space() as usize;
    // A bit per possible run id, and the records as they come (runs.csv is in run-id order).
    let mut seen = vec![0u64; n.div_ceil(64)];
    let mut records: Vec<RunRecord> = Vec::new();
    let present = |seen: &[u64], id: u64| seen[(id / 64) as usize] & (1 << (id % 64)) != 0;
    each_csv_row::<RunRow>(path, &columns, |line, row| {
        if let Some(problem) = row.check(experiment) {
            return Err(Error::Input(format!("{shown}:{line}: {problem}")));
        }
        let id = row.run_id;
        if present(&seen, id) {
            return Err(Error::Input(format!(
                "{shown}:{line}: run_id: run {id} appears twice"
            )));
        }
        seen[(id / 64) as usize] |= 1 << (id % 64);
        records.push(row.into_record());
        Ok(())
    })?;
    if !records.is_sorted_by_key(|r| r.run_id) {
        records.sort_unstable_by_key(|r| r.run_id);
    }
    // Every cell holds replicates 0..k with no gap: k = replicates, or under sequential
    // replication at least the pilot's.
    let spec = experiment.spec();
    for cell in experiment.cells() {
        let has = |r: u32| present(&seen, experiment.run_id(cell, r));
        let count = (0..experiment.width()).take_while(|&r| has(r)).count() as u32;
        if let Some(r) = (count..experiment.width()).find(|&r| has(r)) {
            return Err(Error::Input(format!(
                "{shown}: cell {} has replicate {r} but not replicate {count}; run or merge the sweep first",
                cell.id
            )));
        }
        let too_few = count < spec.replicates;
        let too_many = spec.sequential.is_none() && count > spec.replicates;
        if too_few || too_many {
            return Err(Error::Input(format!(
                "{shown}: cell {} has {count} of the spec's {} replicates ({} runs in all); run or merge the sweep first",
                cell.id,
                spec.replicates,
                records.len()
            )));
        }
    }
    Ok(records)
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

/// One row of `impulse.csv`: a cell's θ and x after the impulse at one step, over its runs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ImpulseRow {
    /// Cell id.
    pub cell_id: usize,
    /// Step after the impulse.
    pub step: u32,
    /// Time (s).
    pub t: f64,
    /// Runs not failed by this step.
    pub alive: u64,
    /// Median θ (degrees).
    pub theta_median: f64,
    /// First quartile of θ.
    pub theta_q1: f64,
    /// Third quartile of θ.
    pub theta_q3: f64,
    /// Median x (m).
    pub x_median: f64,
    /// First quartile of x.
    pub x_q1: f64,
    /// Third quartile of x.
    pub x_q3: f64,
}

/// Reads `impulse.csv` (cart-pole sweeps); an empty list when there is none.
pub fn read_impulse(path: &Path) -> Result<Vec<ImpulseRow>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    Ok(read_csv(path, &["cell_id", "step", "t", "alive"])?
        .into_iter()
        .map(|(_, r)| r)
        .collect())
}
