//! Reading a sweep's `runs.csv` and `curves.csv` back (the report needs nothing else but the
//! recorded spec), with positioned errors.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::sweep::{CartPoleRecord, CurveMetric, RunRecord};

/// One row of `runs.csv` as written (cart-pole columns absent for the grid world).
#[derive(Debug, Deserialize)]
struct RunRow {
    run_id: u64,
    cell_id: usize,
    replicate: u32,
    seed: u64,
    episodes: u32,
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

fn read_csv<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let shown = path.display();
    let mut reader = csv::Reader::from_path(path)
        .map_err(|e| Error::Input(format!("{shown}: cannot read: {e}")))?;
    let mut rows = Vec::new();
    for row in reader.deserialize() {
        let row = row.map_err(|e| {
            let line = e.position().map_or(1, |p| p.line());
            let detail = match e.kind() {
                csv::ErrorKind::Deserialize { err, .. } => match err.field() {
                    Some(field) => format!("field {}: {}", field + 1, err.kind()),
                    None => err.kind().to_string(),
                },
                _ => e.to_string(),
            };
            Error::Input(format!("{shown}:{line}: {detail}"))
        })?;
        rows.push(row);
    }
    Ok(rows)
}

/// Reads `runs.csv`.
pub fn read_runs(path: &Path) -> Result<Vec<RunRecord>> {
    Ok(read_csv::<RunRow>(path)?
        .into_iter()
        .map(RunRow::into_record)
        .collect())
}

/// Reads `curves.csv`.
pub fn read_curves(path: &Path) -> Result<Vec<CurveRow>> {
    read_csv(path)
}
