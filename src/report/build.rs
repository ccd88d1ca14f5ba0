//! Building a [`ReportModel`]: the numbers first, then the world's parts, the findings and the
//! figures, each of which reads only what came before it.

use std::sync::atomic::AtomicBool;

use crate::spec::canonical;
use crate::stats::bootstrap::BootstrapConfig;
use crate::sweep::{Experiment, RunRecord};
use crate::world::{ReportInput, TraceRow};

use super::analysis::analyse;
use super::data::CurveRow;
use super::figures::figures;
use super::findings::{findings, horizon_notes};
use super::model::{Meta, ReportModel, ReportOptions};
use super::sequential;
use super::text::percent;

impl ReportModel {
    /// Computes the report of `experiment` from its runs, curves and the rows of its world's
    /// trace file; `None` when `stop` was set before it finished.
    pub fn build(
        experiment: &Experiment,
        runs: &[RunRecord],
        curves: &[CurveRow],
        trace: &[TraceRow],
        options: &ReportOptions,
        stop: &AtomicBool,
    ) -> Option<Self> {
        let spec = experiment.spec();
        let cells = experiment.cells().to_vec();
        let bootstrap = BootstrapConfig {
            resamples: options
                .draft_resamples
                .unwrap_or(spec.report.bootstrap_resamples),
            confidence: spec.report.confidence,
            seed: spec.report.bootstrap_seed,
        };
        let analysis = analyse(experiment, runs, &bootstrap, spec.report.aa_splits, stop)?;
        let meta = Meta {
            name: spec.name.clone(),
            task: spec.task,
            spec_hash: canonical::hash(spec),
            master_seed: spec.seed,
            replicates: spec.replicates,
            episodes: spec.episodes,
            runs: runs.len(),
            env_steps: runs.iter().map(|r| r.total_steps).sum(),
            bootstrap,
            draft: options.draft_resamples.is_some(),
        };
        let pct = percent(bootstrap.confidence);
        let world = experiment.world().report(&ReportInput {
            runs: &experiment.runs(),
            records: runs,
            trace,
            percent: &pct,
        });
        let mut model = ReportModel {
            findings: Vec::new(),
            notes: horizon_notes(&analysis),
            meta,
            spec: spec.clone(),
            cells,
            analysis,
            world,
            figures: Vec::new(),
            sequential: sequential::plan(experiment, runs, &bootstrap),
        };
        model.findings = findings(&model, experiment.world());
        model.figures = figures(experiment, &model, curves, &model.world, options);
        Some(model)
    }
}
