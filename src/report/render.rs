//! summary.csv, comparisons.csv and report.json from an [`Analysis`].

use serde_json::{Value, json};

use crate::error::Result;
use crate::spec::Spec;
use crate::sweep::Cell;
use crate::sweep::output::{cell_fields, csv_bytes, num};

use super::analysis::{Analysis, Interval};

fn cell_columns(cell: &Cell) -> Vec<String> {
    let mut row = vec![cell.id.to_string()];
    row.extend(cell_fields(cell));
    row.push(
        if cell.is_baseline() {
            "baseline"
        } else {
            "supervised"
        }
        .to_string(),
    );
    row
}

const CELL_HEADER: [&str; 7] = [
    "cell_id",
    "epsilon",
    "alpha",
    "gamma",
    "supervisor_fraction",
    "waypoints",
    "role",
];

fn triple(i: &Interval) -> [String; 3] {
    [num(i.value), num(i.lo), num(i.hi)]
}

/// The bytes of summary.csv: one row per cell; the e_conv family unprefixed, the other metrics
/// prefixed with their name.
pub fn summary_csv(cells: &[Cell], analysis: &Analysis) -> Result<Vec<u8>> {
    let mut header: Vec<String> = CELL_HEADER.iter().map(|s| s.to_string()).collect();
    for (m, metric) in analysis.metrics.iter().enumerate() {
        let p = if m == 0 {
            String::new()
        } else {
            format!("{}_", metric.name)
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
    let rows: Vec<Vec<String>> = cells
        .iter()
        .map(|cell| {
            let mut row = cell_columns(cell);
            for s in &analysis.summaries[cell.id] {
                row.push(s.n.to_string());
                row.push(s.n_observed.to_string());
                for i in [&s.fraction, &s.km_median, &s.rmst, &s.ert, &s.mean_observed] {
                    row.extend(triple(i));
                }
            }
            row
        })
        .collect();
    csv_bytes(&header, rows.into_iter())
}

/// The bytes of comparisons.csv: one row per supervised cell and metric.
pub fn comparisons_csv(cells: &[Cell], analysis: &Analysis) -> Result<Vec<u8>> {
    let mut header: Vec<String> = CELL_HEADER.iter().map(|s| s.to_string()).collect();
    header.truncate(6);
    for h in [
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
    ] {
        header.push(h.to_string());
    }
    let rows: Vec<Vec<String>> = analysis
        .comparisons
        .iter()
        .map(|c| {
            let mut row = cell_columns(&cells[c.cell_id]);
            row.truncate(6);
            row.push(c.baseline_id.to_string());
            row.push(c.metric.name.to_string());
            row.push(c.n_pairs.to_string());
            row.extend(triple(&c.delta_median));
            row.extend(triple(&c.delta_rmst));
            row.extend(triple(&c.prob_improvement));
            row.push(num(c.logrank_chi2));
            row.push(num(c.logrank_p));
            row.push(num(c.welch_p));
            row.push(num(c.p_holm));
            row.push(
                c.seeds_for_80pct_power
                    .map_or(String::new(), |n| n.to_string()),
            );
            row
        })
        .collect();
    csv_bytes(&header, rows.into_iter())
}

fn jnum(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn estimate(i: &Interval, estimator: &str, interval: &str, confidence: f64) -> Value {
    json!({
        "value": jnum(i.value),
        "lower": jnum(i.lo),
        "upper": jnum(i.hi),
        "estimator": estimator,
        "interval": interval,
        "confidence_level": confidence,
    })
}

/// The report.json document.
pub fn report_json(
    spec: &Spec,
    spec_hash: &str,
    cells: &[Cell],
    analysis: &Analysis,
    total_runs: usize,
) -> Value {
    let c = spec.report.confidence;
    let b = spec.report.bootstrap_resamples;
    let boot = |kind: &str| {
        format!(
            "{kind} bootstrap, B = {b}, seed {}",
            spec.report.bootstrap_seed
        )
    };
    let cells_json: Vec<Value> = cells
        .iter()
        .map(|cell| {
            let metrics: serde_json::Map<String, Value> = analysis
                .metrics
                .iter()
                .zip(&analysis.summaries[cell.id])
                .map(|(m, s)| {
                    (
                        m.name.to_string(),
                        json!({
                            "label": m.label,
                            "unit": m.unit,
                            "horizon": m.horizon,
                            "n": s.n,
                            "n_observed": s.n_observed,
                            "observed_fraction": estimate(&s.fraction, "observed / n", "Wilson score", c),
                            "km_median": estimate(&s.km_median, "Kaplan-Meier median (null: not reached within the horizon)", "Brookmeyer-Crowley, log-log pointwise bands", c),
                            "rmst": estimate(&s.rmst, "restricted mean to the horizon (area under Kaplan-Meier)", &boot("BCa"), c),
                            "ert": estimate(&s.ert, "expected running time = RMST / observed fraction", &boot("percentile"), c),
                            "mean_observed": estimate(&s.mean_observed, "mean over observed (converged) runs only", "Student t", c),
                        }),
                    )
                })
                .collect();
            json!({
                "cell_id": cell.id,
                "epsilon": cell.epsilon,
                "alpha": cell.alpha,
                "gamma": cell.gamma,
                "supervisor_fraction": cell.supervisor_fraction,
                "waypoints": cell.waypoints,
                "role": if cell.is_baseline() { "baseline" } else { "supervised" },
                "metrics": metrics,
            })
        })
        .collect();
    let comparisons: Vec<Value> = analysis
        .comparisons
        .iter()
        .map(|k| {
            json!({
                "cell_id": k.cell_id,
                "baseline_id": k.baseline_id,
                "metric": k.metric.name,
                "n_pairs": k.n_pairs,
                "delta_median": estimate(&k.delta_median, "KM median supervised - baseline", &boot("paired percentile"), c),
                "delta_rmst": estimate(&k.delta_rmst, "RMST supervised - baseline", &boot("paired BCa"), c),
                "prob_improvement": estimate(&k.prob_improvement, "P(supervised sooner), ties 1/2, censored pairs by Gehan scoring", &boot("paired percentile"), c),
                "logrank": {"chi2": jnum(k.logrank_chi2), "p": jnum(k.logrank_p), "test": "Mantel log-rank, 1 df"},
                "welch_p": {"value": jnum(k.welch_p), "test": "Welch t on raw values, only where neither sample is censored"},
                "p_holm": {"value": jnum(k.p_holm), "method": "Holm step-down over all log-rank p-values of this report"},
                "seeds_for_80pct_power": {"value": k.seeds_for_80pct_power, "method": "normal (Welch) approximation for the RMST difference, alpha 0.05 two-sided"},
            })
        })
        .collect();
    let aa = analysis.aa.as_ref().map(|a| {
        json!({
            "cell_id": a.cell_id,
            "metric": a.metric,
            "splits": a.splits,
            "false_positives": a.false_positives,
            "false_positive_rate": estimate(&a.rate, "fraction of random half splits with log-rank p < 0.05", "Wilson score", c),
        })
    });
    json!({
        "report_version": 1,
        "srl_version": env!("CARGO_PKG_VERSION"),
        "name": spec.name,
        "task": spec.task.name(),
        "spec_hash": spec_hash,
        "master_seed": spec.seed,
        "replicates": spec.replicates,
        "episodes": spec.episodes,
        "runs": total_runs,
        "bootstrap": {"resamples": b, "seed": spec.report.bootstrap_seed, "confidence_level": c, "generator": "Xoshiro256++ seeded by mix(seed, stable_key(estimate name))"},
        "cells": cells_json,
        "comparisons": comparisons,
        "aa_check": aa,
    })
}
