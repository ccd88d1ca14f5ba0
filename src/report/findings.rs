//! The findings: each comparison in plain language with what limits it, as data
//! ([`Finding`]: the subject as rich text, the rest plain), and the notes on a cell's metric.
//! The renderers add the emphasis: Markdown and HTML set the subject in bold, `report.json`
//! keeps the text plain.

use super::analysis::{Analysis, Caveat, Comparison};
use super::model::{Finding, ReportModel, Rich};
use super::text::{fmt, fmt_p, interval, median};
use super::values::ValueComparison;
use crate::stats::power::SeedsForPower;
use crate::world::Prepared;

/// Warnings about a metric piling up at its horizon: more than half of the observed values in
/// the last 10% of the horizon (docs/method.md §4: a degenerate endpoint).
pub(super) fn horizon_notes(analysis: &Analysis) -> Vec<(usize, &'static str, String)> {
    let mut notes = Vec::new();
    for (c, summaries) in analysis.summaries.iter().enumerate() {
        for (m, s) in summaries.iter().enumerate() {
            let h = analysis.horizons[m];
            let late = s.observed_values.iter().filter(|&&v| v > 0.9 * h).count() as u64;
            if s.n_observed > 0 && 2 * late > s.n_observed {
                notes.push((
                    c,
                    analysis.metrics[m].name(),
                    format!(
                        "{late} of the {} observed values of {} fall in the last 10% of the horizon ({}): the endpoint piles up at the budget",
                        s.n_observed,
                        analysis.metrics[m].name(),
                        fmt(h, 0)
                    ),
                ));
            }
        }
    }
    notes
}

/// Every finding, by metric (then measure) in report order, then by cell.
pub(super) fn findings(model: &ReportModel, world: &dyn Prepared) -> Vec<Finding> {
    let analysis = &model.analysis;
    let mut out = Vec::new();
    for &metric in &analysis.metrics {
        for c in analysis.comparisons.iter().filter(|c| c.metric == metric) {
            out.push(finding(model, world, c));
        }
    }
    for &measure in &analysis.measures {
        for c in analysis
            .value_comparisons
            .iter()
            .filter(|c| c.measure == measure)
        {
            out.push(value_finding(model, world, c));
        }
    }
    out
}

pub(super) fn finding(model: &ReportModel, world: &dyn Prepared, c: &Comparison) -> Finding {
    let analysis = &model.analysis;
    let m = analysis.metric_index(c.metric);
    let sup = &analysis.summaries[c.cell_id][m];
    let base = &analysis.summaries[c.baseline_id][m];
    let h = c.horizon;
    let cell = &model.cells[c.cell_id];
    let medians = match (
        sup.km_median.value.is_finite(),
        base.km_median.value.is_finite(),
    ) {
        (true, true) => {
            let verb = if c.delta_median.hi < 0.0 {
                "cut the median"
            } else if c.delta_median.lo > 0.0 {
                "raised the median"
            } else {
                "did not clearly change the median"
            };
            format!(
                "{verb}: {} → {} (Δ {})",
                median(&base.km_median, h),
                median(&sup.km_median, h),
                interval(&c.delta_median, 1)
            )
        }
        (true, false) => format!(
            "reached a median of {} where the baseline's is not reached (> {})",
            median(&sup.km_median, h),
            fmt(h, 0)
        ),
        (false, true) => format!(
            "did not reach a median within {} where the baseline's is {}",
            fmt(h, 0),
            median(&base.km_median, h)
        ),
        (false, false) => format!(
            "reached no median within {} (neither did the baseline)",
            fmt(h, 0)
        ),
    };
    let text = format!(
        "ε = {}: {}; {}/{} runs reached it ({}) vs {}/{} ({}); restricted mean {} vs {} (Δ {}); \
         P(supervised sooner) {}; log-rank p {} (Holm {}).",
        cell.epsilon,
        medians,
        sup.n_observed,
        sup.n,
        interval(&sup.fraction, 3),
        base.n_observed,
        base.n,
        interval(&base.fraction, 3),
        fmt(sup.rmst.value, 1),
        fmt(base.rmst.value, 1),
        interval(&c.delta_rmst, 1),
        interval(&c.prob_improvement, 3),
        fmt_p(c.logrank_p),
        fmt_p(c.p_holm),
    );
    let mut warnings = Vec::new();
    let smaller = sup.n.min(base.n);
    if (2..30).contains(&smaller) {
        warnings.push(format!(
            "only {smaller} runs in the smaller arm: intervals are wide"
        ));
    }
    let delta_median_caveat = c
        .delta_median
        .caveat
        .filter(|_| sup.km_median.value.is_finite() && base.km_median.value.is_finite());
    let caveats = [
        ("Δ median", delta_median_caveat),
        ("Δ RMST", c.delta_rmst.caveat),
        ("P(sooner)", c.prob_improvement.caveat),
    ];
    let mut seen = Vec::new();
    for (what, caveat) in caveats {
        if let Some(k) = caveat {
            if k == Caveat::OneReplicate {
                if !seen.contains(&k) {
                    warnings.push(k.warning().to_string());
                }
            } else {
                warnings.push(format!("{what}: {}", k.warning()));
            }
            seen.push(k);
        }
    }
    for (who, m) in [("baseline", base), ("supervised", sup)] {
        if m.n_observed * 2 < m.n {
            warnings.push(format!("over half of the {who} runs are censored: read the restricted means and fractions, not the medians"));
        }
    }
    for (id, who) in [(c.baseline_id, "baseline"), (c.cell_id, "supervised")] {
        for (_, _, note) in model
            .notes
            .iter()
            .filter(|(cell, name, _)| *cell == id && *name == c.metric.name())
        {
            warnings.push(format!("{who}: {note}"));
        }
    }
    match c.seeds_for_80pct_power {
        Some(SeedsForPower::Needed(n)) if n > smaller && smaller >= 2 => warnings.push(format!(
            "the log-rank has under 80% power at this size: about {n} runs per cell would reach it (simulated from these samples)"
        )),
        Some(SeedsForPower::Beyond(max)) => warnings.push(format!(
            "the observed difference is too small to detect: the log-rank does not reach 80% power even with {max} runs per cell"
        )),
        _ => {}
    }
    if c.delta_rmst.lo <= 0.0 && c.delta_rmst.hi >= 0.0 {
        warnings.push("the interval of the RMST difference includes 0".to_string());
    }
    warnings.extend(world.cell_notes(cell, model.spec()));
    Finding {
        metric: c.metric.name(),
        cell_id: c.cell_id,
        baseline_id: c.baseline_id,
        subject: Rich::parse(&world.supervisor_label(cell)),
        text,
        warnings,
    }
}

pub(super) fn value_finding(
    model: &ReportModel,
    world: &dyn Prepared,
    c: &ValueComparison,
) -> Finding {
    let analysis = &model.analysis;
    let m = analysis.measure_index(c.measure);
    let sup = &analysis.value_summaries[c.cell_id][m];
    let base = &analysis.value_summaries[c.baseline_id][m];
    let cell = &model.cells[c.cell_id];
    let text = format!(
        "ε = {}: mean {} vs {} (Δ {}); median {} vs {}; P(supervised better) {}; Welch p {} (Holm {}).",
        cell.epsilon,
        interval(&sup.mean, 2),
        interval(&base.mean, 2),
        interval(&c.delta_mean, 2),
        fmt(sup.median.value, 1),
        fmt(base.median.value, 1),
        interval(&c.prob_improvement, 3),
        fmt_p(c.welch_p),
        fmt_p(c.p_holm),
    );
    let mut warnings = Vec::new();
    for (what, caveat) in [
        ("Δ mean", c.delta_mean.caveat),
        ("P(better)", c.prob_improvement.caveat),
    ] {
        if let Some(k) = caveat {
            warnings.push(format!("{what}: {}", k.warning()));
        }
    }
    if c.delta_mean.lo <= 0.0 && c.delta_mean.hi >= 0.0 {
        warnings.push("the interval of the difference includes 0".to_string());
    }
    Finding {
        metric: c.measure.name(),
        cell_id: c.cell_id,
        baseline_id: c.baseline_id,
        subject: Rich::parse(&world.supervisor_label(cell)),
        text,
        warnings,
    }
}
