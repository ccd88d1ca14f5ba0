//! Two sweeps side by side (`srl-sweep compare A B`): two code versions, two maps, two budgets.
//!
//! Cells are matched by their parameters (ε, α, γ, f, waypoints, advice episodes, boxes), never
//! by position; for each matched cell and time-to-event metric, B's runs are compared with A's
//! as independent samples exactly as a report compares a supervised cell with its baseline
//! (difference of Kaplan–Meier medians and of RMST with bootstrap intervals, P(B sooner), the
//! log-rank test, Holm over all rows). Where the budgets differ, both are restricted to the
//! shorter one: a run of the longer sweep that converged later counts as censored there.

use std::fmt::Write as _;

use crate::error::{Error, Result};
use crate::format::{csv_bytes, markdown_table, num};
use crate::named::Named;
use crate::seed::{mix, stable_key};
use crate::spec::Axis;
use crate::stats::bootstrap::BootstrapConfig;
use crate::stats::compare::holm;
use crate::sweep::Cell;

use super::ReportInputs;
use super::analysis::{
    Comparison, MetricSummary, bootstrap_config, cell_observations, compare, summarise,
};
use super::figures::axis_text;
use super::metric::Metric;
use super::tables::{caveat, p_value, triple};
use super::text::{fmt_p, interval};

/// A cell's parameters as one text: what matches a cell of A with a cell of B.
pub fn cell_parameters(cell: &Cell) -> String {
    Axis::ALL
        .iter()
        .map(|&a| format!("{}={}", a.name(), axis_text(cell, a)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// One metric of one matched cell.
#[derive(Debug, Clone)]
pub struct Row {
    /// The cell's parameters.
    pub parameters: String,
    /// Its id in A and in B.
    pub ids: (usize, usize),
    /// The metric.
    pub metric: Metric,
    /// The common horizon.
    pub horizon: f64,
    /// A's summary and B's, at the common horizon.
    pub summaries: (MetricSummary, MetricSummary),
    /// B against A (B in the "supervised" place: Δ = B − A).
    pub comparison: Comparison,
}

/// Sweep B against sweep A.
#[derive(Debug, Clone)]
pub struct SweepComparison {
    /// The two sweeps' names and spec hashes.
    pub names: (String, String),
    /// Their spec hashes.
    pub hashes: (String, String),
    /// The bootstrap settings used.
    pub bootstrap: BootstrapConfig,
    /// One row per matched cell and metric, Holm-adjusted over all of them.
    pub rows: Vec<Row>,
    /// Cells of A with no match in B, and of B with none in A (their parameters).
    pub unmatched: (Vec<String>, Vec<String>),
}

/// Compares sweep `b` with sweep `a`.
pub fn compare_sweeps(a: &ReportInputs, b: &ReportInputs) -> Result<SweepComparison> {
    let (sa, sb) = (a.experiment.spec(), b.experiment.spec());
    if sa.task != sb.task {
        return Err(Error::Input(format!(
            "the sweeps ran different tasks ({} and {}): nothing to compare",
            sa.task.name(),
            sb.task.name()
        )));
    }
    let (ca, cb) = (bootstrap_config(sa), bootstrap_config(sb));
    let bootstrap = BootstrapConfig {
        resamples: ca.resamples.max(cb.resamples),
        confidence: cb.confidence,
        seed: mix(mix(ca.seed, cb.seed), stable_key("compare")),
    };
    let key = |cells: &[Cell]| -> Vec<String> { cells.iter().map(cell_parameters).collect() };
    let (ka, kb) = (key(a.experiment.cells()), key(b.experiment.cells()));
    let mut rows = Vec::new();
    for (ia, pa) in ka.iter().enumerate() {
        let Some(ib) = kb.iter().position(|p| p == pa) else {
            continue;
        };
        for metric in Metric::of(&a.experiment) {
            let horizon = metric
                .horizon(&a.experiment)
                .min(metric.horizon(&b.experiment));
            let oa = cell_observations(&a.runs, ia, metric, horizon);
            let ob = cell_observations(&b.runs, ib, metric, horizon);
            let name = metric.name();
            let summaries = (
                summarise(&oa, horizon, &bootstrap, &format!("A;cell={ia};{name}")),
                summarise(&ob, horizon, &bootstrap, &format!("B;cell={ib};{name}")),
            );
            let comparison = compare((ib, ia), &ob, &oa, (metric, horizon), &bootstrap, None);
            rows.push(Row {
                parameters: pa.clone(),
                ids: (ia, ib),
                metric,
                horizon,
                summaries,
                comparison,
            });
        }
    }
    let adjusted = holm(
        &rows
            .iter()
            .map(|r| r.comparison.logrank_p)
            .collect::<Vec<_>>(),
    );
    for (row, p) in rows.iter_mut().zip(adjusted) {
        row.comparison.p_holm = p;
    }
    let unmatched_a = ka.iter().filter(|p| !kb.contains(p)).cloned().collect();
    let unmatched_b = kb.iter().filter(|p| !ka.contains(p)).cloned().collect();
    Ok(SweepComparison {
        names: (sa.name.clone(), sb.name.clone()),
        hashes: (
            crate::spec::canonical::hash(sa),
            crate::spec::canonical::hash(sb),
        ),
        bootstrap,
        rows,
        unmatched: (unmatched_a, unmatched_b),
    })
}

/// compare.csv: one row per matched cell and metric.
pub fn csv(c: &SweepComparison) -> Result<Vec<u8>> {
    let header = [
        "parameters",
        "cell_a",
        "cell_b",
        "metric",
        "horizon",
        "n_a",
        "n_b",
        "median_a",
        "median_a_lo",
        "median_a_hi",
        "median_b",
        "median_b_lo",
        "median_b_hi",
        "delta_median",
        "delta_median_lo",
        "delta_median_hi",
        "delta_median_caveat",
        "delta_rmst",
        "delta_rmst_lo",
        "delta_rmst_hi",
        "delta_rmst_caveat",
        "prob_b_sooner",
        "prob_b_sooner_lo",
        "prob_b_sooner_hi",
        "prob_b_sooner_caveat",
        "logrank_p",
        "p_holm",
    ];
    let rows = c.rows.iter().map(|r| {
        let k = &r.comparison;
        let mut row = vec![
            r.parameters.clone(),
            r.ids.0.to_string(),
            r.ids.1.to_string(),
            r.metric.name().to_string(),
            num(r.horizon),
            r.summaries.0.n.to_string(),
            r.summaries.1.n.to_string(),
        ];
        row.extend(triple(&r.summaries.0.km_median));
        row.extend(triple(&r.summaries.1.km_median));
        for i in [&k.delta_median, &k.delta_rmst, &k.prob_improvement] {
            row.extend(triple(i));
            row.push(caveat(i));
        }
        row.extend([p_value(k.logrank_p), p_value(k.p_holm)]);
        row
    });
    csv_bytes(&header, rows)
}

/// compare.md: what was compared, the table, the cells without a match, the method.
pub fn markdown(c: &SweepComparison) -> String {
    let mut s = String::new();
    let (a, b) = &c.names;
    let pct = super::text::percent(c.bootstrap.confidence);
    let _ = writeln!(s, "# srl comparison: {b} (B) against {a} (A)\n");
    let _ = writeln!(
        s,
        "- A: `{a}`, spec hash `{}`; B: `{b}`, spec hash `{}`",
        c.hashes.0, c.hashes.1
    );
    let _ = writeln!(
        s,
        "- cells matched by their parameters: {} metric rows; B = {} bootstrap resamples, seed {}, {pct}% intervals\n",
        c.rows.len(),
        c.bootstrap.resamples,
        c.bootstrap.seed
    );
    let header = [
        "cell (parameters)",
        "metric",
        "median A",
        "median B",
        "Δ median (B − A)",
        "Δ RMST (B − A)",
        "P(B sooner)",
        "log-rank p (Holm)",
    ];
    let rows: Vec<Vec<String>> = c
        .rows
        .iter()
        .map(|r| {
            let k = &r.comparison;
            vec![
                format!("`{}`", r.parameters),
                r.metric.name().to_string(),
                interval(&r.summaries.0.km_median, 0),
                interval(&r.summaries.1.km_median, 0),
                interval(&k.delta_median, 1),
                interval(&k.delta_rmst, 2),
                interval(&k.prob_improvement, 3),
                format!("{} ({})", fmt_p(k.logrank_p), fmt_p(k.p_holm)),
            ]
        })
        .collect();
    s.push_str(&markdown_table(&header, &rows));
    for (which, list) in [("A", &c.unmatched.0), ("B", &c.unmatched.1)] {
        if !list.is_empty() {
            let _ = writeln!(s, "\nCells of {which} with no match in the other sweep:\n");
            for p in list {
                let _ = writeln!(s, "- `{p}`");
            }
        }
    }
    let _ = writeln!(
        s,
        "\n## Method\n\nB's runs of a cell are compared with A's runs of the cell with the same parameters as independent samples, exactly as a report compares a supervised cell with its baseline (docs/method.md): Kaplan–Meier medians with Brookmeyer–Crowley intervals, the difference of medians (percentile bootstrap) and of RMST (two-sample BCa), P(B sooner) with ties ½ and Gehan scoring (two-sample BCa), the log-rank test, Holm over every row. Where the two budgets differ both sweeps are restricted to the shorter horizon (a later event counts as censored there)."
    );
    s
}
