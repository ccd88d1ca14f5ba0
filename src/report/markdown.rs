//! report.md: what was run, the findings in plain language with their intervals, the tables, the
//! figures and the methods.

use std::fmt::Write as _;

use crate::spec::{Spec, Task};
use crate::sweep::Cell;

use super::analysis::{Analysis, Comparison, Interval, MetricSummary};

/// Facts the markdown needs besides the analysis.
#[derive(Debug, Clone, Default)]
pub struct Context {
    /// Spec hash.
    pub spec_hash: String,
    /// Runs in runs.csv.
    pub runs: usize,
    /// Environment steps over all runs.
    pub env_steps: u64,
    /// Figures: (file name under figures/, caption).
    pub figures: Vec<(String, String)>,
    /// Cart-pole: the LQ controllers' impulse recoveries, (label, 2° steps, 5° steps).
    pub lq_recovery: Vec<(String, Option<u32>, Option<u32>)>,
    /// Cart-pole: the median-seed RL policy shown in the impulse figure.
    pub rl_recovery: Option<(String, Option<u32>, Option<u32>)>,
}

/// A number for prose: integers without decimals, others with `decimals`.
pub fn fmt(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        "—".into()
    } else if v == v.round() && v.abs() < 1e12 {
        format!("{}", v as i64)
    } else {
        format!("{v:.decimals$}")
    }
}

fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        "—".into()
    } else if p == 0.0 {
        "< 1e-300".into()
    } else if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

fn interval(i: &Interval, decimals: usize) -> String {
    format!(
        "{} [{}, {}]",
        fmt(i.value, decimals),
        fmt(i.lo, decimals),
        fmt(i.hi, decimals)
    )
}

/// A KM median with its interval, "> horizon" where undefined.
fn median(i: &Interval, horizon: f64) -> String {
    let open = format!("> {}", fmt(horizon, 0));
    let v = if i.value.is_finite() {
        fmt(i.value, 1)
    } else {
        open.clone()
    };
    let lo = if i.lo.is_finite() {
        fmt(i.lo, 1)
    } else if i.value.is_finite() {
        "—".into()
    } else {
        open.clone()
    };
    let hi = if i.hi.is_finite() { fmt(i.hi, 1) } else { open };
    format!("{v} [{lo}, {hi}]")
}

fn capitalise(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map_or(String::new(), |c| c.to_uppercase().chain(chars).collect())
}

fn cell_name(cell: &Cell) -> String {
    let mut s = format!(
        "ε={} α={} γ={} f={}",
        cell.epsilon, cell.alpha, cell.gamma, cell.supervisor_fraction
    );
    if let Some(w) = &cell.waypoints {
        let _ = write!(s, " waypoints `{w}`");
    }
    s
}

fn supervisor_name(task: Task, cell: &Cell) -> String {
    match (&cell.waypoints, task) {
        (Some(w), _) => format!("waypoints `{w}` (f = {})", cell.supervisor_fraction),
        (None, Task::Gridworld) => format!("f = {}", cell.supervisor_fraction),
        (None, _) => format!("LQ advice (f = {})", cell.supervisor_fraction),
    }
}

fn finding(
    task: Task,
    cells: &[Cell],
    analysis: &Analysis,
    c: &Comparison,
    replicates: u32,
) -> String {
    let m = analysis
        .metrics
        .iter()
        .position(|m| m.name == c.metric.name)
        .unwrap_or(0);
    let sup = &analysis.summaries[c.cell_id][m];
    let base = &analysis.summaries[c.baseline_id][m];
    let h = c.metric.horizon;
    let cell = &cells[c.cell_id];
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
    let mut s = format!(
        "- **{}**, ε = {}: {}; {}/{} runs reached it ({}) vs {}/{} ({}); restricted mean {} vs {} (Δ {}); \
         P(supervised sooner) {}; log-rank p {} (Holm {}).",
        supervisor_name(task, cell),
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
    if u64::from(replicates) < 30 {
        warnings.push(format!(
            "only {replicates} replicates per cell: intervals are wide"
        ));
    }
    for (who, m) in [("baseline", base), ("supervised", sup)] {
        if m.n_observed * 2 < m.n {
            warnings.push(format!("over half of the {who} runs are censored: read the restricted means and fractions, not the medians"));
        }
    }
    if let Some(n) = c.seeds_for_80pct_power {
        if n > u64::from(replicates) {
            warnings.push(format!("the effect is small for {replicates} replicates: about {n} per cell are needed for 80% power"));
        }
    }
    if c.delta_rmst.lo <= 0.0 && c.delta_rmst.hi >= 0.0 {
        warnings.push("the interval of the RMST difference includes 0".to_string());
    }
    for w in warnings {
        let _ = write!(s, " ⚠ {w}.");
    }
    s
}

fn summary_table(out: &mut String, cells: &[Cell], analysis: &Analysis, m: usize) {
    let metric = analysis.metrics[m];
    let _ = writeln!(
        out,
        "\n**{}** ({}; horizon {}):\n",
        metric.label,
        metric.unit,
        fmt(metric.horizon, 0)
    );
    let _ = writeln!(
        out,
        "| cell | role | n | observed (Wilson 95%) | KM median [95%] | RMST [BCa 95%] | ERT [95%] | mean of observed only [t 95%] |"
    );
    let _ = writeln!(out, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for cell in cells {
        let s: &MetricSummary = &analysis.summaries[cell.id][m];
        let _ = writeln!(
            out,
            "| {} {} | {} | {} | {} ({}) | {} | {} | {} | {} |",
            cell.id,
            cell_name(cell),
            if cell.is_baseline() {
                "baseline"
            } else {
                "supervised"
            },
            s.n,
            s.n_observed,
            interval(&s.fraction, 3),
            median(&s.km_median, metric.horizon),
            interval(&s.rmst, 1),
            interval(&s.ert, 1),
            interval(&s.mean_observed, 1),
        );
    }
}

/// The text of report.md.
pub fn report_md(spec: &Spec, cells: &[Cell], analysis: &Analysis, ctx: &Context) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# srl report: {}\n", spec.name);
    let _ = writeln!(s, "## What was run\n");
    let _ = writeln!(
        s,
        "- task `{}`, {} cells × {} replicates = {} runs of {} episodes; {} environment steps in all",
        spec.task.name(),
        cells.len(),
        spec.replicates,
        ctx.runs,
        spec.episodes,
        ctx.env_steps
    );
    let _ = writeln!(
        s,
        "- master seed {}, spec hash `{}` (the spec as run: `spec.toml`)",
        spec.seed, ctx.spec_hash
    );
    let _ = writeln!(
        s,
        "- srl {}; statistics with B = {} bootstrap resamples, seed {}, {}% intervals",
        env!("CARGO_PKG_VERSION"),
        spec.report.bootstrap_resamples,
        spec.report.bootstrap_seed,
        spec.report.confidence * 100.0
    );
    let _ = writeln!(
        s,
        "- wall time, jobs and throughput are in `manifest.json`: they are kept out of this file so that it is byte-identical whatever `--jobs`, shard split or resume"
    );
    let _ = writeln!(s, "\n## Findings\n");
    if analysis.comparisons.is_empty() {
        let _ = writeln!(
            s,
            "No supervised cell has a baseline in this sweep, so there is nothing to compare."
        );
    }
    for metric in &analysis.metrics {
        let rows: Vec<&Comparison> = analysis
            .comparisons
            .iter()
            .filter(|c| c.metric.name == metric.name)
            .collect();
        if rows.is_empty() {
            continue;
        }
        let _ = writeln!(
            s,
            "**{}** ({}, horizon {}):\n",
            capitalise(metric.label),
            metric.unit,
            fmt(metric.horizon, 0)
        );
        for c in rows {
            let _ = writeln!(
                s,
                "{}",
                finding(spec.task, cells, analysis, c, spec.replicates)
            );
        }
        let _ = writeln!(s);
    }
    if let Some(aa) = &analysis.aa {
        let ok = aa.rate.lo <= 0.05 && aa.rate.hi >= 0.05;
        let _ = writeln!(
            s,
            "- A/A check: {} random half splits of cell {} (a baseline; {}) gave log-rank p < 0.05 in {} ({}) — {}.",
            aa.splits,
            aa.cell_id,
            aa.metric,
            aa.false_positives,
            interval(&aa.rate, 3),
            if ok {
                "consistent with the nominal 5%"
            } else {
                "⚠ not consistent with the nominal 5%"
            }
        );
    }
    paper_table(&mut s, spec, cells, analysis, ctx);
    let _ = writeln!(s, "\n## Cells\n");
    for m in 0..analysis.metrics.len() {
        summary_table(&mut s, cells, analysis, m);
    }
    let _ = writeln!(
        s,
        "\n## Supervised against baseline (paired by replicate)\n"
    );
    let _ = writeln!(
        s,
        "| cell | baseline | metric | Δ median [95%] | Δ RMST [95%] | P(sooner) [95%] | log-rank p | Holm p | Welch p | seeds for 80% power |"
    );
    let _ = writeln!(
        s,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for c in &analysis.comparisons {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            c.cell_id,
            c.baseline_id,
            c.metric.name,
            interval(&c.delta_median, 1),
            interval(&c.delta_rmst, 1),
            interval(&c.prob_improvement, 3),
            fmt_p(c.logrank_p),
            fmt_p(c.p_holm),
            fmt_p(c.welch_p),
            c.seeds_for_80pct_power
                .map_or("—".into(), |n| n.to_string()),
        );
    }
    let _ = writeln!(s, "\n## Figures\n");
    for (file, caption) in &ctx.figures {
        let _ = writeln!(s, "![{caption}](figures/{file})\n\n*{caption}*\n");
    }
    methods(&mut s);
    s
}

fn paper_table(s: &mut String, spec: &Spec, cells: &[Cell], analysis: &Analysis, ctx: &Context) {
    let default_grid = |c: &Cell| c.epsilon == 0.1 && c.alpha == 1.0 && c.gamma == 0.95;
    match spec.task {
        Task::Gridworld => {
            let Some(sup) = cells.iter().find(|c| {
                default_grid(c)
                    && c.supervisor_fraction == 1.0
                    && c.waypoints.as_deref() == Some("paper")
            }) else {
                return;
            };
            let Some(base) = cells.iter().find(|c| default_grid(c) && c.is_baseline()) else {
                return;
            };
            let horizon = analysis.metrics[0].horizon;
            let m =
                |cell: &Cell, k: usize| median(&analysis.summaries[cell.id][k].km_median, horizon);
            let _ = writeln!(
                s,
                "\n### Paper vs here (ε = 0.1, α = 1, γ = 0.95, `paper` waypoints, f = 1)\n"
            );
            let _ = writeln!(
                s,
                "| quantity | paper | here: supervised | here: unsupervised |"
            );
            let _ = writeln!(s, "| --- | --- | --- | --- |");
            let _ = writeln!(
                s,
                "| episodes to find the optimal path (median E_find [95%]) | 20 vs 30 | {} | {} |",
                m(sup, 1),
                m(base, 1)
            );
            let _ = writeln!(
                s,
                "| episodes to convergence (median E_conv [95%]) | — | {} | {} |",
                m(sup, 0),
                m(base, 0)
            );
            let _ = writeln!(
                s,
                "\nThe paper's 20 vs 30 comes from single Matlab runs without intervals; SPEC's 1 000-seed reference gives E_find means 18.9 vs 31.1 and E_conv means 26.4 vs 44.2."
            );
        }
        Task::CartpoleSwingup | Task::CartpoleBalance => {
            let show = |v: Option<u32>| v.map_or("never".to_string(), |n| n.to_string());
            let _ = writeln!(
                s,
                "\n### Paper vs here: recovery from the 75°/s impulse (steps of 0.02 s)\n"
            );
            let _ = writeln!(s, "| controller | paper | here, 2° band | here, 5° band |");
            let _ = writeln!(s, "| --- | --- | --- | --- |");
            if let Some((label, a, b)) = &ctx.rl_recovery {
                let _ = writeln!(s, "| {label} | 30 | {} | {} |", show(*a), show(*b));
            }
            for (label, a, b) in &ctx.lq_recovery {
                let paper = if label.starts_with("LQ clamped") {
                    "250 (\"limited\" LQ)"
                } else {
                    "—"
                };
                let _ = writeln!(s, "| {label} | {paper} | {} | {} |", show(*a), show(*b));
            }
            for (cell, summaries) in cells.iter().zip(&analysis.summaries) {
                if summaries.len() >= 4 {
                    let h = summaries[2].curve.last().map_or(500.0, |_| 500.0);
                    let _ = writeln!(
                        s,
                        "| RL cell {} ({}), KM median over runs | — | {} | {} |",
                        cell.id,
                        cell_name(cell),
                        median(&summaries[2].km_median, h),
                        median(&summaries[3].km_median, h)
                    );
                }
            }
        }
    }
}

fn methods(s: &mut String) {
    let _ = writeln!(s, "## Methods\n");
    let _ = writeln!(
        s,
        "- A run that never converges within the budget is **censored** at the budget: it is neither dropped nor averaged as if it had converged then. Time-to-event metrics use Kaplan–Meier; medians come with the Brookmeyer–Crowley interval from log-log pointwise bands and are reported as \"> budget\" when fewer than half the runs converged."
    );
    let _ = writeln!(
        s,
        "- RMST is the restricted mean to the horizon (the area under the Kaplan–Meier curve, i.e. E[min(T, horizon)]), with a BCa bootstrap interval; ERT = RMST / converged fraction, with a percentile bootstrap interval; the converged fraction has a Wilson interval; \"mean of observed only\" (Student t) is over converged runs only."
    );
    let _ = writeln!(
        s,
        "- Comparisons pair replicate k of a supervised cell with replicate k of its baseline (they share their environment and exploration seeds) and resample pairs: percentile intervals for the difference of medians and P(sooner), BCa for the RMST difference. P(supervised converges sooner) counts ties ½ and scores censored pairs by Gehan's rule. The log-rank test (1 df) is unpaired; its p-values are Holm-adjusted over every comparison in this report. Welch's t is shown only where neither sample is censored."
    );
    let _ = writeln!(
        s,
        "- Seeds for 80% power: the normal (Welch) approximation n = (z₀.₉₇₅ + z₀.₈)²(s₁² + s₂²)/Δ² on min(T, horizon). The A/A check splits the largest baseline cell in random halves and counts log-rank p < 0.05."
    );
    let _ = writeln!(
        s,
        "- Every bootstrap draws from Xoshiro256++ seeded by the recorded seed mixed with a stable key of the estimate, so the report is byte-identical for the same runs."
    );
}
