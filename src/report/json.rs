//! report.json: the same numbers as report.md, each with its estimator, interval method, B,
//! confidence level and bootstrap seed; rendered from the [`ReportModel`].

use serde_json::{Value, json};

use crate::named::Named;

use super::analysis::{AA_THRESHOLD, AaVerdict, Interval, Pairing};
use super::model::ReportModel;
use super::text::P_FLOOR;
use crate::stats::power::{NoPower, PowerSearch, SeedsForPower};

fn jnum(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// An interval end: a number, "inf"/"-inf" where unbounded, null where undefined.
fn jend(v: f64) -> Value {
    if v == f64::INFINITY {
        json!("inf")
    } else if v == f64::NEG_INFINITY {
        json!("-inf")
    } else {
        jnum(v)
    }
}

fn estimate(i: &Interval, estimator: &str, interval: &str, confidence: f64) -> Value {
    json!({
        "value": jnum(i.value),
        "lower": jend(i.lo),
        "upper": jend(i.hi),
        "estimator": estimator,
        "interval": interval,
        "confidence_level": confidence,
        "caveat": i.caveat.map(|c| json!({"name": c.name(), "text": c.warning()})),
    })
}

/// A p-value, no smaller than the floor the approximation supports.
fn p_value(p: f64, what: &str) -> Value {
    json!({
        "value": jnum(if p.is_finite() { p.max(P_FLOOR) } else { p }),
        "below_floor": p < P_FLOOR,
        "floor": P_FLOOR,
        "test": what,
    })
}

fn power(p: SeedsForPower) -> Value {
    let (value, status) = match p {
        SeedsForPower::Needed(n) => (json!(n), "needed".to_string()),
        SeedsForPower::Beyond(max) => (Value::Null, format!("beyond_{max}")),
        SeedsForPower::NotEstimable(why) => (
            Value::Null,
            match why {
                NoPower::NoEvents => "no_events",
                NoPower::NoDifference => "no_difference",
                NoPower::TooFewRuns => "too_few_runs",
            }
            .to_string(),
        ),
    };
    let search = PowerSearch::default();
    json!({
        "value": value,
        "status": status,
        "method": "simulated log-rank power: both arms resampled at a candidate size, rejections at alpha counted, Schoenfeld start then bisection to 2%",
        "alpha": search.alpha,
        "power": search.power,
        "simulations": search.simulations,
        "max_n": search.max_n,
    })
}

fn pairing(p: &Pairing) -> Value {
    json!({
        "pairs": p.pairs,
        "correlation": jnum(p.correlation),
        "variance_ratio": jnum(p.variance_ratio),
        "meaning": "correlation of the two cells' values by replicate and Var(s - b) / (Var(s) + Var(b)); the comparison treats the cells as independent samples",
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
                            "label": m.label(),
                            "unit": m.unit(),
                            "horizon": h,
                            "n": s.n,
                            "n_observed": s.n_observed,
                            "observed_fraction": estimate(&s.fraction, "observed / n", "Agresti-Coull (conservative for fractions below 2% or above 98%)", c),
                            "km_median": estimate(&s.km_median, "Kaplan-Meier median (null: not reached within the horizon)", "Brookmeyer-Crowley, log-log pointwise bands", c),
                            "rmst": estimate(&s.rmst, "restricted mean to the horizon (area under Kaplan-Meier)", &boot("BCa"), c),
                            "ert": estimate(&s.ert, "expected running time = RMST / observed fraction", &boot("BCa"), c),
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
                "n_supervised": k.n_supervised,
                "n_baseline": k.n_baseline,
                "delta_median": estimate(&k.delta_median, "KM median supervised - baseline", &boot("two-sample percentile"), c),
                "delta_rmst": estimate(&k.delta_rmst, "RMST supervised - baseline", &boot("two-sample BCa"), c),
                "prob_improvement": estimate(&k.prob_improvement, "P(supervised sooner), ties 1/2, censored pairs by Gehan scoring", &boot("two-sample BCa"), c),
                "logrank": {"chi2": jnum(k.logrank_chi2), "p": p_value(k.logrank_p, "Mantel log-rank, 1 df")},
                "welch_p": p_value(k.welch_p, "Welch t on raw values, only where neither sample is censored"),
                "p_holm": p_value(k.p_holm, "Holm step-down over all tests of this report"),
                "seeds_for_80pct_power": k.seeds_for_80pct_power.map(power),
                "pairing": pairing(&k.pairing),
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
                "n_supervised": k.n_supervised,
                "n_baseline": k.n_baseline,
                "delta_mean": estimate(&k.delta_mean, "mean supervised - baseline", &boot("two-sample BCa"), c),
                "prob_improvement": estimate(&k.prob_improvement, "P(a supervised run better than a baseline run), ties 1/2", &boot("two-sample BCa"), c),
                "welch_p": p_value(k.welch_p, "Welch t"),
                "p_holm": p_value(k.p_holm, "Holm step-down over all tests of this report"),
                "pairing": pairing(&k.pairing),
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
                "subject": f.subject.plain(),
                "text": format!("{}, {}", f.subject.plain(), f.text),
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
            "false_positive_rate": estimate(&a.rate, "fraction of random half splits with log-rank p < 0.05", "Wilson score over the splits of this one sample", c),
            "threshold": AA_THRESHOLD,
            "verdict": match a.verdict {
                AaVerdict::Consistent => "consistent",
                AaVerdict::TooManyRejections => "too_many_rejections",
                AaVerdict::Uninformative => "uninformative",
            },
        })
    });
    let mut report = json!({
        "report_version": 3,
        "srl_version": env!("CARGO_PKG_VERSION"),
        "name": meta.name,
        "task": meta.task.name(),
        "spec_hash": meta.spec_hash,
        "master_seed": meta.master_seed.to_string(),
        "replicates": meta.replicates,
        "episodes": meta.episodes,
        "runs": meta.runs,
        "bootstrap": {"resamples": b, "seed": meta.bootstrap.seed.to_string(), "confidence_level": c, "generator": "Xoshiro256++ seeded by mix(seed, stable_key(estimate name))", "resampling": "multiplicities over distinct values: n uniform indices (Lemire, 32 bits) when n <= 24 x categories, else sequential binomials (rand_distr)"},
        "cells": cells_json,
        "comparisons": comparisons,
        "value_comparisons": value_comparisons,
        "notes": notes,
        "findings": findings,
        "aa_check": aa,
        "sequential": model.sequential.as_ref().map(|q| json!({
            "metric": q.settings.metric,
            "target_halfwidth_delta_rmst": q.settings.delta_rmst,
            "max_replicates": q.settings.max_replicates,
            "pilot_replicates": q.pilot,
            "replicates_per_cell": q.plan.per_cell(),
            "batches": q.batches,
            "comparisons": q.comparisons.iter().map(|p| json!({
                "cell_id": p.cell_id,
                "baseline_id": p.baseline_id,
                "pilot_halfwidth": jnum(p.pilot_halfwidth),
                "final_halfwidth": jnum(p.final_halfwidth),
                "capped": p.capped,
            })).collect::<Vec<_>>(),
            "method": "batches: a comparison whose two-sample BCa interval of the RMST difference is wider than the target grows to ceil(n (h / target)^2) per cell (at least 20% more, at most max_replicates) until it reaches it",
        })),
    });
    // The world's own entries (the cart-pole's LQ battery).
    for (key, value) in &model.world.json {
        report[*key] = value.clone();
    }
    report
}
