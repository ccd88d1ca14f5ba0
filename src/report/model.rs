//! The report model: every number, sentence, warning and figure of a report, computed once from
//! the experiment, its runs and its curves, in parts — the numbers ([`super::analysis`]), the
//! findings as data ([`super::findings`]), the figures ([`super::figures`], in the chart
//! vocabulary of [`crate::chart`]) and the world's own parts. The renderers (Markdown, CSV,
//! JSON, SVG) only format what is here.

use crate::spec::{Spec, Task};
use crate::stats::bootstrap::BootstrapConfig;
use crate::sweep::Cell;
use crate::world::ReportParts;

pub use crate::chart::{
    AxisSeries, BandSeries, Chart, Distribution, Figure, LegendPlace, MapArrow, Placement,
};

use super::analysis::Analysis;
use super::sequential::SequentialPlan;
use super::text::percent;

/// Facts of the sweep a report states.
#[derive(Debug, Clone, PartialEq)]
pub struct Meta {
    /// The sweep's name.
    pub name: String,
    /// What was trained.
    pub task: Task,
    /// The spec hash.
    pub spec_hash: String,
    /// Master seed.
    pub master_seed: u64,
    /// Replicates per cell.
    pub replicates: u32,
    /// Training budget.
    pub episodes: u32,
    /// Runs in runs.csv.
    pub runs: usize,
    /// Environment steps over all runs.
    pub env_steps: u64,
    /// The bootstrap settings.
    pub bootstrap: BootstrapConfig,
    /// A draft report (fewer resamples than the spec asks for).
    pub draft: bool,
}

/// Everything a report shows.
#[derive(Debug, Clone)]
pub struct ReportModel {
    /// Facts of the sweep.
    pub meta: Meta,
    /// The spec as run.
    pub(super) spec: Spec,
    /// The cells.
    pub cells: Vec<Cell>,
    /// Every number.
    pub analysis: Analysis,
    /// The comparisons in words, in report order (by metric, then cell).
    pub findings: Vec<Finding>,
    /// Warnings about a cell's metric that are not about one comparison (censoring at the
    /// horizon), as (cell, metric name, text).
    pub notes: Vec<(usize, &'static str, String)>,
    /// The world's own parts: its tables, figures and entries of report.json.
    pub world: ReportParts,
    /// The figures, in report order.
    pub figures: Vec<Figure>,
    /// Sequential replication's plan, when the spec asks for it.
    pub sequential: Option<SequentialPlan>,
}

impl ReportModel {
    /// The spec as run.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The confidence level as a percentage ("95").
    pub fn percent(&self) -> String {
        percent(self.meta.bootstrap.confidence)
    }
}

/// Choices that change what a report shows, never how a number is computed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReportOptions {
    /// Also draw the learning curves and Kaplan–Meier curves of every supervised cell against
    /// its baseline (`--per-cell-figures`).
    pub per_cell_figures: bool,
    /// A draft: this many bootstrap resamples instead of the spec's (`--draft`), said at the
    /// top of the report.
    pub draft_resamples: Option<u32>,
}

/// A finding: one comparison in plain language, with what limits it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The metric or measure (by name).
    pub metric: &'static str,
    /// The supervised cell.
    pub cell_id: usize,
    /// Its baseline.
    pub baseline_id: usize,
    /// Who advised the supervised cell ("waypoints `paper` (f = 1)"): the sentence's subject.
    pub subject: Rich,
    /// The sentence after the subject, with its intervals.
    pub text: String,
    /// What a reader should keep in mind.
    pub warnings: Vec<String>,
}

/// Text with names in it (a waypoint set, a file): plain runs and code runs, so that each
/// renderer marks the names its own way.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rich(pub Vec<Span>);

/// One run of [`Rich`] text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Span {
    /// Prose.
    Plain(String),
    /// A name, as code.
    Code(String),
}

impl Rich {
    /// The rich text of a label in which names are between backticks.
    pub fn parse(text: &str) -> Rich {
        Rich(
            text.split('`')
                .enumerate()
                .filter(|(_, part)| !part.is_empty())
                .map(|(i, part)| {
                    if i % 2 == 1 {
                        Span::Code(part.to_string())
                    } else {
                        Span::Plain(part.to_string())
                    }
                })
                .collect(),
        )
    }

    /// As Markdown: names in backticks.
    pub fn markdown(&self) -> String {
        self.0
            .iter()
            .map(|s| match s {
                Span::Plain(t) => t.clone(),
                Span::Code(t) => format!("`{t}`"),
            })
            .collect()
    }

    /// As plain text.
    pub fn plain(&self) -> String {
        self.0
            .iter()
            .map(|s| match s {
                Span::Plain(t) | Span::Code(t) => t.as_str(),
            })
            .collect()
    }
}

impl Finding {
    /// The whole sentence in Markdown: the subject in bold, then the text.
    pub fn markdown(&self) -> String {
        format!("**{}**, {}", self.subject.markdown(), self.text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_become_rich_text_and_back() {
        let r = Rich::parse("waypoints `paper` (f = 1)");
        assert_eq!(
            r.0,
            [
                Span::Plain("waypoints ".into()),
                Span::Code("paper".into()),
                Span::Plain(" (f = 1)".into())
            ]
        );
        assert_eq!(r.markdown(), "waypoints `paper` (f = 1)");
        assert_eq!(r.plain(), "waypoints paper (f = 1)");
        assert_eq!(
            Rich::parse("LQ advice (f = 1)").plain(),
            "LQ advice (f = 1)"
        );
    }
}
