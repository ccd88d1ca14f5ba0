//! Reports: a [`ReportModel`] computed once from a sweep's spec, runs and curves, and renderers
//! that only format it — Markdown ([`markdown`]), HTML ([`html`], from the Markdown), CSV
//! ([`tables`]), JSON ([`json`]) and SVG ([`svg`]) — in the manner of criterion's report and hyperfine's exporters.
//!
//! `srl-sweep report DIR` rebuilds every file from `spec.toml`, `runs.csv` and `curves.csv`
//! alone, so merged shards and old sweeps get reports too.

pub mod analysis;
pub mod between;
mod build;
pub mod data;
pub mod figures;
pub mod findings;
pub mod html;
pub mod interval;
pub mod json;
pub mod markdown;
pub mod metric;
pub mod model;
pub mod sequential;
pub mod svg;
pub mod tables;
pub mod text;
pub mod values;

pub use metric::{Measure, Metric};
pub use model::{ReportModel, ReportOptions};

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::sweep::{Experiment, RunRecord, SweepDir};

use crate::world::{TraceRow, Worlds};
use data::{CurveRow, read_curves, read_runs, read_trace};

/// The inputs of a report, read from a sweep directory and checked against its spec.
#[derive(Debug)]
pub struct ReportInputs {
    /// The recorded experiment.
    pub experiment: Experiment,
    /// runs.csv.
    pub runs: Vec<RunRecord>,
    /// curves.csv.
    pub curves: Vec<CurveRow>,
    /// The world's trace file (the cart-pole's impulse.csv), if it has one.
    pub trace: Vec<TraceRow>,
}

/// Reads `dir`'s spec.toml (of a task of one of `worlds`), runs.csv, curves.csv and the
/// world's trace file.
pub fn load(dir: &SweepDir, worlds: &Worlds) -> Result<ReportInputs> {
    let experiment = dir.recorded_experiment(worlds)?;
    let runs = read_runs(&dir.file("runs.csv"), &experiment)?;
    let cfg = analysis::bootstrap_config(experiment.spec());
    if let Some(second) = sequential::plan(&experiment, &runs, &cfg) {
        for cell in experiment.cells() {
            let present = runs.iter().filter(|r| r.cell_id == cell.id).count() as u32;
            let planned = second.plan.replicates(cell.id);
            if present != planned {
                return Err(Error::Input(format!(
                    "{}: cell {} has {present} replicates, but sequential replication plans {planned}{} from its batches; run the sweep again with --resume",
                    dir.file("runs.csv").display(),
                    cell.id,
                    if second.complete { "" } else { " or more" }
                )));
            }
        }
    }
    let curves = read_curves(&dir.file("curves.csv"))?;
    let trace = match experiment.world().trace() {
        Some(info) => read_trace(&dir.file(info.file), &info)?,
        None => Vec::new(),
    };
    Ok(ReportInputs {
        experiment,
        runs,
        curves,
        trace,
    })
}

/// Renders `model` and writes summary.csv, comparisons.csv, report.json, report.md and
/// figures/ into `dir`, each file atomically and recorded in the directory's inventory.
pub fn write(dir: &SweepDir, model: &ReportModel) -> Result<()> {
    let figures_dir = dir.file("figures");
    std::fs::create_dir_all(&figures_dir)
        .map_err(|e| Error::io(format!("creating {}", figures_dir.display()), e))?;
    let write = |name: &str, bytes: &[u8]| -> Result<()> {
        dir.own(name)?;
        write_atomic(&dir.file(name), bytes)
    };
    let mut drawn = std::collections::BTreeMap::new();
    for figure in &model.figures {
        let svg = svg::svg(&figure.chart)?;
        write(&format!("figures/{}", figure.file), svg.as_bytes())?;
        drawn.insert(figure.file.clone(), svg);
    }
    // Figures an earlier report drew and this one does not (another version, other flags) go:
    // only files srl recorded as its own.
    for old in dir.inventory() {
        if let Some(name) = old.strip_prefix("figures/")
            && !drawn.contains_key(name)
        {
            match std::fs::remove_file(dir.file(&old)) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    return Err(Error::io(
                        format!("removing {}", dir.file(&old).display()),
                        e,
                    ));
                }
            }
        }
    }
    write("summary.csv", &tables::summary_csv(model)?)?;
    write("summary_long.csv", &tables::summary_long_csv(model)?)?;
    write("comparisons.csv", &tables::comparisons_csv(model)?)?;
    let mut json = serde_json::to_string_pretty(&json::render(model)).expect("serialisable");
    json.push('\n');
    write("report.json", json.as_bytes())?;
    let md = markdown::render(model);
    let title = format!("srl report: {}", model.meta.name);
    write("report.html", html::render(&title, &md, &drawn).as_bytes())?;
    write("report.md", md.as_bytes())
}
