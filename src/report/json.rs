//! report.json: the same numbers as report.md, each with its estimator, interval method, B,
//! confidence level and bootstrap seed; rendered from the [`ReportModel`].

use serde_json::{Value, json};

use crate::named::Named;

use super::analysis::Interval;
use super::model::ReportModel;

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
pub fn render(model: &ReportModel) -> Value {
    let meta = &model.meta;
    let analysis = &model.analysis;
    let c = meta.bootstrap.confidence;
    let b = meta.bootstrap.resamples;
    let boot = |kind: &str| format!("{kind} bootstrap, B = {b}, seed {}", meta.bootstrap.seed);
    let cells_json: Vec<Value> = model
        .cells
        .iter()
        .map(|cell| {
            let metrics: serde_json::Map<String, Value> = analysis
                .metrics
                .iter()
                .zip(&analysis.horizons)
                .zip(&analysis.summaries[cell.id])
                .map(|((m, h), s)| {
                    (
                        m.name().to_string(),
                        json!({
                            "label": m.label(meta.task),
                            "unit": m.unit(),
                            "horizon": h,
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
                "metric": k.metric.name(),
                "n_pairs": k.n_pairs,
                "delta_median": estimate(&k.delta_median, "KM median supervised - baseline", &boot("paired percentile"), c),
                "delta_rmst": estimate(&k.delta_rmst, "RMST supervised - baseline", &boot("paired BCa"), c),
                "prob_improvement": estimate(&k.prob_improvement, "P(supervised sooner), ties 1/2, censored pairs by Gehan scoring", &boot("paired percentile"), c),
                "logrank": {"chi2": jnum(k.logrank_chi2), "p": jnum(k.logrank_p), "test": "Mantel log-rank, 1 df"},
                "welch_p": {"value": jnum(k.welch_p), "test": "Welch t on raw values, only where neither sample is censored"},
                "p_holm": {"value": jnum(k.p_holm), "method": "Holm step-down over all log-rank p-values of this report"},
                "seeds_for_80pct_power": {"value": k.seeds_for_80pct_power, "method": "normal (Welch) approximation for the RMST difference, alpha 0.05 two-sided"},
                "note": k.note,
            })
        })
        .collect();
    let findings: Vec<Value> = model
        .findings
        .iter()
        .map(|f| {
            json!({
                "cell_id": f.cell_id,
                "baseline_id": f.baseline_id,
                "metric": f.metric.name(),
                "text": f.text,
                "warnings": f.warnings,
            })
        })
        .collect();
    let aa = analysis.aa.as_ref().map(|a| {
        json!({
            "cell_id": a.cell_id,
            "metric": a.metric.name(),
            "splits": a.splits,
            "false_positives": a.false_positives,
            "false_positive_rate": estimate(&a.rate, "fraction of random half splits with log-rank p < 0.05", "Wilson score", c),
        })
    });
    json!({
        "report_version": 1,
        "srl_version": env!("CARGO_PKG_VERSION"),
        "name": meta.name,
        "task": meta.task.name(),
        "spec_hash": meta.spec_hash,
        "master_seed": meta.master_seed,
        "replicates": meta.replicates,
        "episodes": meta.episodes,
        "runs": meta.runs,
        "bootstrap": {"resamples": b, "seed": meta.bootstrap.seed, "confidence_level": c, "generator": "Xoshiro256++ seeded by mix(seed, stable_key(estimate name))"},
        "cells": cells_json,
        "comparisons": comparisons,
        "findings": findings,
        "aa_check": aa,
    })
}
