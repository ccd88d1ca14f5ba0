//! report.md: what was run, the findings in plain language with their intervals, the tables, the
//! figures and the methods — rendered from the [`ReportModel`], computing nothing.

use std::fmt::Write as _;

use crate::control::lq::LqVariant;
use crate::format::markdown_table;
use crate::named::Named;
use crate::spec::Task;

use super::analysis::MetricSummary;
use super::metric::{Measure, Metric};
use super::model::{ReportModel, cell_title};
use super::text::{capitalise, fmt, fmt_p, interval, median};

/// The text of report.md.
pub fn render(model: &ReportModel) -> String {
    let meta = &model.meta;
    let analysis = &model.analysis;
    let mut s = String::new();
    let _ = writeln!(s, "# srl report: {}\n", meta.name);
    let _ = writeln!(s, "## What was run\n");
    let _ = writeln!(
        s,
        "- task `{}`, {} cells × {} replicates = {} runs of {} episodes; {} environment steps in all",
        meta.task.name(),
        model.cells.len(),
        meta.replicates,
        meta.runs,
        meta.episodes,
        meta.env_steps
    );
    let _ = writeln!(
        s,
        "- master seed {}, spec hash `{}` (the spec as run: `spec.toml`)",
        meta.master_seed, meta.spec_hash
    );
    let _ = writeln!(
        s,
        "- srl {}; statistics with B = {} bootstrap resamples, seed {}, {}% intervals",
        env!("CARGO_PKG_VERSION"),
        meta.bootstrap.resamples,
        meta.bootstrap.seed,
        model.percent()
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
    let headings: Vec<(&str, String)> = analysis
        .metrics
        .iter()
        .enumerate()
        .map(|(m, metric)| {
            (
                metric.name(),
                format!(
                    "**{}** ({}, horizon {}):\n",
                    capitalise(metric.label(meta.task)),
                    metric.unit(),
                    fmt(analysis.horizons[m], 0)
                ),
            )
        })
        .chain(
            analysis
                .measures
                .iter()
                .map(|m| (m.name(), format!("**{}**:\n", capitalise(m.label())))),
        )
        .collect();
    for (name, heading) in headings {
        let findings: Vec<_> = model.findings.iter().filter(|f| f.metric == name).collect();
        if findings.is_empty() {
            continue;
        }
        let _ = writeln!(s, "{heading}");
        for f in findings {
            let mut line = format!("- {}", f.text);
            for w in &f.warnings {
                let _ = write!(line, " ⚠ {w}.");
            }
            let _ = writeln!(s, "{line}");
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
            aa.metric.name(),
            aa.false_positives,
            interval(&aa.rate, 3),
            if ok {
                "consistent with the nominal 5%"
            } else {
                "⚠ not consistent with the nominal 5%"
            }
        );
    }
    if !model.notes.is_empty() {
        let _ = writeln!(s);
        for (cell, _, note) in &model.notes {
            let _ = writeln!(s, "- ⚠ cell {cell}: {note}.");
        }
    }
    paper_table(&mut s, model);
    let _ = writeln!(s, "\n## Cells\n");
    for m in 0..analysis.metrics.len() {
        summary_table(&mut s, model, m);
    }
    battery_table(&mut s, model);
    let _ = writeln!(
        s,
        "\n## Supervised against baseline (paired by replicate)\n"
    );
    let pct = model.percent();
    let header = [
        "cell".to_string(),
        "baseline".into(),
        "metric".into(),
        format!("Δ median [{pct}%]"),
        format!("Δ RMST [{pct}%]"),
        format!("P(sooner) [{pct}%]"),
        "log-rank p".into(),
        "Holm p".into(),
        "Welch p".into(),
        "seeds for 80% power".into(),
    ];
    let rows: Vec<Vec<String>> = analysis
        .comparisons
        .iter()
        .map(|c| {
            vec![
                c.cell_id.to_string(),
                c.baseline_id.to_string(),
                c.metric.name().to_string(),
                interval(&c.delta_median, 1),
                interval(&c.delta_rmst, 1),
                interval(&c.prob_improvement, 3),
                fmt_p(c.logrank_p),
                fmt_p(c.p_holm),
                fmt_p(c.welch_p),
                c.seeds_for_80pct_power
                    .map_or("—".into(), |n| n.to_string()),
            ]
        })
        .collect();
    s.push_str(&markdown_table(&header, &rows));
    if !analysis.value_comparisons.is_empty() {
        let header = [
            "cell".to_string(),
            "baseline".into(),
            "measure".into(),
            format!("Δ mean [{pct}%]"),
            format!("P(better) [{pct}%]"),
            "Welch p".into(),
            "Holm p".into(),
        ];
        let rows: Vec<Vec<String>> = analysis
            .value_comparisons
            .iter()
            .map(|c| {
                vec![
                    c.cell_id.to_string(),
                    c.baseline_id.to_string(),
                    c.measure.name().to_string(),
                    interval(&c.delta_mean, 2),
                    interval(&c.prob_improvement, 3),
                    fmt_p(c.welch_p),
                    fmt_p(c.p_holm),
                ]
            })
            .collect();
        let _ = writeln!(s);
        s.push_str(&markdown_table(&header, &rows));
    }
    let _ = writeln!(s, "\n## Figures\n");
    for f in &model.figures {
        let _ = writeln!(
            s,
            "![{}](figures/{})\n\n*{}*\n",
            f.caption, f.file, f.caption
        );
    }
    methods(&mut s);
    s
}

fn summary_table(out: &mut String, model: &ReportModel, m: usize) {
    let analysis = &model.analysis;
    let metric = analysis.metrics[m];
    let horizon = analysis.horizons[m];
    let _ = writeln!(
        out,
        "\n**{}** ({}; horizon {}):\n",
        metric.label(model.meta.task),
        metric.unit(),
        fmt(horizon, 0)
    );
    let pct = model.percent();
    let header = [
        "cell".to_string(),
        "role".into(),
        "n".into(),
        format!("observed (Wilson {pct}%)"),
        format!("KM median [{pct}%]"),
        format!("RMST [BCa {pct}%]"),
        format!("ERT [{pct}%]"),
        format!("mean of observed only [t {pct}%]"),
    ];
    let rows: Vec<Vec<String>> = model
        .cells
        .iter()
        .map(|cell| {
            let s: &MetricSummary = &analysis.summaries[cell.id][m];
            vec![
                format!("{} {}", cell.id, cell_title(cell)),
                if cell.is_baseline() {
                    "baseline"
                } else {
                    "supervised"
                }
                .into(),
                s.n.to_string(),
                format!("{} ({})", s.n_observed, interval(&s.fraction, 3)),
                median(&s.km_median, horizon),
                interval(&s.rmst, 1),
                interval(&s.ert, 1),
                interval(&s.mean_observed, 1),
            ]
        })
        .collect();
    out.push_str(&markdown_table(&header, &rows));
}

fn paper_table(s: &mut String, model: &ReportModel) {
    let analysis = &model.analysis;
    let pct = model.percent();
    match model.meta.task {
        Task::Gridworld => {
            let Some(paper) = model.paper else {
                return;
            };
            let horizon = analysis.horizons[0];
            let m = |cell: usize, k: usize| median(&analysis.summaries[cell][k].km_median, horizon);
            let _ = writeln!(
                s,
                "\n### Paper vs here (ε = 0.1, α = 1, γ = 0.95, `paper` waypoints, f = 1)\n"
            );
            let rows = vec![
                vec![
                    format!("episodes to find the optimal path (median E_find [{pct}%])"),
                    "20 vs 30".into(),
                    m(paper.supervised, 1),
                    m(paper.baseline, 1),
                ],
                vec![
                    format!("episodes to convergence (median E_conv [{pct}%])"),
                    "—".into(),
                    m(paper.supervised, 0),
                    m(paper.baseline, 0),
                ],
            ];
            s.push_str(&markdown_table(
                &[
                    "quantity",
                    "paper",
                    "here: supervised",
                    "here: unsupervised",
                ],
                &rows,
            ));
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
            let mut rows: Vec<Vec<String>> = model
                .lq
                .iter()
                .map(|r| {
                    let paper = match r.variant {
                        LqVariant::Clamped => "250 (\"limited\" LQ)",
                        _ => "—",
                    };
                    let i = &r.battery.impulse;
                    vec![
                        r.label.clone(),
                        paper.into(),
                        show(i.catch),
                        show(i.steps_2deg),
                        show(i.steps_5deg),
                    ]
                })
                .collect();
            let metric_index = |m: Metric| analysis.metrics.iter().position(|&x| x == m);
            let (Some(catch), Some(r2), Some(r5)) = (
                metric_index(Metric::Catch),
                metric_index(Metric::Recovery2Deg),
                metric_index(Metric::Recovery5Deg),
            ) else {
                return;
            };
            for (cell, summaries) in model.cells.iter().zip(&analysis.summaries) {
                rows.push(vec![
                    format!(
                        "learned greedy policies of cell {} ({}), KM median over runs",
                        cell.id,
                        cell_title(cell)
                    ),
                    "30".into(),
                    median(&summaries[catch].km_median, analysis.horizons[catch]),
                    median(&summaries[r2].km_median, analysis.horizons[r2]),
                    median(&summaries[r5].km_median, analysis.horizons[r5]),
                ]);
            }
            s.push_str(&markdown_table(
                &[
                    "controller",
                    "paper",
                    "here: catch (25 steps within 2°)",
                    "here: recovery, 2° band",
                    "here: recovery, 5° band",
                ],
                &rows,
            ));
            let _ = writeln!(
                s,
                "\nThe paper's \"30 iterations\" for its RL agent is a time to catch the pole; its 250 for the \"limited\" LQ gives no weights (these are SPEC's Bryson weights). The learned policies are the greedy policies at the end of the budget, without exploration or supervisor."
            );
        }
    }
}

/// The final battery (SPEC §4) per cell, and the same tests for the LQ variants.
fn battery_table(out: &mut String, model: &ReportModel) {
    let analysis = &model.analysis;
    if analysis.measures.is_empty() {
        return;
    }
    let pct = model.percent();
    let _ = writeln!(
        out,
        "\n**Final battery** (the greedy policy at the end of the budget, no exploration, no supervisor; mean [t {pct}%] and median [bootstrap {pct}%] over runs):\n"
    );
    let mut header = vec!["cell".to_string()];
    header.extend(analysis.measures.iter().map(|m| m.label().to_string()));
    let mut rows: Vec<Vec<String>> = model
        .cells
        .iter()
        .map(|cell| {
            let mut row = vec![format!("{} {}", cell.id, cell_title(cell))];
            for v in &analysis.value_summaries[cell.id] {
                row.push(if v.n == 0 {
                    "—".into()
                } else {
                    format!(
                        "{}; median {}",
                        interval(&v.mean, 1),
                        interval(&v.median, 1)
                    )
                });
            }
            row
        })
        .collect();
    for r in &model.lq {
        let b = &r.battery;
        let mut row = vec![r.label.clone()];
        for m in &analysis.measures {
            row.push(match m {
                Measure::BalanceSteps => fmt(b.balance_steps, 1),
                Measure::TolerancePos => b.tolerance_pos.to_string(),
                Measure::ToleranceNeg => b.tolerance_neg.to_string(),
                Measure::SwingupSteps => b.swingup_steps_upright.to_string(),
                _ => "—".into(),
            });
        }
        rows.push(row);
    }
    out.push_str(&markdown_table(&header, &rows));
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
