//! The coverage harness: do the report's 95% intervals cover 95% on the harness's own data?
//!
//! For each regime (a map, its waypoints and a budget, chosen so that the baseline's runs are
//! rarely, a quarter, half or almost always censored), trains a large pool of supervised and
//! baseline runs of the grid world and takes its estimates as the truth; then trains many
//! independent small sweeps of n runs per cell, computes each report interval exactly as
//! `srl-sweep report` does ([`summarise`], [`compare`], [`aa_check`]) and counts how often it
//! covers the truth. Every interval's coverage is printed with its Wilson interval, beside the
//! coverage of the intervals the report does not flag and the share it flags.
//!
//! Run: `cargo bench --bench coverage` (about 10 minutes on 2 cores). Environment:
//! `SRL_COVERAGE_TRUTH` (runs per cell for the truth, default 200 000), `SRL_COVERAGE_REPORTS`
//! (reports per regime and n, default 1 000), `SRL_COVERAGE_N` (comma-separated n, default
//! `30,100`), `SRL_COVERAGE_B` (bootstrap resamples, default the report's 10 000),
//! `SRL_COVERAGE_REGIMES` (comma-separated names, default all). The measured table is in
//! docs/coverage.md.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use srl::report::Metric;
use srl::report::analysis::{AaVerdict, Caveat, Interval, aa_check, compare, summarise};
use srl::report::sequential::next_size;
use srl::spec::{Section, Spec};
use srl::stats::bootstrap::BootstrapConfig;
use srl::stats::compare::probability_of_improvement;
use srl::stats::{KaplanMeier, TimeToEvent, wilson};
use srl::sweep::Experiment;
use srl::world::grid::Grid;

/// A second map: open on the left, a wall with one gap on the right, advice at three turns.
const SECOND_MAP: &str = "[gridworld]\nmap = \"\"\"\n\
S.........\n\
..........\n\
..######..\n\
..#....#..\n\
..#.##.#..\n\
..#.#G.#..\n\
..#.#..#..\n\
..#.####..\n\
..#.......\n\
..........\n\"\"\"\n\
waypoints = \"turns\"\n\
[waypoints.turns]\nadvice = [[0, 0, \"down\"], [9, 0, \"right\"], [8, 3, \"up\"]]\n";

/// One setting: a map (the paper's, or [`SECOND_MAP`]) and a budget.
#[derive(Clone, Copy)]
struct Regime {
    name: &'static str,
    second_map: bool,
    budget: u32,
}

const REGIMES: [Regime; 6] = [
    Regime {
        name: "paper-150 (no censoring)",
        second_map: false,
        budget: 150,
    },
    Regime {
        name: "paper-44 (baseline 28% censored)",
        second_map: false,
        budget: 44,
    },
    Regime {
        name: "paper-39 (baseline ~50% censored)",
        second_map: false,
        budget: 39,
    },
    Regime {
        name: "paper-25 (baseline events ~7%)",
        second_map: false,
        budget: 25,
    },
    Regime {
        name: "second-300 (little censoring)",
        second_map: true,
        budget: 300,
    },
    Regime {
        name: "second-heavy (heavy censoring)",
        second_map: true,
        budget: 0,
    },
];

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The e_conv observations of `runs` runs per cell of `regime` from master seed `seed`:
/// (supervised, baseline).
fn pool(
    regime: &Regime,
    budget: u32,
    seed: u64,
    runs: u32,
) -> (Vec<TimeToEvent>, Vec<TimeToEvent>) {
    let waypoints = if regime.second_map { "turns" } else { "paper" };
    let mut text = format!(
        "task = \"gridworld\"\nseed = {seed}\nreplicates = 1\nepisodes = {budget}\n\
         [sweep]\nsupervisor_fraction = [0.0, 1.0]\nwaypoints = [\"{waypoints}\"]\n"
    );
    if regime.second_map {
        text.push_str(SECOND_MAP);
    }
    let spec =
        Spec::parse(&text, Path::new("coverage.toml"), &Section::ALL, &[]).expect("a valid spec");
    let experiment = Experiment::new(spec).expect("an experiment");
    let cells = experiment.cells();
    let observe = |cell| -> Vec<TimeToEvent> {
        let training = experiment
            .world_as::<Grid>()
            .expect("a grid experiment")
            .training(experiment.spec(), cell);
        (0..runs)
            .into_par_iter()
            .map(
                |r| match training.run(&experiment.seeds(cell, r), |_| {}).e_conv {
                    Some(e) => TimeToEvent::event(f64::from(e)),
                    None => TimeToEvent::censored(f64::from(budget)),
                },
            )
            .collect()
    };
    let base = cells.iter().find(|c| c.is_baseline()).expect("a baseline");
    let sup = cells
        .iter()
        .find(|c| !c.is_baseline())
        .expect("a supervised cell");
    (observe(sup), observe(base))
}

/// The budget of the second map's heavy-censoring regime: where about 40% of its baseline's
/// runs converge (found on a small pilot, so that the regime does not depend on guesswork).
fn heavy_budget(regime: &Regime) -> u32 {
    let mut budget = 20;
    loop {
        let (_, base) = pool(regime, budget, 1, 2_000);
        let fraction = base.iter().filter(|o| o.observed).count() as f64 / base.len() as f64;
        if fraction >= 0.4 || budget >= 300 {
            return budget;
        }
        budget += 5;
    }
}

/// One report's intervals as (which, interval, truth), and its A/A rejections and verdict.
type ReportCoverage = (Vec<(usize, Interval, f64)>, (u32, AaVerdict));

/// True values of one cell.
struct ArmTruth {
    fraction: f64,
    median: Option<f64>,
    rmst: f64,
    ert: f64,
    mean_observed: f64,
}

fn arm_truth(obs: &[TimeToEvent], tau: f64) -> ArmTruth {
    let km = KaplanMeier::fit(obs);
    let events: Vec<f64> = obs.iter().filter(|o| o.observed).map(|o| o.time).collect();
    let fraction = events.len() as f64 / obs.len() as f64;
    let rmst = km.restricted_mean(tau);
    ArmTruth {
        fraction,
        median: km.median(),
        rmst,
        ert: rmst / fraction,
        mean_observed: events.iter().sum::<f64>() / events.len() as f64,
    }
}

/// Coverage tallies of one interval.
#[derive(Default, Clone)]
struct Tally {
    reports: u32,
    covered: u32,
    flagged: u32,
    flagged_covered: u32,
    undefined: u32,
    width: f64,
    caveats: BTreeMap<&'static str, u32>,
}

impl Tally {
    fn add(&mut self, i: &Interval, truth: f64) {
        self.reports += 1;
        // An open end (NaN where the band never reaches ½, as "> horizon") is unbounded.
        let lo = if i.lo.is_nan() && i.hi.is_finite() {
            f64::NEG_INFINITY
        } else {
            i.lo
        };
        let hi = if i.hi.is_nan() && i.lo.is_finite() {
            f64::INFINITY
        } else {
            i.hi
        };
        if lo.is_nan() || hi.is_nan() {
            self.undefined += 1;
            if let Some(c) = i.caveat {
                *self.caveats.entry(caveat_name(c)).or_default() += 1;
            }
            return;
        }
        let covered = lo <= truth && truth <= hi;
        self.covered += u32::from(covered);
        if hi.is_finite() && lo.is_finite() {
            self.width += hi - lo;
        }
        if let Some(c) = i.caveat {
            self.flagged += 1;
            self.flagged_covered += u32::from(covered);
            *self.caveats.entry(caveat_name(c)).or_default() += 1;
        }
    }

    fn row(&self, what: &str) -> String {
        let defined = self.reports - self.undefined;
        let rate = |k: u32, n: u32| {
            if n == 0 {
                "—".to_string()
            } else {
                let ci = wilson(u64::from(k), u64::from(n), 0.95);
                format!(
                    "{:.1}% [{:.1}, {:.1}]",
                    100.0 * f64::from(k) / f64::from(n),
                    100.0 * ci.lower_bound,
                    100.0 * ci.upper_bound
                )
            }
        };
        let unflagged = defined - self.flagged;
        let caveats: Vec<String> = self
            .caveats
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        format!(
            "| {what} | {} | {} | {} | {:.2} | {} |",
            rate(self.covered, defined),
            rate(self.covered - self.flagged_covered, unflagged),
            if defined > 0 {
                format!(
                    "{:.1}%",
                    100.0 * f64::from(self.flagged) / f64::from(defined)
                )
            } else {
                "—".into()
            },
            if defined > 0 {
                self.width / f64::from(defined)
            } else {
                f64::NAN
            },
            if caveats.is_empty() && self.undefined == 0 {
                "—".to_string()
            } else {
                format!("{} (undefined {})", caveats.join(", "), self.undefined)
            },
        )
    }
}

/// Sequential replication from a pilot of `n` runs per cell, with a target half-width of half
/// the pilot's mean, at most 8n: coverage of the final Δ RMST interval and the runs it took.
#[allow(clippy::too_many_arguments)]
fn sequential(
    regime: &Regime,
    budget: u32,
    tau: f64,
    n: u32,
    reports: u32,
    resamples: u32,
    pilot: &BTreeMap<usize, Tally>,
    truth: f64,
) {
    let Some(t) = pilot.get(&20) else {
        return;
    };
    let defined = t.reports - t.undefined;
    if defined == 0 || t.width <= 0.0 {
        return;
    }
    let target = t.width / f64::from(defined) / 4.0;
    let max = 8 * n;
    let (sup_all, base_all) = pool(regime, budget, 9_000_017 + u64::from(n), max * reports);
    let results: Vec<(Interval, u32, bool)> = (0..reports as usize)
        .into_par_iter()
        .map(|r| {
            let start = r * max as usize;
            let cfg = BootstrapConfig {
                resamples,
                confidence: 0.95,
                seed: 5_000 + r as u64,
            };
            let mut size = n;
            loop {
                let range = start..start + size as usize;
                let c = compare(
                    (1, 0),
                    &sup_all[range.clone()],
                    &base_all[range],
                    (Metric::E_CONV, tau),
                    &cfg,
                    None,
                );
                let h = (c.delta_rmst.hi - c.delta_rmst.lo) / 2.0;
                match next_size(size, h, target, max) {
                    Some(next) => size = next,
                    None => return (c.delta_rmst, size, h <= target),
                }
            }
        })
        .collect();
    let mut tally = Tally::default();
    let mut sizes: Vec<u32> = Vec::new();
    let mut reached = 0;
    for (i, size, ok) in &results {
        tally.add(i, truth);
        sizes.push(*size);
        reached += u32::from(*ok);
    }
    sizes.sort_unstable();
    println!(
        "Sequential replication (pilot {n}, target half-width {target:.3} = a quarter of the pilot's mean width, at most {max} per cell): {} reached the target; runs per cell median {}, 90th percentile {}, max {}.\n",
        reached,
        sizes[sizes.len() / 2],
        sizes[sizes.len() * 9 / 10],
        sizes[sizes.len() - 1]
    );
    println!("| interval | coverage [95%] | coverage unflagged | flagged | mean width | caveats |");
    println!("| --- | --- | --- | --- | --- | --- |");
    println!("{}\n", tally.row("Δ RMST after sequential replication"));
}

fn caveat_name(c: Caveat) -> &'static str {
    srl::named::Named::name(c)
}

fn main() {
    let truth_runs: u32 = env_or("SRL_COVERAGE_TRUTH", 200_000);
    let reports: u32 = env_or("SRL_COVERAGE_REPORTS", 1_000);
    let resamples: u32 = env_or("SRL_COVERAGE_B", 10_000);
    let sizes: Vec<u32> = std::env::var("SRL_COVERAGE_N")
        .unwrap_or_else(|_| "30,100".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let only: Option<Vec<String>> = std::env::var("SRL_COVERAGE_REGIMES")
        .ok()
        .map(|v| v.split(',').map(|s| s.trim().to_string()).collect());
    println!("# Coverage of srl's 95% intervals\n");
    println!(
        "Truth from {truth_runs} runs per cell; {reports} independent reports per regime and n; B = {resamples}; e_conv (episodes to convergence), ε = 0.1, α = 1, γ = 0.95, f = 1 against f = 0.\n"
    );
    let started = Instant::now();
    for regime in REGIMES {
        if only
            .as_ref()
            .is_some_and(|o| !o.iter().any(|n| regime.name.starts_with(n.as_str())))
        {
            continue;
        }
        let budget = if regime.budget == 0 {
            heavy_budget(&regime)
        } else {
            regime.budget
        };
        let tau = f64::from(budget);
        let (sup_pool, base_pool) = pool(&regime, budget, 20_261_215, truth_runs);
        let (ts, tb) = (arm_truth(&sup_pool, tau), arm_truth(&base_pool, tau));
        let true_p = probability_of_improvement(&sup_pool, &base_pool);
        let true_delta_rmst = ts.rmst - tb.rmst;
        let true_delta_median = match (ts.median, tb.median) {
            (Some(a), Some(b)) => Some(a - b),
            _ => None,
        };
        println!("## {} — budget {budget}\n", regime.name);
        println!(
            "Truth: supervised converged {:.3}, median {}, RMST {:.3}; baseline converged {:.3}, median {}, RMST {:.3}; Δ RMST {:.3}; P(sooner) {:.4}.\n",
            ts.fraction,
            ts.median.map_or("> budget".into(), |m| m.to_string()),
            ts.rmst,
            tb.fraction,
            tb.median.map_or("> budget".into(), |m| m.to_string()),
            tb.rmst,
            true_delta_rmst,
            true_p
        );
        for &n in &sizes {
            let sample_seed = 1_000_003 + u64::from(n);
            let (sup_all, base_all) = pool(&regime, budget, sample_seed, n * reports);
            let results: Vec<ReportCoverage> = (0..reports as usize)
                .into_par_iter()
                .map(|r| {
                    let range = r * n as usize..(r + 1) * n as usize;
                    let (sup, base) = (&sup_all[range.clone()], &base_all[range]);
                    let cfg = BootstrapConfig {
                        resamples,
                        confidence: 0.95,
                        seed: 77 + r as u64,
                    };
                    let s = summarise(sup, tau, &cfg, "cell=1;metric=e_conv");
                    let b = summarise(base, tau, &cfg, "cell=0;metric=e_conv");
                    let c = compare((1, 0), sup, base, (Metric::E_CONV, tau), &cfg, None);
                    let (hits, _, verdict) = aa_check(base, 1_000, &cfg, "cell=0;metric=e_conv");
                    let mut out = Vec::new();
                    for (k, (m, t)) in [(&s, &ts), (&b, &tb)].into_iter().enumerate() {
                        let o = 10 * k;
                        out.push((o, m.fraction, t.fraction));
                        if let Some(med) = t.median {
                            out.push((o + 1, m.km_median, med));
                        }
                        out.push((o + 2, m.rmst, t.rmst));
                        if t.fraction > 0.0 {
                            out.push((o + 3, m.ert, t.ert));
                            if m.n_observed >= 2 {
                                out.push((o + 4, m.mean_observed, t.mean_observed));
                            }
                        }
                    }
                    out.push((20, c.delta_rmst, true_delta_rmst));
                    if let Some(d) = true_delta_median {
                        out.push((21, c.delta_median, d));
                    }
                    out.push((22, c.prob_improvement, true_p));
                    (out, (hits, verdict))
                })
                .collect();
            let mut tallies: BTreeMap<usize, Tally> = BTreeMap::new();
            let mut aa_rates = Vec::new();
            let mut aa_warned = 0;
            let mut aa_uninformative = 0;
            for (items, (hits, verdict)) in &results {
                for (k, i, truth) in items {
                    tallies.entry(*k).or_default().add(i, *truth);
                }
                aa_rates.push(f64::from(*hits) / 1_000.0);
                aa_warned += u32::from(*verdict == AaVerdict::TooManyRejections);
                aa_uninformative += u32::from(*verdict == AaVerdict::Uninformative);
            }
            let informative: Vec<f64> = results
                .iter()
                .filter(|(_, (_, v))| *v != AaVerdict::Uninformative)
                .map(|(_, (h, _))| f64::from(*h) / 1_000.0)
                .collect();
            let above: Vec<String> = [0.07, 0.08, 0.09, 0.10]
                .iter()
                .map(|&t| {
                    let k = informative.iter().filter(|&&r| r > t).count();
                    format!(
                        "> {t}: {:.1}%",
                        100.0 * k as f64 / informative.len().max(1) as f64
                    )
                })
                .collect();
            aa_rates.sort_by(f64::total_cmp);
            println!("### n = {n} runs per cell\n");
            println!(
                "| interval | coverage [95%] | coverage unflagged | flagged | mean width | caveats |"
            );
            println!("| --- | --- | --- | --- | --- | --- |");
            let names = [
                (0, "supervised: converged fraction (Agresti–Coull)"),
                (1, "supervised: KM median (Brookmeyer–Crowley)"),
                (2, "supervised: RMST (BCa)"),
                (3, "supervised: ERT (BCa)"),
                (4, "supervised: mean of observed (t)"),
                (10, "baseline: converged fraction (Agresti–Coull)"),
                (11, "baseline: KM median (Brookmeyer–Crowley)"),
                (12, "baseline: RMST (BCa)"),
                (13, "baseline: ERT (BCa)"),
                (14, "baseline: mean of observed (t)"),
                (20, "Δ RMST (two-sample BCa)"),
                (21, "Δ median (percentile)"),
                (22, "P(sooner) (two-sample BCa)"),
            ];
            for (k, name) in names {
                if let Some(t) = tallies.get(&k) {
                    println!("{}", t.row(name));
                }
            }
            let q = |p: f64| aa_rates[((aa_rates.len() - 1) as f64 * p).round() as usize];
            println!(
                "\nA/A on the baseline (1 000 half splits per report): rate median {:.3}, 95th percentile {:.3}, max {:.3}; warned in {} of {reports} reports ({:.1}%), uninformative in {aa_uninformative}; informative reports with a rate {}.\n",
                q(0.5),
                q(0.95),
                q(1.0),
                aa_warned,
                100.0 * f64::from(aa_warned) / f64::from(reports),
                above.join(", ")
            );
            if n == sizes[0] {
                sequential(
                    &regime,
                    budget,
                    tau,
                    n,
                    reports,
                    resamples,
                    &tallies,
                    true_delta_rmst,
                );
            }
        }
    }
    eprintln!("coverage harness: {:.0} s", started.elapsed().as_secs_f64());
}
