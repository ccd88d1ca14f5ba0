//! The numbers of a report: per-cell summaries of each time-to-event metric, supervised-vs-
//! baseline comparisons of independent samples, and the A/A check (SPEC §6).
//!
//! Every bootstrap draws from a generator keyed by the recorded seed and a stable name of the
//! estimate, and the jobs are reduced in a fixed order, so the numbers do not depend on threads.
//! Resamples are multiplicities over a sample's distinct values ([`crate::stats::resample`]),
//! so their cost does not grow with the number of runs.

use rand_distr::{Distribution, Hypergeometric};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::named::Named;

use crate::seed::{mix, stable_key};
use crate::stats::bootstrap::{
    BootstrapConfig, acceleration, bca_interval, expanded_confidence, percentile_interval,
};
pub use crate::stats::compare::Pairing;
use crate::stats::compare::{at_boundary, holm, probability_of_improvement, welch_t_test};
use crate::stats::power::{PowerSearch, SeedsForPower, log_rank_seeds};
use crate::stats::resample::{
    Categories, Ranks, Resampler, log_rank_counts, probability_below, probability_below_jackknife,
};
use crate::stats::{TimeToEvent, clopper_pearson, log_rank, modified_wilson, t_interval, wilson};
use crate::sweep::{Cell, Experiment, RunRecord};

pub use super::interval::{Caveat, Interval};
use super::metric::{Measure, Metric};
use super::values::{ValueComparison, ValueSummary, compare_values, summarise_values};

/// Below this many events a bootstrap interval of a time-to-event estimate carries
/// [`Caveat::FewEvents`].
pub const FEW_EVENTS: u64 = 5;

/// One metric of one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricSummary {
    /// Runs.
    pub n: u64,
    /// Runs whose event was observed.
    pub n_observed: u64,
    /// Observed fraction with its modified Wilson interval.
    pub fraction: Interval,
    /// Kaplan–Meier median with its log-log (Brookmeyer–Crowley) interval; NaN = not reached.
    pub km_median: Interval,
    /// Restricted mean to the horizon with its BCa bootstrap interval.
    pub rmst: Interval,
    /// Expected running time RMST / fraction with its BCa bootstrap interval.
    pub ert: Interval,
    /// Mean over observed runs only, with its t-interval.
    pub mean_observed: Interval,
    /// The Kaplan–Meier curve: (time, S, lower band, upper band).
    pub curve: Vec<(f64, f64, f64, f64)>,
    /// Observed values, sorted (for distribution plots).
    pub observed_values: Vec<f64>,
}

/// One metric of a supervised cell against its baseline, as independent samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The supervised cell.
    pub cell_id: usize,
    /// Its baseline.
    pub baseline_id: usize,
    /// The metric.
    pub metric: Metric,
    /// Its horizon.
    pub horizon: f64,
    /// Runs of the supervised cell.
    pub n_supervised: u64,
    /// Runs of the baseline.
    pub n_baseline: u64,
    /// KM median supervised − baseline, percentile bootstrap interval (NaN where a median is
    /// not reached).
    pub delta_median: Interval,
    /// RMST supervised − baseline, two-sample BCa bootstrap interval.
    pub delta_rmst: Interval,
    /// P(supervised sooner than baseline), ties ½, Gehan scoring; two-sample BCa interval.
    pub prob_improvement: Interval,
    /// Log-rank χ².
    pub logrank_chi2: f64,
    /// Log-rank p-value.
    pub logrank_p: f64,
    /// Welch's p on the raw values when neither sample is censored, else NaN.
    pub welch_p: f64,
    /// Holm-adjusted log-rank p across the sweep's comparisons.
    pub p_holm: f64,
    /// Replicates per cell for 80% power of the log-rank at α = 0.05, by simulation (`None`:
    /// not computed, as in the coverage harness).
    pub seeds_for_80pct_power: Option<SeedsForPower>,
    /// What pairing by replicate would have bought.
    pub pairing: Pairing,
}

/// The A/A check on one baseline cell: the log-rank on random halves of one sample, whose
/// rejection rate is the test's size on data like this.
#[derive(Debug, Clone, PartialEq)]
pub struct AaCheck {
    /// The cell split.
    pub cell_id: usize,
    /// The metric tested.
    pub metric: Metric,
    /// Random half splits.
    pub splits: u32,
    /// Splits with log-rank p < 0.05.
    pub false_positives: u32,
    /// Their fraction with its Wilson interval (over splits of this one sample).
    pub rate: Interval,
    /// What the rate says.
    pub verdict: AaVerdict,
}

/// What an A/A rate says about the log-rank on this data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AaVerdict {
    /// At or below the calibrated threshold: no sign that the test rejects too often.
    Consistent,
    /// Above it: the log-rank's p-values are liberal on data like this.
    TooManyRejections,
    /// The split halves cannot differ (every run has the same value) or hold too few events
    /// ([`AA_MIN_EVENTS`]) for the rate to mean anything: the check tests nothing.
    Uninformative,
}

/// Fewer events than this make the A/A check uninformative: a split of a handful of events
/// rejects in either none or a tenth of the splits, whatever the pipeline does.
pub const AA_MIN_EVENTS: u64 = 10;

/// The A/A rate above which the report warns. Half-splits of one sample are not independent
/// trials, so a binomial test on them cries wolf; this threshold is calibrated instead on correct
/// reports by the coverage harness (`cargo bench --bench coverage`; docs/coverage.md), where
/// fewer than 5% of correct reports exceed it in every regime measured.
pub const AA_THRESHOLD: f64 = 0.08;

/// Everything computed.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Metrics, in report order.
    pub metrics: Vec<Metric>,
    /// Their horizons.
    pub horizons: Vec<f64>,
    /// `summaries[cell][metric]`.
    pub summaries: Vec<Vec<MetricSummary>>,
    /// Comparisons, by supervised cell then metric.
    pub comparisons: Vec<Comparison>,
    /// Value measures (cart-pole), in report order.
    pub measures: Vec<Measure>,
    /// `value_summaries[cell][measure]`.
    pub value_summaries: Vec<Vec<ValueSummary>>,
    /// Value comparisons, by supervised cell then measure.
    pub value_comparisons: Vec<ValueComparison>,
    /// The A/A check, when there is a baseline with at least 4 runs.
    pub aa: Option<AaCheck>,
}

/// The bootstrap settings of `spec`'s `[report]` table.
pub fn bootstrap_config(spec: &crate::spec::Spec) -> BootstrapConfig {
    BootstrapConfig {
        resamples: spec.report.bootstrap_resamples,
        confidence: spec.report.confidence,
        seed: spec.report.bootstrap_seed,
    }
}

/// Summarises `obs` (one cell, one metric).
pub fn summarise(
    obs: &[TimeToEvent],
    horizon: f64,
    cfg: &BootstrapConfig,
    key: &str,
) -> MetricSummary {
    let cats = Categories::new(obs);
    let n = cats.n();
    let events = cats.events(cats.counts());
    let fraction_ci = modified_wilson(events, n, cfg.confidence);
    let km = cats.kaplan_meier(cats.counts());
    let (median_lo, median_hi) = km.median_interval(cfg.confidence);
    let km_median = Interval::new(
        km.median().unwrap_or(f64::NAN),
        median_lo.unwrap_or(f64::NAN),
        median_hi.unwrap_or(f64::NAN),
    );
    let tau = horizon;
    let rmst_hat = km.restricted_mean(tau);
    let ert_of = |rmst: f64, n: u64, events: u64| {
        if events > 0 {
            rmst * n as f64 / events as f64
        } else {
            f64::INFINITY
        }
    };
    let ert_hat = ert_of(rmst_hat, n, events);
    let mut rmst = Interval::point(rmst_hat);
    let mut ert = Interval::point(if events > 0 { ert_hat } else { f64::NAN });
    // Events at the horizon leave the restricted mean untouched: only earlier ones inform it.
    let informative: u64 = (0..cats.len())
        .filter(|&k| cats.observed()[k] && cats.times()[k] < tau)
        .map(|k| cats.counts()[k])
        .sum();
    let level = expanded_confidence(cfg.confidence, n);
    if n >= 2 {
        let resampler = Resampler::new(cats.counts());
        let mut rng = cfg.rng(&format!("{key};summary"));
        let mut counts = vec![0; cats.len()];
        let mut rmst_reps = Vec::with_capacity(cfg.resamples as usize);
        let mut ert_reps = Vec::with_capacity(cfg.resamples as usize);
        for _ in 0..cfg.resamples {
            resampler.draw(&mut rng, &mut counts);
            let r = cats.restricted_mean(&counts, tau);
            rmst_reps.push(r);
            ert_reps.push(ert_of(r, n, cats.events(&counts)));
        }
        let jack = cats.jackknife(|c| cats.restricted_mean(c, tau));
        let (lo, hi) = bca_interval(rmst_hat, &mut rmst_reps, acceleration(&[&jack]), level);
        rmst = Interval::new(rmst_hat, lo, hi);
        // What few or no events allow: S(t) ≥ S(τ⁻) below τ, so RMST ≥ τ·(1 − F(τ⁻)), with
        // F(τ⁻) = P(T < τ) at most its Clopper–Pearson upper end from the events before τ.
        let bound = tau * (1.0 - clopper_pearson(informative, n, cfg.confidence).upper_bound);
        if informative < FEW_EVENTS {
            rmst.lo = rmst.lo.min(bound);
            rmst.hi = rmst.hi.max(rmst_hat);
            rmst = rmst.with(if informative == 0 {
                Caveat::NoEvents
            } else {
                Caveat::FewEvents
            });
        }
        if events == 0 {
            ert = ert.with(Caveat::NoEvents);
        } else {
            let jack =
                cats.jackknife(|c| ert_of(cats.restricted_mean(c, tau), n - 1, cats.events(c)));
            let a = acceleration(&[&jack]);
            let (lo, hi) = if a.is_finite() {
                bca_interval(ert_hat, &mut ert_reps, a, level)
            } else {
                // One event: leaving it out leaves none, so no acceleration; percentile.
                percentile_interval(&mut ert_reps, level)
            };
            ert = Interval::new(ert_hat, lo, hi);
            if events < FEW_EVENTS {
                ert = ert.with(Caveat::FewEvents);
            }
        }
        rmst = rmst.flag_zero_width();
        ert = ert.flag_zero_width();
        if rmst.lo.is_nan() && rmst.caveat.is_none() {
            rmst = rmst.with(Caveat::Undefined);
        }
    } else {
        rmst = rmst.with(Caveat::OneReplicate);
        ert = ert.with(Caveat::OneReplicate);
    }
    let mut observed_values: Vec<f64> = obs.iter().filter(|o| o.observed).map(|o| o.time).collect();
    observed_values.sort_by(f64::total_cmp);
    let t = t_interval(&observed_values, cfg.confidence);
    let bands = km.log_log_bands(cfg.confidence);
    let curve = km
        .times
        .iter()
        .zip(&km.survival)
        .zip(&bands)
        .map(|((&t, &s), &(lo, hi))| (t, s, lo, hi))
        .collect();
    MetricSummary {
        n,
        n_observed: events,
        fraction: Interval::new(
            if n > 0 {
                events as f64 / n as f64
            } else {
                f64::NAN
            },
            fraction_ci.lower_bound,
            fraction_ci.upper_bound,
        ),
        km_median,
        rmst,
        ert,
        mean_observed: {
            let i = Interval::new(
                t.point_estimate,
                t.confidence_interval.lower_bound,
                t.confidence_interval.upper_bound,
            );
            if events < FEW_EVENTS {
                i.with(Caveat::FewEvents)
            } else {
                i.flag_zero_width()
            }
        },
        curve,
        observed_values,
    }
}

/// Compares supervised cell `ids.0` with its baseline `ids.1` on `metric`, as independent
/// samples; index i of `sup` and `base` is replicate i (used only to measure [`Pairing`]).
/// `p_holm` is left NaN for [`analyse`] to fill in; power is simulated when `power` is given.
pub fn compare(
    ids: (usize, usize),
    sup: &[TimeToEvent],
    base: &[TimeToEvent],
    (metric, horizon): (Metric, f64),
    cfg: &BootstrapConfig,
    power: Option<&PowerSearch>,
) -> Comparison {
    let key = format!("cell={};baseline={};metric={}", ids.0, ids.1, metric.name());
    let tau = horizon;
    let (cs, cb) = (Categories::new(sup), Categories::new(base));
    let (n_s, n_b) = (cs.n(), cb.n());
    let median_of = |c: &Categories, counts: &[u64]| c.median(counts).unwrap_or(f64::INFINITY);
    let delta_median_hat = median_of(&cs, cs.counts()) - median_of(&cb, cb.counts());
    let (rmst_s, rmst_b) = (
        cs.restricted_mean(cs.counts(), tau),
        cb.restricted_mean(cb.counts(), tau),
    );
    let delta_rmst_hat = rmst_s - rmst_b;
    let p_hat = probability_of_improvement(sup, base);
    let lr = log_rank(sup, base);
    let all_observed = sup.iter().chain(base).all(|o| o.observed);
    let welch_p = if all_observed {
        let v = |s: &[TimeToEvent]| s.iter().map(|o| o.time).collect::<Vec<_>>();
        welch_t_test(&v(sup), &v(base)).p_value
    } else {
        f64::NAN
    };
    let restricted = |s: &[TimeToEvent]| s.iter().map(|o| o.time.min(tau)).collect::<Vec<_>>();
    let pairing = Pairing::measure(&restricted(sup), &restricted(base));
    let finite = |v: f64| if v.is_finite() { v } else { f64::NAN };
    let mut out = Comparison {
        cell_id: ids.0,
        baseline_id: ids.1,
        metric,
        horizon,
        n_supervised: n_s,
        n_baseline: n_b,
        delta_median: Interval::point(finite(delta_median_hat)),
        delta_rmst: Interval::point(delta_rmst_hat),
        prob_improvement: Interval::point(p_hat),
        logrank_chi2: lr.statistic,
        logrank_p: lr.p_value,
        welch_p,
        p_holm: f64::NAN,
        seeds_for_80pct_power: power.map(|search| {
            log_rank_seeds(
                &cs,
                &cb,
                search,
                mix(cfg.seed, stable_key(&format!("{key};power"))),
            )
        }),
        pairing,
    };
    if n_s < 2 || n_b < 2 {
        // One run in an arm: point estimates only; no resampling can say how far they may be off.
        out.delta_median = out.delta_median.with(Caveat::OneReplicate);
        out.delta_rmst = out.delta_rmst.with(Caveat::OneReplicate);
        out.prob_improvement = out.prob_improvement.with(Caveat::OneReplicate);
        return out;
    }

    let ranks = Ranks::new(&cs, &cb);
    let (rs, rb) = (Resampler::new(cs.counts()), Resampler::new(cb.counts()));
    let mut rng = cfg.rng(&format!("{key};unpaired"));
    let (mut counts_s, mut counts_b) = (vec![0; cs.len()], vec![0; cb.len()]);
    let (mut rank_s, mut rank_b) = (vec![0u64; ranks.len], vec![0u64; ranks.len]);
    let mut medians = Vec::with_capacity(cfg.resamples as usize);
    let mut rmsts = Vec::with_capacity(cfg.resamples as usize);
    let mut probs = Vec::with_capacity(cfg.resamples as usize);
    for _ in 0..cfg.resamples {
        rs.draw(&mut rng, &mut counts_s);
        rb.draw(&mut rng, &mut counts_b);
        let dm = median_of(&cs, &counts_s) - median_of(&cb, &counts_b);
        if !dm.is_nan() {
            medians.push(dm);
        }
        rmsts.push(cs.restricted_mean(&counts_s, tau) - cb.restricted_mean(&counts_b, tau));
        Ranks::fold(&ranks.a, &counts_s, &mut rank_s);
        Ranks::fold(&ranks.b, &counts_b, &mut rank_b);
        probs.push(probability_below(&rank_s, &rank_b));
    }

    out.delta_median = if delta_median_hat.is_finite()
        && medians.len() as f64 >= 0.99 * f64::from(cfg.resamples)
    {
        let (lo, hi) = percentile_interval(&mut medians, cfg.confidence);
        Interval::new(delta_median_hat, finite(lo), finite(hi)).flag_zero_width()
    } else {
        Interval::point(finite(delta_median_hat)).with(Caveat::Undefined)
    };

    let jack_s = cs
        .jackknife(|c| cs.restricted_mean(c, tau))
        .affine(1.0, -rmst_b);
    let jack_b = cb
        .jackknife(|c| cb.restricted_mean(c, tau))
        .affine(-1.0, rmst_s);
    let a = acceleration(&[&jack_s, &jack_b]);
    let level = expanded_confidence(cfg.confidence, n_s.min(n_b));
    let (lo, hi) = bca_interval(delta_rmst_hat, &mut rmsts, a, level);
    out.delta_rmst = Interval::new(delta_rmst_hat, lo, hi);
    // Events at the horizon leave the restricted means untouched: count the earlier ones.
    let before = |c: &Categories| -> u64 {
        (0..c.len())
            .filter(|&k| c.observed()[k] && c.times()[k] < tau)
            .map(|k| c.counts()[k])
            .sum()
    };
    let (events_s, events_b) = (before(&cs), before(&cb));
    if events_s + events_b == 0 {
        out.delta_rmst = out.delta_rmst.with(Caveat::NoEvents);
    } else if events_s.min(events_b) < FEW_EVENTS {
        out.delta_rmst = out.delta_rmst.with(Caveat::FewEvents);
    }
    out.delta_rmst = out.delta_rmst.flag_zero_width();

    Ranks::fold(&ranks.a, cs.counts(), &mut rank_s);
    Ranks::fold(&ranks.b, cb.counts(), &mut rank_b);
    let (ja, jb) = probability_below_jackknife(&rank_s, &rank_b);
    let p_ranked = probability_below(&rank_s, &rank_b);
    // P(sooner) is bounded and not a mean: BCa at the nominal level already holds it (the
    // coverage harness: 95–97% at n = 30), so it is not expanded.
    let (lo, hi) = bca_interval(
        p_ranked,
        &mut probs,
        acceleration(&[&ja, &jb]),
        cfg.confidence,
    );
    out.prob_improvement = Interval::new(p_hat, lo, hi);
    if at_boundary(p_hat, n_s, n_b) {
        out.prob_improvement = out.prob_improvement.with(Caveat::Boundary);
    }
    out.prob_improvement = out.prob_improvement.flag_zero_width();
    out
}

/// The A/A check: split the cell's runs in random halves `splits` times and count log-rank
/// p < 0.05. A split is a multivariate hypergeometric draw over the sample's distinct values,
/// so it costs O(distinct values); the splits run in parallel, each with its own generator.
pub fn aa_check(
    obs: &[TimeToEvent],
    splits: u32,
    cfg: &BootstrapConfig,
    key: &str,
) -> (u32, Interval, AaVerdict) {
    let cats = Categories::new(obs);
    let n = cats.n();
    let half = n / 2;
    let seed = mix(cfg.seed, stable_key(&format!("{key};aa")));
    let hits: u32 = (0..splits)
        .into_par_iter()
        .map(|i| {
            let mut rng =
                <crate::seed::SrlRng as rand::SeedableRng>::seed_from_u64(mix(seed, u64::from(i)));
            let (mut a, mut b) = (vec![0; cats.len()], vec![0; cats.len()]);
            let (mut left, mut want) = (n, half);
            for (k, &c) in cats.counts().iter().enumerate() {
                let x = if want == 0 {
                    0
                } else if c >= left {
                    want
                } else {
                    Hypergeometric::new(left, c, want)
                        .expect("a valid hypergeometric")
                        .sample(&mut rng)
                };
                a[k] = x;
                b[k] = c - x;
                left -= c;
                want -= x;
            }
            u32::from(log_rank_counts(&cats, &a, &cats, &b).p_value < 0.05)
        })
        .sum();
    let ci = wilson(u64::from(hits), u64::from(splits), cfg.confidence);
    let rate = f64::from(hits) / f64::from(splits);
    let verdict = if cats.len() < 2 || cats.events(cats.counts()) < AA_MIN_EVENTS {
        AaVerdict::Uninformative
    } else if rate > AA_THRESHOLD {
        AaVerdict::TooManyRejections
    } else {
        AaVerdict::Consistent
    };
    (
        hits,
        Interval::new(rate, ci.lower_bound, ci.upper_bound),
        verdict,
    )
}

/// The baseline of a supervised cell: the cell with the same ε, α, γ and f = 0.
pub fn baseline_of(cells: &[Cell], cell: &Cell) -> Option<usize> {
    cells.iter().find(|c| cell.has_baseline(c)).map(|c| c.id)
}

/// Observations of `metric` for `cell`, ordered by replicate.
pub fn cell_observations(
    runs: &[RunRecord],
    cell: usize,
    metric: Metric,
    horizon: f64,
) -> Vec<TimeToEvent> {
    let mut mine: Vec<&RunRecord> = runs.iter().filter(|r| r.cell_id == cell).collect();
    mine.sort_by_key(|r| r.replicate);
    mine.iter()
        .map(|r| metric.observation(r, horizon))
        .collect()
}

/// Runs every analysis of a sweep; `None` when `stop` was set before it finished.
pub fn analyse(
    experiment: &Experiment,
    runs: &[RunRecord],
    cfg: &BootstrapConfig,
    aa_splits: u32,
    stop: &AtomicBool,
) -> Option<Analysis> {
    let stopped = || stop.load(Ordering::Relaxed);
    let task = experiment.spec().task;
    let cells = experiment.cells();
    let metrics = Metric::for_task(task);
    let horizons: Vec<f64> = metrics.iter().map(|m| m.horizon(experiment)).collect();
    let observations: Vec<Vec<Vec<TimeToEvent>>> = cells
        .iter()
        .map(|c| {
            metrics
                .iter()
                .zip(&horizons)
                .map(|(&m, &h)| cell_observations(runs, c.id, m, h))
                .collect()
        })
        .collect();
    let jobs: Vec<(usize, usize)> = (0..cells.len())
        .flat_map(|c| (0..metrics.len()).map(move |m| (c, m)))
        .collect();
    let flat: Option<Vec<MetricSummary>> = jobs
        .par_iter()
        .map(|&(c, m)| {
            (!stopped()).then(|| {
                summarise(
                    &observations[c][m],
                    horizons[m],
                    cfg,
                    &format!("cell={c};metric={}", metrics[m].name()),
                )
            })
        })
        .collect();
    let flat = flat?;
    let mut summaries: Vec<Vec<MetricSummary>> = vec![Vec::new(); cells.len()];
    for ((c, _), s) in jobs.iter().zip(flat) {
        summaries[*c].push(s);
    }

    let pairs: Vec<(usize, usize, usize)> = cells
        .iter()
        .filter(|c| !c.is_baseline())
        .filter_map(|c| baseline_of(cells, c).map(|b| (c.id, b)))
        .flat_map(|(c, b)| (0..metrics.len()).map(move |m| (c, b, m)))
        .filter(|&(c, b, m)| !observations[c][m].is_empty() && !observations[b][m].is_empty())
        .collect();
    let comparisons: Option<Vec<Comparison>> = pairs
        .par_iter()
        .map(|&(c, b, m)| {
            (!stopped()).then(|| {
                compare(
                    (c, b),
                    &observations[c][m],
                    &observations[b][m],
                    (metrics[m], horizons[m]),
                    cfg,
                    Some(&PowerSearch::default()),
                )
            })
        })
        .collect();
    let mut comparisons = comparisons?;

    let measures = Measure::for_task(task);
    let values: Vec<Vec<Vec<Option<f64>>>> = cells
        .iter()
        .map(|c| {
            let mut mine: Vec<&RunRecord> = runs.iter().filter(|r| r.cell_id == c.id).collect();
            mine.sort_by_key(|r| r.replicate);
            measures
                .iter()
                .map(|&m| mine.iter().map(|r| m.value(r)).collect())
                .collect()
        })
        .collect();
    let value_jobs: Vec<(usize, usize)> = (0..cells.len())
        .flat_map(|c| (0..measures.len()).map(move |m| (c, m)))
        .collect();
    let flat: Option<Vec<ValueSummary>> = value_jobs
        .par_iter()
        .map(|&(c, m)| {
            (!stopped()).then(|| {
                let present: Vec<f64> = values[c][m].iter().flatten().copied().collect();
                summarise_values(
                    &present,
                    cfg,
                    &format!("cell={c};measure={}", measures[m].name()),
                )
            })
        })
        .collect();
    let mut value_summaries: Vec<Vec<ValueSummary>> = vec![Vec::new(); cells.len()];
    for ((c, _), s) in value_jobs.iter().zip(flat?) {
        value_summaries[*c].push(s);
    }
    let value_pairs: Vec<(usize, usize, usize)> = cells
        .iter()
        .filter(|c| !c.is_baseline())
        .filter_map(|c| baseline_of(cells, c).map(|b| (c.id, b)))
        .flat_map(|(c, b)| (0..measures.len()).map(move |m| (c, b, m)))
        .filter(|&(_, _, m)| measures[m].higher_is_better().is_some())
        .collect();
    let value_comparisons: Option<Vec<ValueComparison>> = value_pairs
        .par_iter()
        .map(|&(c, b, m)| {
            (!stopped())
                .then(|| compare_values((c, b), &values[c][m], &values[b][m], measures[m], cfg))
        })
        .collect();
    let mut value_comparisons = value_comparisons?;

    // Holm over every test of the report: the log-rank tests, then the Welch tests.
    let p_values: Vec<f64> = comparisons
        .iter()
        .map(|c| c.logrank_p)
        .chain(value_comparisons.iter().map(|c| c.welch_p))
        .collect();
    let adjusted = holm(&p_values);
    let (tte, rest) = adjusted.split_at(comparisons.len());
    for (c, &p) in comparisons.iter_mut().zip(tte) {
        c.p_holm = p;
    }
    for (c, &p) in value_comparisons.iter_mut().zip(rest) {
        c.p_holm = p;
    }

    // The A/A check on the largest baseline cell (the first of equal size), on the first metric
    // with events in at least a tenth of its runs (a test without events cannot reject).
    let aa = cells
        .iter()
        .filter(|c| c.is_baseline())
        .max_by(|a, b| {
            observations[a.id][0]
                .len()
                .cmp(&observations[b.id][0].len())
                .then(b.id.cmp(&a.id))
        })
        .filter(|c| observations[c.id][0].len() >= 4)
        .and_then(|c| {
            let obs = &observations[c.id];
            let m = (0..metrics.len())
                .find(|&m| obs[m].iter().filter(|o| o.observed).count() * 10 >= obs[m].len())?;
            let (hits, rate, verdict) = aa_check(
                &obs[m],
                aa_splits,
                cfg,
                &format!("cell={};metric={}", c.id, metrics[m].name()),
            );
            Some(AaCheck {
                cell_id: c.id,
                metric: metrics[m],
                splits: aa_splits,
                false_positives: hits,
                rate,
                verdict,
            })
        });
    if stopped() {
        return None;
    }
    Some(Analysis {
        metrics,
        horizons,
        summaries,
        comparisons,
        measures,
        value_summaries,
        value_comparisons,
        aa,
    })
}
