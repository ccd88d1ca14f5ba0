//! summary.csv and comparisons.csv, rendered from the [`ReportModel`].

use crate::error::Result;
use crate::format::{csv_bytes, num};
use crate::named::Named;
use crate::sweep::Cell;
use crate::sweep::outputs::{axis_columns, fields_of};

use super::analysis::Interval;
use super::model::ReportModel;
use super::text::P_FLOOR;
use crate::stats::power::{NoPower, SeedsForPower};

fn role(cell: &Cell) -> &'static str {
    if cell.is_baseline() {
        "baseline"
    } else {
        "supervised"
    }
}

/// An interval as its three CSV fields.
pub(super) fn triple(i: &Interval) -> [String; 3] {
    [num(i.value), num(i.lo), num(i.hi)]
}

/// An interval's caveat as a CSV field (`none` when it has none).
pub(super) fn caveat(i: &Interval) -> String {
    i.caveat.map_or("none".into(), |c| c.name().to_string())
}

/// A p-value as written: no smaller than [`P_FLOOR`], which any CSV reader recovers.
pub(super) fn p_value(p: f64) -> String {
    num(if p.is_finite() { p.max(P_FLOOR) } else { p })
}

/// The bytes of summary.csv: one row per cell; the e_conv family unprefixed, the other metrics
/// and the measures prefixed with their name.
pub fn summary_csv(model: &ReportModel) -> Result<Vec<u8>> {
    let analysis = &model.analysis;
    let task = model.meta.task;
    let mut header: Vec<String> = vec!["cell_id".into()];
    header.extend(axis_columns(task).map(String::from));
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
            header.push(format!("{p}{family}_caveat"));
        }
    }
    for measure in &analysis.measures {
        let p = measure.name();
        header.push(format!("{p}_n"));
        for family in ["mean", "median"] {
            header.push(format!("{p}_{family}"));
            header.push(format!("{p}_{family}_lo"));
            header.push(format!("{p}_{family}_hi"));
        }
        header.push(format!("{p}_q1"));
        header.push(format!("{p}_q3"));
    }
    let rows = model.cells.iter().map(|cell| {
        let mut row = vec![cell.id.to_string()];
        row.extend(fields_of(task, model.meta.episodes, cell));
        row.push(role(cell).into());
        for s in &analysis.summaries[cell.id] {
            row.push(s.n.to_string());
            row.push(s.n_observed.to_string());
            for i in [&s.fraction, &s.km_median, &s.rmst, &s.ert, &s.mean_observed] {
                row.extend(triple(i));
                row.push(caveat(i));
            }
        }
        for s in &analysis.value_summaries[cell.id] {
            row.push(s.n.to_string());
            row.extend(triple(&s.mean));
            row.extend(triple(&s.median));
            row.push(num(s.q1));
            row.push(num(s.q3));
        }
        row
    });
    csv_bytes(&header, rows)
}

/// The bytes of comparisons.csv: one row per supervised cell and metric against its baseline,
/// time-to-event metrics (`kind = time_to_event`) then value measures (`kind = value`).
pub fn comparisons_csv(model: &ReportModel) -> Result<Vec<u8>> {
    let analysis = &model.analysis;
    let task = model.meta.task;
    let mut header: Vec<&str> = vec!["cell_id"];
    header.extend(axis_columns(task));
    header.extend([
        "baseline_id",
        "metric",
        "kind",
        "n_supervised",
        "n_baseline",
        "delta_median",
        "delta_median_lo",
        "delta_median_hi",
        "delta_median_caveat",
        "delta_rmst",
        "delta_rmst_lo",
        "delta_rmst_hi",
        "delta_rmst_caveat",
        "delta_mean",
        "delta_mean_lo",
        "delta_mean_hi",
        "delta_mean_caveat",
        "prob_improvement",
        "prob_improvement_lo",
        "prob_improvement_hi",
        "prob_improvement_caveat",
        "logrank_chi2",
        "logrank_p",
        "welch_p",
        "p_holm",
        "seeds_for_80pct_power",
        "power_status",
        "pair_correlation",
        "pair_variance_ratio",
    ]);
    let start = |cell_id: usize, baseline_id: usize, metric: &str, kind: &str, n: (u64, u64)| {
        let mut row = vec![cell_id.to_string()];
        row.extend(fields_of(task, model.meta.episodes, &model.cells[cell_id]));
        row.extend([
            baseline_id.to_string(),
            metric.to_string(),
            kind.to_string(),
            n.0.to_string(),
            n.1.to_string(),
        ]);
        row
    };
    let empty4 = || ["", "", "", ""].map(String::from);
    let mut rows = Vec::new();
    for c in &analysis.comparisons {
        let mut row = start(
            c.cell_id,
            c.baseline_id,
            c.metric.name(),
            "time_to_event",
            (c.n_supervised, c.n_baseline),
        );
        for i in [&c.delta_median, &c.delta_rmst] {
            row.extend(triple(i));
            row.push(caveat(i));
        }
        row.extend(empty4());
        row.extend(triple(&c.prob_improvement));
        row.push(caveat(&c.prob_improvement));
        let (seeds, status) = match c.seeds_for_80pct_power {
            None => (String::new(), "not_computed".to_string()),
            Some(SeedsForPower::Needed(n)) => (n.to_string(), "needed".to_string()),
            Some(SeedsForPower::Beyond(max)) => (String::new(), format!("beyond_{max}")),
            Some(SeedsForPower::NotEstimable(why)) => (
                String::new(),
                match why {
                    NoPower::NoEvents => "no_events",
                    NoPower::NoDifference => "no_difference",
                    NoPower::TooFewRuns => "too_few_runs",
                }
                .to_string(),
            ),
        };
        row.extend([
            num(c.logrank_chi2),
            p_value(c.logrank_p),
            p_value(c.welch_p),
            p_value(c.p_holm),
            seeds,
            status,
            num(c.pairing.correlation),
            num(c.pairing.variance_ratio),
        ]);
        rows.push(row);
    }
    for c in &analysis.value_comparisons {
        let mut row = start(
            c.cell_id,
            c.baseline_id,
            c.measure.name(),
            "value",
            (c.n_supervised, c.n_baseline),
        );
        row.extend(empty4());
        row.extend(empty4());
        row.extend(triple(&c.delta_mean));
        row.push(caveat(&c.delta_mean));
        row.extend(triple(&c.prob_improvement));
        row.push(caveat(&c.prob_improvement));
        row.extend([
            String::new(),
            String::new(),
            p_value(c.welch_p),
            p_value(c.p_holm),
            String::new(),
            String::new(),
            num(c.pairing.correlation),
            num(c.pairing.variance_ratio),
        ]);
        rows.push(row);
    }
    csv_bytes(&header, rows)
}

/// The bytes of summary_long.csv: summary.csv in long form, one row per cell, metric and
/// estimator (`cell_id, <axes>, role, metric, estimator, value, lo, hi, caveat, method`), for
/// seaborn's `hue=` and polars' `pivot`.
pub fn summary_long_csv(model: &ReportModel) -> Result<Vec<u8>> {
    let analysis = &model.analysis;
    let task = model.meta.task;
    let b = model.meta.bootstrap.resamples;
    let mut header: Vec<&str> = vec!["cell_id"];
    header.extend(axis_columns(task));
    header.extend([
        "role",
        "metric",
        "estimator",
        "value",
        "lo",
        "hi",
        "caveat",
        "method",
    ]);
    let boot = |kind: &str| format!("{kind} bootstrap B={b}");
    let mut rows = Vec::new();
    for cell in &model.cells {
        let lead = || {
            let mut row = vec![cell.id.to_string()];
            row.extend(fields_of(task, model.meta.episodes, cell));
            row.push(role(cell).into());
            row
        };
        let mut push = |metric: &str, estimator: &str, i: &Interval, method: String| {
            let mut row = lead();
            row.extend([metric.to_string(), estimator.to_string()]);
            row.extend(triple(i));
            row.push(caveat(i));
            row.push(method);
            rows.push(row);
        };
        for (m, s) in analysis.summaries[cell.id].iter().enumerate() {
            let metric = analysis.metrics[m].name();
            let fraction = if m == 0 {
                "converged_fraction"
            } else {
                "observed_fraction"
            };
            push(metric, fraction, &s.fraction, "Agresti-Coull".into());
            push(
                metric,
                "km_median",
                &s.km_median,
                "Brookmeyer-Crowley".into(),
            );
            push(metric, "rmst", &s.rmst, boot("BCa"));
            push(metric, "ert", &s.ert, boot("BCa"));
            push(
                metric,
                "mean_observed",
                &s.mean_observed,
                "Student t".into(),
            );
        }
        for (k, s) in analysis.value_summaries[cell.id].iter().enumerate() {
            let measure = analysis.measures[k].name();
            push(measure, "mean", &s.mean, "Student t".into());
            push(measure, "median", &s.median, boot("percentile"));
        }
    }
    csv_bytes(&header, rows)
}
