//! The sweep's files: the append-only ledger, `runs.csv`, `curves.csv` and the long-format
//! per-run curves. Everything is written in run order from sorted records, so the bytes never
//! depend on thread count, shards or resumes.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::stats::{quantile, t_interval};

use super::cell::{Cell, Experiment, RunRecord};
use super::curve::CurveLayout;

/// One line of the ledger: a finished run's metrics and its block-mean curves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LedgerEntry {
    /// The metrics.
    pub record: RunRecord,
    /// One block-mean curve per curve metric.
    pub curves: Vec<Vec<f64>>,
}

impl LedgerEntry {
    /// The entry as one ledger line, newline included.
    pub fn to_line(&self) -> String {
        let mut line = serde_json::to_string(self).expect("a ledger entry serialises");
        line.push('\n');
        line
    }
}

/// What a ledger holds: its complete entries, and the byte length up to the last complete line
/// (a run killed mid-write leaves a partial line, which is ignored and cut off on resume).
#[derive(Debug, Default)]
pub struct Ledger {
    /// Entries by run id.
    pub entries: BTreeMap<u64, LedgerEntry>,
    /// Bytes of complete lines.
    pub complete_len: u64,
}

/// Reads a ledger; a missing file is an empty ledger.
pub fn read_ledger(path: &Path) -> Result<Ledger> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Ledger::default()),
        Err(e) => return Err(Error::io(format!("reading {}", path.display()), e)),
    };
    let complete = text.rfind('\n').map_or(0, |i| i + 1);
    let mut ledger = Ledger {
        entries: BTreeMap::new(),
        complete_len: complete as u64,
    };
    for (i, line) in text[..complete].lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let entry: LedgerEntry = serde_json::from_str(line).map_err(|e| {
            Error::Failed(format!(
                "{}:{}:{}: corrupt ledger line: {e}",
                path.display(),
                i + 1,
                e.column()
            ))
        })?;
        let id = entry.record.run_id;
        if let Some(previous) = ledger.entries.get(&id) {
            if previous != &entry {
                return Err(Error::Failed(format!(
                    "{}:{}: run {id} appears twice with different results",
                    path.display(),
                    i + 1
                )));
            }
        }
        ledger.entries.insert(id, entry);
    }
    Ok(ledger)
}

/// Appends ledger lines, one `write` call per run, so a finished run is on disk at once.
pub struct LedgerWriter {
    file: std::fs::File,
}

impl LedgerWriter {
    /// Opens `path` for appending after cutting it to `complete_len` bytes (dropping a partial
    /// last line).
    pub fn open(path: &Path, complete_len: u64) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(path)
            .map_err(|e| Error::io(format!("opening {}", path.display()), e))?;
        file.set_len(complete_len)
            .map_err(|e| Error::io(format!("truncating {}", path.display()), e))?;
        let mut file = file;
        use std::io::Seek;
        file.seek(std::io::SeekFrom::End(0))
            .map_err(|e| Error::io(format!("seeking {}", path.display()), e))?;
        Ok(LedgerWriter { file })
    }

    /// Appends one entry.
    pub fn append(&mut self, entry: &LedgerEntry) -> std::io::Result<()> {
        self.file.write_all(entry.to_line().as_bytes())
    }
}

fn opt(v: Option<u32>) -> String {
    v.map_or(String::new(), |n| n.to_string())
}

/// The swept values of a cell as CSV fields: epsilon, alpha, gamma, supervisor_fraction,
/// waypoints.
pub fn cell_fields(cell: &Cell) -> [String; 5] {
    [
        cell.epsilon.to_string(),
        cell.alpha.to_string(),
        cell.gamma.to_string(),
        cell.supervisor_fraction.to_string(),
        cell.waypoints.clone().unwrap_or_default(),
    ]
}

/// A CSV document in memory: the header, then the rows.
pub fn csv_bytes<H: AsRef<[u8]>>(
    header: &[H],
    rows: impl Iterator<Item = Vec<String>>,
) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let fail = |e: csv::Error| Error::Failed(format!("formatting CSV: {e}"));
    w.write_record(header).map_err(fail)?;
    for row in rows {
        w.write_record(&row).map_err(fail)?;
    }
    w.into_inner()
        .map_err(|e| Error::Failed(format!("formatting CSV: {e}")))
}

/// The bytes of `runs.csv` for `entries` (any order; written sorted by run id).
pub fn runs_csv(experiment: &Experiment, entries: &[&LedgerEntry]) -> Result<Vec<u8>> {
    let cartpole = experiment.spec().task.cartpole().is_some();
    let mut header = vec![
        "run_id",
        "cell_id",
        "task",
        "epsilon",
        "alpha",
        "gamma",
        "supervisor_fraction",
        "waypoints",
        "replicate",
        "seed",
        "episodes",
        "converged",
        "e_conv",
        "e_find",
        "total_steps",
    ];
    if cartpole {
        header.extend([
            "recovery_2deg",
            "recovery_5deg",
            "perturbation_failed",
            "final_steps_upright",
            "final_longest_upright",
        ]);
    }
    let mut sorted: Vec<&LedgerEntry> = entries.to_vec();
    sorted.sort_by_key(|e| e.record.run_id);
    let task = experiment.spec().task.name();
    let rows = sorted.into_iter().map(|e| {
        let r = &e.record;
        let cell = &experiment.cells()[r.cell_id];
        let mut row = vec![
            r.run_id.to_string(),
            r.cell_id.to_string(),
            task.to_string(),
        ];
        row.extend(cell_fields(cell));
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
    });
    csv_bytes(&header, rows)
}

/// The bytes of `curves.csv`: per cell, metric and episode block, the distribution over runs of
/// the runs' block means (n, mean with its 95% t-interval, median and quartiles, type 7).
pub fn curves_csv(experiment: &Experiment, entries: &[&LedgerEntry]) -> Result<Vec<u8>> {
    let spec = experiment.spec();
    let layout = CurveLayout::new(spec.episodes, spec.curve_points);
    let metrics = experiment.curve_metrics();
    let mut by_cell: Vec<Vec<&LedgerEntry>> = vec![Vec::new(); experiment.cells().len()];
    for e in entries {
        by_cell[e.record.cell_id].push(e);
    }
    let header = [
        "cell_id",
        "epsilon",
        "alpha",
        "gamma",
        "supervisor_fraction",
        "waypoints",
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
    ];
    let mut rows = Vec::new();
    for (cell, runs) in experiment.cells().iter().zip(by_cell.iter_mut()) {
        runs.sort_by_key(|e| e.record.run_id);
        for (m, metric) in metrics.iter().enumerate() {
            for b in 0..layout.blocks {
                let mut values: Vec<f64> = runs
                    .iter()
                    .filter_map(|e| e.curves.get(m).and_then(|c| c.get(b as usize)).copied())
                    .collect();
                if values.is_empty() {
                    continue;
                }
                let est = t_interval(&values, 0.95);
                values.sort_by(f64::total_cmp);
                let (first, last) = layout.episodes_of(b);
                let mut row = vec![cell.id.to_string()];
                row.extend(cell_fields(cell));
                row.extend([
                    metric.to_string(),
                    b.to_string(),
                    first.to_string(),
                    last.to_string(),
                    values.len().to_string(),
                    num(est.point_estimate),
                    num(est.confidence_interval.lower_bound),
                    num(est.confidence_interval.upper_bound),
                    num(quantile(&values, 0.5)),
                    num(quantile(&values, 0.25)),
                    num(quantile(&values, 0.75)),
                ]);
                rows.push(row);
            }
        }
    }
    csv_bytes(&header, rows.into_iter())
}

/// The bytes of `curves_runs.csv` (`--save-curves`): every run's block means in long format.
pub fn curves_runs_csv(experiment: &Experiment, entries: &[&LedgerEntry]) -> Result<Vec<u8>> {
    let spec = experiment.spec();
    let layout = CurveLayout::new(spec.episodes, spec.curve_points);
    let metrics = experiment.curve_metrics();
    let mut sorted: Vec<&LedgerEntry> = entries.to_vec();
    sorted.sort_by_key(|e| e.record.run_id);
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
    for e in sorted {
        for (m, metric) in metrics.iter().enumerate() {
            for (b, v) in e.curves.get(m).into_iter().flatten().enumerate() {
                let (first, last) = layout.episodes_of(b as u32);
                rows.push(vec![
                    e.record.run_id.to_string(),
                    e.record.cell_id.to_string(),
                    e.record.replicate.to_string(),
                    metric.to_string(),
                    b.to_string(),
                    first.to_string(),
                    last.to_string(),
                    num(*v),
                ]);
            }
        }
    }
    csv_bytes(&header, rows.into_iter())
}

/// A float as CSV text: shortest round-trip form, empty for NaN.
pub fn num(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        v.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::cell::RunRecord;

    fn entry(run_id: u64) -> LedgerEntry {
        LedgerEntry {
            record: RunRecord {
                run_id,
                cell_id: 0,
                replicate: run_id as u32,
                seed: 7,
                episodes: 10,
                e_conv: Some(4),
                e_find: None,
                total_steps: 99,
                cartpole: None,
            },
            curves: vec![vec![1.5, 0.1 + 0.2]],
        }
    }

    #[test]
    fn a_partial_last_line_is_ignored_and_cut_before_appending() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ledger.jsonl");
        let whole = entry(0).to_line();
        let partial = &entry(1).to_line()[..20];
        std::fs::write(&path, format!("{whole}{partial}")).unwrap();
        let ledger = read_ledger(&path).unwrap();
        assert_eq!(ledger.entries.len(), 1);
        assert_eq!(ledger.complete_len, whole.len() as u64);
        let mut writer = LedgerWriter::open(&path, ledger.complete_len).unwrap();
        writer.append(&entry(2)).unwrap();
        drop(writer);
        let again = read_ledger(&path).unwrap();
        assert_eq!(
            again.entries.keys().copied().collect::<Vec<_>>(),
            vec![0, 2]
        );
        // Floats survive the round trip exactly.
        assert_eq!(again.entries[&0], entry(0));
    }

    #[test]
    fn a_corrupt_complete_line_is_an_error_with_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ledger.jsonl");
        std::fs::write(&path, format!("{}not json\n", entry(0).to_line())).unwrap();
        let err = read_ledger(&path).unwrap_err().to_string();
        assert!(err.contains("ledger.jsonl:2:"), "{err}");
    }
}
