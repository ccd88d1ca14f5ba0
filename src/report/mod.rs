//! Reports: a [`ReportModel`] computed once from a sweep's spec, runs and curves, and renderers
//! that only format it — Markdown ([`markdown`]), CSV ([`tables`]), JSON ([`json`]) and SVG
//! ([`svg`]) — in the manner of criterion's report and hyperfine's exporters.
//!
//! `srl-sweep report DIR` rebuilds every file from `spec.toml`, `runs.csv` and `curves.csv`
//! alone, so merged shards and old sweeps get reports too.

pub mod analysis;
pub mod data;
pub mod json;
pub mod markdown;
pub mod metric;
pub mod model;
pub mod svg;
pub mod tables;
pub mod text;

pub use metric::Metric;
pub use model::ReportModel;

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::sweep::{Experiment, RunRecord, SweepDir};

use data::{CurveRow, read_curves, read_runs};

/// The inputs of a report, read from a sweep directory and checked against its spec.
#[derive(Debug)]
pub struct ReportInputs {
    /// The recorded experiment.
    pub experiment: Experiment,
    /// runs.csv.
    pub runs: Vec<RunRecord>,
    /// curves.csv.
    pub curves: Vec<CurveRow>,
}

/// Reads `dir`'s spec.toml, runs.csv and curves.csv.
pub fn load(dir: &SweepDir) -> Result<ReportInputs> {
    let experiment = dir.recorded_experiment()?;
    let runs_path = dir.file("runs.csv");
    let runs = read_runs(&runs_path)?;
    let curves = read_curves(&dir.file("curves.csv"))?;
    let cells = experiment.cells();
    if runs.len() as u64 != experiment.n_runs() {
        return Err(Error::Input(format!(
            "{}: has {} runs, the spec has {}; run or merge the sweep first",
            runs_path.display(),
            runs.len(),
            experiment.n_runs()
        )));
    }
    if let Some(bad) = runs.iter().find(|r| r.cell_id >= cells.len()) {
        return Err(Error::Input(format!(
            "{}: run {} names cell {}, the spec has {}",
            runs_path.display(),
            bad.run_id,
            bad.cell_id,
            cells.len()
        )));
    }
    Ok(ReportInputs {
        experiment,
        runs,
        curves,
    })
}

/// Renders `model` and writes summary.csv, comparisons.csv, report.json, report.md and
/// figures/ into `dir`, each file atomically.
pub fn write(dir: &SweepDir, model: &ReportModel) -> Result<()> {
    let figures_dir = dir.file("figures");
    std::fs::create_dir_all(&figures_dir)
        .map_err(|e| Error::io(format!("creating {}", figures_dir.display()), e))?;
    for figure in &model.figures {
        let svg = svg::svg(&figure.chart)?;
        write_atomic(&figures_dir.join(&figure.file), svg.as_bytes())?;
    }
    write_atomic(&dir.file("summary.csv"), &tables::summary_csv(model)?)?;
    write_atomic(
        &dir.file("comparisons.csv"),
        &tables::comparisons_csv(model)?,
    )?;
    let mut json = serde_json::to_string_pretty(&json::render(model)).expect("serialisable");
    json.push('\n');
    write_atomic(&dir.file("report.json"), json.as_bytes())?;
    write_atomic(&dir.file("report.md"), markdown::render(model).as_bytes())
}
