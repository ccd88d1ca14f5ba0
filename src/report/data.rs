//! Reading a sweep's `runs.csv` and `curves.csv` back (the report needs nothing else but the
//! recorded spec), with positioned errors.

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Result};

/// One row of `runs.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    /// Run id.
    pub run_id: u64,
    /// Cell id.
    pub cell_id: usize,
    /// Replicate.
    pub replicate: u32,
    /// Episodes to convergence (`None` = censored at the budget).
    pub e_conv: Option<u32>,
    /// First optimal / successful evaluation (`None` = censored).
    pub e_find: Option<u32>,
    /// Training steps.
    pub total_steps: u64,
    /// Cart-pole: recovery steps at 2° (`None` = never).
    pub recovery_2deg: Option<u32>,
    /// Cart-pole: recovery steps at 5° (`None` = never).
    pub recovery_5deg: Option<u32>,
    /// Cart-pole: the impulse made the pole fall or the cart leave the track.
    pub perturbation_failed: Option<bool>,
    /// Cart-pole: longest run in U of the last evaluation.
    pub final_longest_upright: Option<u32>,
}

/// One row of `curves.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveRow {
    /// Cell id.
    pub cell_id: usize,
    /// Metric name.
    pub metric: String,
    /// Last episode of the block.
    pub episode_last: u32,
    /// Mean over runs.
    pub mean: f64,
    /// Lower end of the mean's 95% interval.
    pub mean_lo: f64,
    /// Upper end.
    pub mean_hi: f64,
    /// Median over runs.
    pub median: f64,
}

struct Table {
    path: String,
    header: HashMap<String, usize>,
    records: Vec<(u64, csv::StringRecord)>,
}

impl Table {
    fn read(path: &Path) -> Result<Table> {
        let shown = path.display().to_string();
        let mut reader = csv::Reader::from_path(path)
            .map_err(|e| Error::Input(format!("{shown}: cannot read: {e}")))?;
        let header = reader
            .headers()
            .map_err(|e| Error::Input(format!("{shown}:1:1: {e}")))?
            .iter()
            .enumerate()
            .map(|(i, h)| (h.to_string(), i))
            .collect();
        let mut records = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                Error::Input(format!("{shown}:{line}:1: {e}"))
            })?;
            let line = record.position().map_or(0, |p| p.line());
            records.push((line, record));
        }
        Ok(Table {
            path: shown,
            header,
            records,
        })
    }

    fn column(&self, name: &str) -> Result<usize> {
        self.header
            .get(name)
            .copied()
            .ok_or_else(|| Error::Input(format!("{}:1:1: missing column `{name}`", self.path)))
    }

    fn field<T: std::str::FromStr>(
        &self,
        line: u64,
        record: &csv::StringRecord,
        name: &str,
    ) -> Result<T> {
        let i = self.column(name)?;
        let text = record.get(i).unwrap_or("");
        text.parse::<T>().map_err(|_| {
            Error::Input(format!(
                "{}:{line}:{}: {name}: cannot read {text:?}",
                self.path,
                i + 1
            ))
        })
    }

    fn optional<T: std::str::FromStr>(
        &self,
        line: u64,
        record: &csv::StringRecord,
        name: &str,
    ) -> Result<Option<T>> {
        let Some(&i) = self.header.get(name) else {
            return Ok(None);
        };
        match record.get(i).unwrap_or("") {
            "" => Ok(None),
            _ => self.field(line, record, name).map(Some),
        }
    }
}

/// Reads `runs.csv`.
pub fn read_runs(path: &Path) -> Result<Vec<RunRow>> {
    let t = Table::read(path)?;
    t.records
        .iter()
        .map(|(line, r)| {
            let line = *line;
            Ok(RunRow {
                run_id: t.field(line, r, "run_id")?,
                cell_id: t.field(line, r, "cell_id")?,
                replicate: t.field(line, r, "replicate")?,
                e_conv: t.optional(line, r, "e_conv")?,
                e_find: t.optional(line, r, "e_find")?,
                total_steps: t.field(line, r, "total_steps")?,
                recovery_2deg: t.optional(line, r, "recovery_2deg")?,
                recovery_5deg: t.optional(line, r, "recovery_5deg")?,
                perturbation_failed: t
                    .optional::<u8>(line, r, "perturbation_failed")?
                    .map(|v| v == 1),
                final_longest_upright: t.optional(line, r, "final_longest_upright")?,
            })
        })
        .collect()
}

/// Reads `curves.csv`.
pub fn read_curves(path: &Path) -> Result<Vec<CurveRow>> {
    let t = Table::read(path)?;
    let float = |line: u64, r: &csv::StringRecord, name: &str| -> Result<f64> {
        Ok(t.optional::<f64>(line, r, name)?.unwrap_or(f64::NAN))
    };
    t.records
        .iter()
        .map(|(line, r)| {
            let line = *line;
            Ok(CurveRow {
                cell_id: t.field(line, r, "cell_id")?,
                metric: t.field(line, r, "metric")?,
                episode_last: t.field(line, r, "episode_last")?,
                mean: float(line, r, "mean")?,
                mean_lo: float(line, r, "mean_lo")?,
                mean_hi: float(line, r, "mean_hi")?,
                median: float(line, r, "median")?,
            })
        })
        .collect()
}
