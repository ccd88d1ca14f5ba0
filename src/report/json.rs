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
            let measures: serde_json::Map<String, Value> = analysis
                .measures
                .iter()
                .zip(&analysis.value_summaries[cell.id])
                .map(|(m, s)| {
                    (
                        m.name().to_string(),
                        json!({
                            "label": m.label(),
                            "n": s.n,
                            "mean": estimate(&s.mean, "mean over runs", "Student t", c),
                            "median": estimate(&s.median, "median over runs", &boot("percentile"), c),
                            "q1": jnum(s.q1),
                            "q3": jnum(s.q3),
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
                "advice_episodes": cell.advice_episodes,
                "waypoints": cell.waypoints,
                "boxes": cell.boxes.map(|b| b.name()),
                "role": if cell.is_baseline() { "baseline" } else { "supervised" },
                "metrics": metrics,
                "measures": measures,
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
    let value_comparisons: Vec<Value> = analysis
        .value_comparisons
        .iter()
        .map(|k| {
            json!({
                "cell_id": k.cell_id,
                "baseline_id": k.baseline_id,
                "measure": k.measure.name(),
                "n_pairs": k.n_pairs,
                "delta_mean": estimate(&k.delta_mean, "mean supervised - baseline", &boot("paired BCa"), c),
                "prob_improvement": estimate(&k.prob_improvement, "P(supervised better), ties 1/2", &boot("paired percentile"), c),
                "welch_p": {"value": jnum(k.welch_p), "test": "Welch t"},
                "p_holm": {"value": jnum(k.p_holm), "method": "Holm step-down over all tests of this report"},
                "note": k.note,
            })
        })
        .collect();
    let lq: Vec<Value> = model
        .lq
        .iter()
        .map(|r| {
            let b = &r.battery;
            json!({
                "controller": r.label,
                "balance_steps": b.balance_steps,
                "impulse_failed": b.impulse.failed,
                "catch_steps": b.impulse.catch,
                "recovery_2deg": b.impulse.steps_2deg,
                "recovery_5deg": b.impulse.steps_5deg,
                "tolerance_pos": b.tolerance_pos,
                "tolerance_neg": b.tolerance_neg,
                "swingup_steps_upright": b.swingup_steps_upright,
            })
        })
        .collect();
    let notes: Vec<Value> = model
        .notes
        .iter()
        .map(|(cell, metric, text)| json!({"cell_id": cell, "metric": metric, "text": text}))
        .collect();
    let findings: Vec<Value> = model
        .findings
        .iter()
        .map(|f| {
            json!({
                "cell_id": f.cell_id,
                "baseline_id": f.baseline_id,
                "metric": f.metric,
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
        "master_seed": meta.master_seed.to_string(),
        "replicates": meta.replicates,
        "episodes": meta.episodes,
        "runs": meta.runs,
        "bootstrap": {"resamples": b, "seed": meta.bootstrap.seed.to_string(), "confidence_level": c, "generator": "Xoshiro256++ seeded by mix(seed, stable_key(estimate name))"},
        "cells": cells_json,
        "comparisons": comparisons,
        "value_comparisons": value_comparisons,
        "lq_battery": lq,
        "notes": notes,
        "findings": findings,
        "aa_check": aa,
    })
}
