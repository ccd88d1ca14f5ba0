//! Reading a sweep's `runs.csv` and `curves.csv` back (the report needs nothing else but the
//! recorded spec), with positioned errors.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::named::Named;
use crate::spec::{Axis, Task};
use crate::sweep::outputs::runs_header;
use crate::sweep::{Experiment, RunRecord};
use crate::world::{TraceInfo, TraceRow, Value};

/// The problem with one row of `experiment`'s runs.csv, if any: its identity (run, cell,
/// replicate, task, parameters, budget) against the spec's expansion, and its values against
/// their ranges. `record` is the row read; `fields` the row's text by column name.
fn check(
    experiment: &Experiment,
    record: &RunRecord,
    task: &str,
    converged: u8,
    field: &dyn Fn(&str) -> Option<String>,
) -> Option<String> {
    let spec = experiment.spec();
    if record.run_id >= experiment.id_space() {
        return Some(format!(
            "run_id: {} is outside this sweep's runs 0..{}",
            record.run_id,
            experiment.id_space()
        ));
    }
    let (cell, replicate) = experiment.locate(record.run_id);
    if record.cell_id != cell.id {
        return Some(format!(
            "cell_id: {}, but run {} belongs to cell {}",
            record.cell_id, record.run_id, cell.id
        ));
    }
    if record.replicate != replicate {
        return Some(format!(
            "replicate: {}, but run {} is replicate {replicate}",
            record.replicate, record.run_id
        ));
    }
    if task != spec.task.name() {
        return Some(format!(
            "task: {task:?}, the spec's is {:?}",
            spec.task.name()
        ));
    }
    for &axis in Axis::for_task(spec.task) {
        let value = field(axis.name()).unwrap_or_default();
        if value != cell.value_text(axis, spec.episodes) {
            return Some(format!(
                "{}: {value:?}, but cell {} has {:?}",
                axis.name(),
                cell.id,
                cell.value_text(axis, spec.episodes)
            ));
        }
    }
    if record.episodes != spec.episodes {
        return Some(format!(
            "episodes: {}, the spec's budget is {}",
            record.episodes, spec.episodes
        ));
    }
    if converged != u8::from(record.e_conv.is_some()) {
        return Some(format!(
            "converged: {converged}, but e_conv is {}",
            record
                .e_conv
                .map_or("empty (censored)".into(), |v| v.to_string())
        ));
    }
    for (name, v) in [("e_conv", record.e_conv), ("e_find", record.e_find)] {
        if let Some(v) = v
            && (v == 0 || v > record.episodes)
        {
            return Some(format!(
                "{name}: {v} is outside the budget 1..={}",
                record.episodes
            ));
        }
    }
    // Every optimal evaluation from e_conv on is one: the first optimal one comes no later.
    if spec.task == Task::GRIDWORLD {
        match (record.e_find, record.e_conv) {
            (Some(f), Some(c)) if f > c => {
                return Some(format!("e_find: {f} is after e_conv {c}"));
            }
            (None, Some(c)) => {
                return Some(format!("e_find: empty, but e_conv is {c}"));
            }
            _ => {}
        }
    }
    None
}

/// Parses one row of runs.csv (its fields by column name) into a record of `experiment`'s
/// world, or the column that does not parse.
fn parse_row(
    experiment: &Experiment,
    field: &dyn Fn(&str) -> Option<String>,
) -> std::result::Result<(RunRecord, String, u8), String> {
    let get = |name: &str| field(name).ok_or_else(|| format!("{name}: missing"));
    let int = |name: &str| -> std::result::Result<u64, String> {
        let text = get(name)?;
        text.parse::<u64>()
            .map_err(|e| format!("{name}: {text:?}: {e}"))
    };
    let small = |name: &str| -> std::result::Result<u32, String> {
        let v = int(name)?;
        u32::try_from(v).map_err(|_| format!("{name}: {v} is out of range"))
    };
    let event = |name: &str| -> std::result::Result<Option<u32>, String> {
        let text = get(name)?;
        if text.is_empty() {
            return Ok(None);
        }
        text.parse::<u32>()
            .map(Some)
            .map_err(|e| format!("{name}: {text:?}: {e}"))
    };
    let mut values = Vec::with_capacity(experiment.columns().len());
    for c in experiment.columns() {
        let text = get(c.name)?;
        values.push(Value::parse(c.kind, &text).map_err(|e| format!("{}: {e}", c.name))?);
    }
    let converged = int("converged")?;
    let record = RunRecord {
        run_id: int("run_id")?,
        cell_id: int("cell_id")? as usize,
        replicate: small("replicate")?,
        seed: int("seed")?,
        episodes: small("episodes")?,
        e_conv: event("e_conv")?,
        e_find: event("e_find")?,
        total_steps: int("total_steps")?,
        values,
    };
    Ok((record, get("task")?, converged.min(255) as u8))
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
    /// Whether this row is of the curve called `name`.
    pub fn is(&self, name: &str) -> bool {
        self.metric == name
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
    let position: std::collections::HashMap<&str, usize> =
        header.iter().enumerate().map(|(i, h)| (h, i)).collect();
    for row in reader.records() {
        let row = row.map_err(|e| {
            let line = e.position().map_or(1, |p| p.line());
            Error::Input(format!("{shown}:{line}: {e}"))
        })?;
        let line = row.position().map_or(1, |p| p.line());
        let field = |name: &str| {
            position
                .get(name)
                .and_then(|&i| row.get(i))
                .map(String::from)
        };
        let (record, task, converged) = parse_row(experiment, &field)
            .map_err(|e| Error::Input(format!("{shown}:{line}: {e}")))?;
        if let Some(problem) = check(experiment, &record, &task, converged, &field) {
            return Err(Error::Input(format!("{shown}:{line}: {problem}")));
        }
        let id = record.run_id;
        if present(&seen, id) {
            return Err(Error::Input(format!(
                "{shown}:{line}: run_id: run {id} appears twice"
            )));
        }
        seen[(id / 64) as usize] |= 1 << (id % 64);
        records.push(record);
    }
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

/// Reads the world's trace file at `path` (`trace` names its series); an empty list when
/// there is none.
pub fn read_trace(path: &Path, trace: &TraceInfo) -> Result<Vec<TraceRow>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let [a, b] = trace.series;
    let names: Vec<String> = [a, b]
        .iter()
        .flat_map(|s| ["median", "q1", "q3"].map(|q| format!("{s}_{q}")))
        .collect();
    let mut columns: Vec<&str> = vec!["cell_id", "step", "t", "alive"];
    columns.extend(names.iter().map(String::as_str));
    let mut rows = Vec::new();
    let shown = path.display();
    let mut reader = csv::Reader::from_path(path)
        .map_err(|e| Error::Input(format!("{shown}: cannot read: {e}")))?;
    let header = reader
        .headers()
        .map_err(|e| Error::Input(format!("{shown}:1: {e}")))?
        .clone();
    let at = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::Input(format!("{shown}:1: missing column `{name}`")))
    };
    let index: Vec<usize> = columns.iter().map(|c| at(c)).collect::<Result<_>>()?;
    for row in reader.records() {
        let row = row.map_err(|e| {
            let line = e.position().map_or(1, |p| p.line());
            Error::Input(format!("{shown}:{line}: {e}"))
        })?;
        let line = row.position().map_or(1, |p| p.line());
        let number = |k: usize| -> Result<f64> {
            let text = row.get(index[k]).unwrap_or_default();
            text.parse::<f64>()
                .map_err(|e| Error::Input(format!("{shown}:{line}: {}: {text:?}: {e}", columns[k])))
        };
        rows.push(TraceRow {
            cell_id: number(0)? as usize,
            step: number(1)? as u32,
            t: number(2)?,
            alive: number(3)? as u64,
            first: [number(4)?, number(5)?, number(6)?],
            second: [number(7)?, number(8)?, number(9)?],
        });
    }
    Ok(rows)
}
