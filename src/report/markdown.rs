//! report.md: what was run, the findings in plain language with their intervals, the tables, the
//! figures and the methods — rendered from the [`ReportModel`], computing nothing.

use std::fmt::Write as _;

use crate::format::markdown_table;
use crate::world::{Entry, Table};

use super::analysis::{AA_THRESHOLD, AaVerdict, MetricSummary, Pairing};
use super::model::{Figure, Placement, ReportModel};
use super::text::{capitalise, fmt, fmt_p, interval, median, power};

/// The text of report.md.
pub fn render(model: &ReportModel) -> String {
    let meta = &model.meta;
    let analysis = &model.analysis;
    let mut s = String::new();
    let _ = writeln!(s, "# srl report: {}\n", meta.name);
    if meta.draft {
        let _ = writeln!(
            s,
            "**DRAFT**: {} bootstrap resamples instead of the spec's; the intervals' last digits are not stable. `srl-sweep report DIR` writes the final report.\n",
            meta.bootstrap.resamples
        );
    }
    let _ = writeln!(s, "## What was run\n");
    match &model.sequential {
        None => {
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
        }
        Some(q) => {
            let per_cell = q.plan.per_cell();
            let _ = writeln!(
                s,
                "- task `{}`, {} cells, {} runs of {} episodes ({}–{} replicates per cell, by sequential replication); {} environment steps in all",
                meta.task.name(),
                model.cells.len(),
                meta.runs,
                meta.episodes,
                per_cell.iter().min().copied().unwrap_or(0),
                per_cell.iter().max().copied().unwrap_or(0),
                meta.env_steps
            );
            let _ = writeln!(
                s,
                "- sequential replication: a pilot of {} replicates per cell, then batches until each comparison's {}% interval of Δ RMST on `{}` has a half-width of at most {} (or a cell reaches {} replicates); see \"Sequential replication\" below",
                q.pilot,
                model.percent(),
                q.settings.metric,
                fmt(q.settings.delta_rmst, 3),
                q.settings.max_replicates
            );
        }
    }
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
                    capitalise(metric.label()),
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
            let mut line = format!("- {}", f.markdown());
            for w in &f.warnings {
                let _ = write!(line, " ⚠ {w}.");
            }
            let _ = writeln!(s, "{line}");
        }
        let _ = writeln!(s);
    }
    if let Some(aa) = &analysis.aa {
        let what = format!(
            "- A/A check: {} random half splits of cell {} (a baseline; {}) gave log-rank p < 0.05 in {} ({})",
            aa.splits,
            aa.cell_id,
            aa.metric.name(),
            aa.false_positives,
            interval(&aa.rate, 3),
        );
        let threshold = fmt(100.0 * AA_THRESHOLD, 0);
        let _ = match aa.verdict {
            AaVerdict::Consistent => writeln!(
                s,
                "{what}: the test's size on data like this is within the {threshold}% that correct reports stay under (docs/coverage.md)."
            ),
            AaVerdict::TooManyRejections => writeln!(
                s,
                "{what} ⚠ above the {threshold}% that correct reports stay under (docs/coverage.md): the log-rank's p-values are liberal on data like this."
            ),
            AaVerdict::Uninformative => writeln!(
                s,
                "{what}: uninformative — the cell has fewer than 10 events or a single value, so its splits cannot show how the test behaves."
            ),
        };
    }
    if !model.notes.is_empty() {
        let _ = writeln!(s);
        for (cell, _, note) in &model.notes {
            let _ = writeln!(s, "- ⚠ cell {cell}: {note}.");
        }
    }
    sequential_table(&mut s, model);
    if let Some(table) = &model.world.paper {
        world_table(&mut s, model, table);
    }
    let headline: Vec<&Figure> = model
        .figures
        .iter()
        .filter(|f| f.placement == Placement::Findings)
        .collect();
    if !headline.is_empty() {
        let _ = writeln!(s, "\n### Across the swept axes\n");
        for f in headline {
            figure(&mut s, f);
        }
    }
    let _ = writeln!(s, "\n## Cells\n");
    for m in 0..analysis.metrics.len() {
        summary_table(&mut s, model, m);
    }
    if let Some(table) = &model.world.battery {
        world_table(&mut s, model, table);
    }
    let _ = writeln!(
        s,
        "\n## Supervised against baseline (independent samples)\n"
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
        "seeds for 80% power (log-rank)".into(),
        "pairing ρ (paired/unpaired var.)".into(),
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
                c.seeds_for_80pct_power.map_or("—".into(), power),
                pairing(&c.pairing),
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
            "pairing ρ (paired/unpaired var.)".into(),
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
                    pairing(&c.pairing),
                ]
            })
            .collect();
        let _ = writeln!(s);
        s.push_str(&markdown_table(&header, &rows));
    }
    let _ = writeln!(s, "\n## Figures\n");
    for f in model
        .figures
        .iter()
        .filter(|f| f.placement == Placement::Figures)
    {
        figure(&mut s, f);
    }
    methods(&mut s);
    s
}

/// A figure, its caption below it.
fn figure(s: &mut String, f: &Figure) {
    let _ = writeln!(
        s,
        "![{}](figures/{})\n\n*{}*\n",
        f.caption, f.file, f.caption
    );
}

/// "0.003 (0.997)": the correlation of paired runs and the paired over unpaired variance.
fn pairing(p: &Pairing) -> String {
    if p.correlation.is_finite() {
        format!("{:.3} ({:.3})", p.correlation, p.variance_ratio)
    } else {
        "—".into()
    }
}

fn summary_table(out: &mut String, model: &ReportModel, m: usize) {
    let analysis = &model.analysis;
    let metric = analysis.metrics[m];
    let horizon = analysis.horizons[m];
    let _ = writeln!(
        out,
        "\n**{}** ({}; horizon {}):\n",
        metric.label(),
        metric.unit(),
        fmt(horizon, 0)
    );
    let pct = model.percent();
    let header = [
        "cell".to_string(),
        "role".into(),
        "n".into(),
        format!("observed (Agresti–Coull {pct}%)"),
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
                format!("{} {}", cell.id, cell.title()),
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

/// The plan of sequential replication beside what it achieved.
fn sequential_table(s: &mut String, model: &ReportModel) {
    let Some(q) = &model.sequential else {
        return;
    };
    let _ = writeln!(s, "\n### Sequential replication\n");
    let rows: Vec<Vec<String>> = q
        .comparisons
        .iter()
        .map(|p| {
            let runs = |cell: usize| q.plan.replicates(cell).to_string();
            let reached = if p.final_halfwidth <= q.settings.delta_rmst {
                "yes"
            } else if p.capped {
                "no: max_replicates reached"
            } else {
                "no"
            };
            vec![
                p.cell_id.to_string(),
                p.baseline_id.to_string(),
                fmt(p.pilot_halfwidth, 3),
                format!("{} / {}", runs(p.cell_id), runs(p.baseline_id)),
                fmt(p.final_halfwidth, 3),
                reached.into(),
            ]
        })
        .collect();
    let _ = writeln!(
        s,
        "{} batches; a comparison short of its target grows to ⌈n·(h/target)²⌉ per cell (at least 20% more) until it reaches it or max_replicates. The rule reads the interval's width only, never where it lies.\n",
        q.batches
    );
    s.push_str(&markdown_table(
        &[
            "cell",
            "baseline",
            "pilot half-width",
            "replicates (supervised / baseline)",
            "final half-width",
            "target reached",
        ],
        &rows,
    ));
}

/// A table of the world's, its entries filled in from the report's estimates.
fn world_table(s: &mut String, model: &ReportModel, table: &Table) {
    let analysis = &model.analysis;
    if !table.heading.is_empty() {
        let _ = writeln!(s, "\n### {}\n", table.heading);
    }
    if let Some(lead) = &table.lead {
        let _ = writeln!(s, "\n{lead}\n");
    }
    let entry = |e: &Entry| match e {
        Entry::Text(t) => t.clone(),
        Entry::Median { cell, metric } => {
            let m = analysis.metric_index_named(metric);
            median(
                &analysis.summaries[*cell][m].km_median,
                analysis.horizons[m],
            )
        }
        Entry::MeanMedian { cell, measure } => {
            let Some(m) = analysis.measures.iter().position(|x| x.name() == *measure) else {
                return "—".into();
            };
            let v = &analysis.value_summaries[*cell][m];
            if v.n == 0 {
                "—".into()
            } else {
                format!(
                    "{}; median {}",
                    interval(&v.mean, 1),
                    interval(&v.median, 1)
                )
            }
        }
        Entry::CellTitle { cell } => format!("{cell} {}", model.cells[*cell].title()),
    };
    let rows: Vec<Vec<String>> = table
        .rows
        .iter()
        .map(|row| row.iter().map(entry).collect())
        .collect();
    s.push_str(&markdown_table(&table.header, &rows));
    if let Some(note) = &table.note {
        let _ = writeln!(s, "\n{note}");
    }
}

fn methods(s: &mut String) {
    let _ = writeln!(s, "## Methods\n");
    let _ = writeln!(
        s,
        "- A run that never converges within the budget is **censored** at the budget: it is neither dropped nor averaged as if it had converged then. Time-to-event metrics use Kaplan–Meier; medians come with the Brookmeyer–Crowley interval from log-log pointwise bands and are reported as \"> budget\" when fewer than half the runs converged. On integer times (episodes, steps) that interval is conservative: the coverage harness measures 96–100% for a nominal 95% (docs/coverage.md)."
    );
    let _ = writeln!(
        s,
        "- RMST is the restricted mean to the horizon (the area under the Kaplan–Meier curve, i.e. E[min(T, horizon)]), with a BCa bootstrap interval; where no run had the event its interval is the Clopper–Pearson bound τ·(1 − p̂ᵤ) ≤ RMST ≤ τ, and with fewer than 5 events its lower end is widened to that bound. ERT = RMST / converged fraction, with a BCa interval (∞ where resamples without an event make it unbounded); the converged fraction has the Agresti–Coull interval (never below 93.4% coverage at any p with 30 runs, where Wilson's dips to 84%; conservative for fractions below 2% or above 98%); \"mean of observed only\" (Student t) is over converged runs only."
    );
    let _ = writeln!(
        s,
        "- Comparisons treat a supervised cell and its baseline as **independent samples** and resample each on its own: percentile intervals for the difference of medians, two-sample BCa for the RMST difference and P(sooner). Runs of the same replicate share their environment and exploration seeds, but that buys nothing: the last column of the comparison table measures it (the correlation of the pairs' restricted values and the paired over the unpaired variance of the difference, near 0 and 1). P(supervised converges sooner) counts ties ½ and scores censored pairs by Gehan's rule; near 0 or 1 (fewer than one discordant run expected in the smaller arm) no interval holds its coverage and it is flagged. The log-rank test (1 df) gives the p-values, Holm-adjusted over every test in this report and printed no smaller than 1e-15; Welch's t is shown only where neither sample is censored."
    );
    let _ = writeln!(
        s,
        "- Seeds for 80% power are for the log-rank at α = 0.05, by simulation: both arms are resampled at a candidate size, the rejections of 400 simulated sweeps counted, and the size searched (Schoenfeld's approximation to start, then bisection to 2%); never below the 3 runs per arm at which the log-rank can reject at all. The A/A check splits the largest baseline cell in random halves and counts log-rank p < 0.05, the test's size on data like this; it warns above 10% (with at least 10 events), a level fewer than 1% of correct reports exceed in every regime the coverage harness measured (docs/coverage.md)."
    );
    let _ = writeln!(
        s,
        "- A resample is drawn as multiplicities over the sample's distinct values (n uniform indices, or sequential binomials where n is large), from Xoshiro256++ seeded by the recorded seed mixed with a stable key of the estimate, so the report is byte-identical for the same runs."
    );
}
