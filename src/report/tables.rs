//! summary.csv and comparisons.csv, rendered from the [`ReportModel`].

use serde::Serialize;

use crate::error::Result;
use crate::format::{csv_bytes, csv_records, num};
use crate::named::Named;
use crate::sweep::Cell;
use crate::sweep::outputs::{axis_columns, cell_fields};

use super::analysis::Interval;
use super::model::ReportModel;

fn role(cell: &Cell) -> &'static str {
    if cell.is_baseline() {
        "baseline"
    } else {
        "supervised"
    }
}

fn triple(i: &Interval) -> [String; 3] {
    [num(i.value), num(i.lo), num(i.hi)]
}

/// The bytes of summary.csv: one row per cell; the e_conv family unprefixed, the other metrics
/// prefixed with their name.
pub fn summary_csv(model: &ReportModel) -> Result<Vec<u8>> {
    let analysis = &model.analysis;
    let mut header: Vec<String> = vec!["cell_id".into()];
    header.extend(axis_columns().map(String::from));
    header.push("role".into());
    for (m, metric) in analysis.metrics.iter().enumerate() {
        let p = if m == 0 {
            String::new()
        } else {
            format!("{}_", metric.name())
        };
        let observed = if m == 0 { "converged" } else { "observed" };
        header.push(format!("{p}n"));
        header.push(format!("{p}n_{observed}"));
        for family in [
            format!("{observed}_fraction"),
            "km_median".into(),
            "rmst".into(),
            "ert".into(),
            "mean_observed".into(),
        ] {
            header.push(format!("{p}{family}"));
            header.push(format!("{p}{family}_lo"));
            header.push(format!("{p}{family}_hi"));
        }
    }
    let rows = model.cells.iter().map(|cell| {
        let mut row = vec![cell.id.to_string()];
        row.extend(cell_fields(cell));
        row.push(role(cell).into());
        for s in &analysis.summaries[cell.id] {
            row.push(s.n.to_string());
            row.push(s.n_observed.to_string());
            for i in [&s.fraction, &s.km_median, &s.rmst, &s.ert, &s.mean_observed] {
                row.extend(triple(i));
            }
        }
        row
    });
    csv_bytes(&header, rows)
}

/// One row of comparisons.csv: a supervised cell against its baseline on one metric.
#[derive(Debug, Serialize)]
struct ComparisonRow {
    cell_id: usize,
    epsilon: String,
    alpha: String,
    gamma: String,
    supervisor_fraction: String,
    waypoints: String,
    baseline_id: usize,
    metric: &'static str,
    n_pairs: u64,
    delta_median: String,
    delta_median_lo: String,
    delta_median_hi: String,
    delta_rmst: String,
    delta_rmst_lo: String,
    delta_rmst_hi: String,
    prob_improvement: String,
    prob_improvement_lo: String,
    prob_improvement_hi: String,
    logrank_chi2: String,
    logrank_p: String,
    welch_p: String,
    p_holm: String,
    seeds_for_80pct_power: Option<u64>,
    note: String,
}

/// The bytes of comparisons.csv: one row per supervised cell and metric.
pub fn comparisons_csv(model: &ReportModel) -> Result<Vec<u8>> {
    let rows: Vec<ComparisonRow> = model
        .analysis
        .comparisons
        .iter()
        .map(|c| {
            let cell = &model.cells[c.cell_id];
            let [epsilon, alpha, gamma, supervisor_fraction, waypoints]: [String; 5] =
                cell_fields(cell).try_into().expect("five axes");
            let [delta_median, delta_median_lo, delta_median_hi] = triple(&c.delta_median);
            let [delta_rmst, delta_rmst_lo, delta_rmst_hi] = triple(&c.delta_rmst);
            let [prob_improvement, prob_improvement_lo, prob_improvement_hi] =
                triple(&c.prob_improvement);
            ComparisonRow {
                cell_id: c.cell_id,
                epsilon,
                alpha,
                gamma,
                supervisor_fraction,
                waypoints,
                baseline_id: c.baseline_id,
                metric: c.metric.name(),
                n_pairs: c.n_pairs,
                delta_median,
                delta_median_lo,
                delta_median_hi,
                delta_rmst,
                delta_rmst_lo,
                delta_rmst_hi,
                prob_improvement,
                prob_improvement_lo,
                prob_improvement_hi,
                logrank_chi2: num(c.logrank_chi2),
                logrank_p: num(c.logrank_p),
                welch_p: num(c.welch_p),
                p_holm: num(c.p_holm),
                seeds_for_80pct_power: c.seeds_for_80pct_power,
                note: c.note.clone().unwrap_or_default(),
            }
        })
        .collect();
    if rows.is_empty() {
        // serde writes the header with the first row; an empty table still gets its header.
        return csv_bytes(&ComparisonRow::HEADER, std::iter::empty());
    }
    csv_records(&rows)
}

impl ComparisonRow {
    const HEADER: [&'static str; 24] = [
        "cell_id",
        "epsilon",
        "alpha",
        "gamma",
        "supervisor_fraction",
        "waypoints",
        "baseline_id",
        "metric",
        "n_pairs",
        "delta_median",
        "delta_median_lo",
        "delta_median_hi",
        "delta_rmst",
        "delta_rmst_lo",
        "delta_rmst_hi",
        "prob_improvement",
        "prob_improvement_lo",
        "prob_improvement_hi",
        "logrank_chi2",
        "logrank_p",
        "welch_p",
        "p_holm",
        "seeds_for_80pct_power",
        "note",
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_empty_table_header_matches_the_rows() {
        let row = ComparisonRow {
            cell_id: 1,
            epsilon: String::new(),
            alpha: String::new(),
            gamma: String::new(),
            supervisor_fraction: String::new(),
            waypoints: String::new(),
            baseline_id: 0,
            metric: "e_conv",
            n_pairs: 0,
            delta_median: String::new(),
            delta_median_lo: String::new(),
            delta_median_hi: String::new(),
            delta_rmst: String::new(),
            delta_rmst_lo: String::new(),
            delta_rmst_hi: String::new(),
            prob_improvement: String::new(),
            prob_improvement_lo: String::new(),
            prob_improvement_hi: String::new(),
            logrank_chi2: String::new(),
            logrank_p: String::new(),
            welch_p: String::new(),
            p_holm: String::new(),
            seeds_for_80pct_power: None,
            note: String::new(),
        };
        let bytes = csv_records(&[row]).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        assert_eq!(
            text.lines().next().unwrap(),
            ComparisonRow::HEADER.join(",")
        );
    }
}
