//! The numbers of a report: per-cell summaries of each time-to-event metric, supervised-vs-
//! baseline comparisons paired by replicate, and the A/A check (SPEC §6).
//!
//! Every bootstrap draws from a generator keyed by the recorded seed and a stable name of the
//! estimate, and the jobs are reduced in a fixed order, so the numbers do not depend on threads.

use rand::RngExt;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::named::Named;

use crate::stats::bootstrap::{
    BootstrapConfig, CodedSample, bca_interval, draw_indices, percentile_interval,
};
use crate::stats::compare::{holm, probability_of_improvement, seeds_for_power, welch_t_test};
use crate::stats::{KaplanMeier, TimeToEvent, log_rank, t_interval, variance, wilson};
use crate::sweep::{Cell, Experiment, RunRecord};

pub use super::interval::Interval;
use super::metric::{Measure, Metric};
use super::values::{ValueComparison, ValueSummary, compare_values, summarise_values};

/// One metric of one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricSummary {
    /// Runs.
    pub n: u64,
    /// Runs whose event was observed.
    pub n_observed: u64,
    /// Observed fraction with its Wilson interval.
    pub fraction: Interval,
    /// Kaplan–Meier median with its log-log (Brookmeyer–Crowley) interval; NaN = not reached.
    pub km_median: Interval,
    /// Restricted mean to the horizon with its BCa bootstrap interval.
    pub rmst: Interval,
    /// Expected running time RMST / fraction with its percentile bootstrap interval.
    pub ert: Interval,
    /// Mean over observed runs only, with its t-interval.
    pub mean_observed: Interval,
    /// The Kaplan–Meier curve: (time, S, lower band, upper band).
    pub curve: Vec<(f64, f64, f64, f64)>,
    /// Observed values, sorted (for distribution plots).
    pub observed_values: Vec<f64>,
}

/// One metric of a supervised cell against its baseline, paired by replicate.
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
    /// Pairs compared.
    pub n_pairs: u64,
    /// KM median supervised − baseline, paired bootstrap percentile interval (NaN where a median
    /// is not reached).
    pub delta_median: Interval,
    /// RMST supervised − baseline, paired bootstrap BCa interval.
    pub delta_rmst: Interval,
    /// P(supervised sooner than baseline), ties ½, Gehan scoring; paired bootstrap percentile.
    pub prob_improvement: Interval,
    /// Log-rank χ².
    pub logrank_chi2: f64,
    /// Log-rank p-value.
    pub logrank_p: f64,
    /// Welch's p on the raw values when neither sample is censored, else NaN.
    pub welch_p: f64,
    /// Holm-adjusted log-rank p across the sweep's comparisons.
    pub p_holm: f64,
    /// Replicates per cell for 80% power at α = 0.05 to detect the observed RMST difference.
    pub seeds_for_80pct_power: Option<u64>,
    /// Why the intervals are empty, when they are.
    pub note: Option<String>,
}

/// The A/A check on one baseline cell.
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
    /// Their fraction with its Wilson interval.
    pub rate: Interval,
}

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

fn median_value(km: &KaplanMeier) -> f64 {
    km.median().unwrap_or(f64::INFINITY)
}

/// Summarises `obs` (one cell, one metric).
pub fn summarise(
    obs: &[TimeToEvent],
    horizon: f64,
    cfg: &BootstrapConfig,
    key: &str,
) -> MetricSummary {
    let n = obs.len() as u64;
    let n_observed = obs.iter().filter(|o| o.observed).count() as u64;
    let fraction_ci = wilson(n_observed, n, cfg.confidence);
    let km = KaplanMeier::fit(obs);
    let (median_lo, median_hi) = km.median_interval(cfg.confidence);
    let km_median = Interval {
        value: km.median().unwrap_or(f64::NAN),
        lo: median_lo.unwrap_or(f64::NAN),
        hi: median_hi.unwrap_or(f64::NAN),
    };
    let tau = horizon;
    let rmst_hat = km.restricted_mean(tau);
    let fraction = n_observed as f64 / n as f64;

    let mut rmst = Interval {
        value: rmst_hat,
        lo: f64::NAN,
        hi: f64::NAN,
    };
    let mut ert = Interval::nan();
    if n >= 2 {
        let coded = CodedSample::new(obs);
        let mut rng = cfg.rng(&format!("{key};summary"));
        let mut counts = coded.counts();
        let mut indices = Vec::with_capacity(obs.len());
        let mut rmst_reps = Vec::with_capacity(cfg.resamples as usize);
        let mut ert_reps = Vec::with_capacity(cfg.resamples as usize);
        for _ in 0..cfg.resamples {
            draw_indices(&mut rng, obs.len(), &mut indices);
            coded.clear(&mut counts);
            let mut events = 0u64;
            for &i in &indices {
                coded.add(&mut counts, i, 1);
                events += u64::from(obs[i].observed);
            }
            let r = coded.kaplan_meier(&mut counts).restricted_mean(tau);
            rmst_reps.push(r);
            ert_reps.push(if events > 0 {
                r * n as f64 / events as f64
            } else {
                f64::INFINITY
            });
        }
        let mut full = coded.full_counts();
        let jackknife: Vec<f64> = (0..obs.len())
            .map(|i| {
                coded.add(&mut full, i, -1);
                let r = coded.kaplan_meier(&mut full).restricted_mean(tau);
                coded.add(&mut full, i, 1);
                r
            })
            .collect();
        let (lo, hi) = bca_interval(rmst_hat, &mut rmst_reps, &jackknife, cfg.confidence);
        rmst = Interval {
            value: rmst_hat,
            lo,
            hi,
        };
        let (lo, hi) = percentile_interval(&mut ert_reps, cfg.confidence);
        let finite = |v: f64| if v.is_finite() { v } else { f64::NAN };
        ert = Interval {
            value: if n_observed > 0 {
                rmst_hat / fraction
            } else {
                f64::NAN
            },
            lo: finite(lo),
            hi: finite(hi),
        };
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
        n_observed,
        fraction: Interval {
            value: fraction,
            lo: fraction_ci.lower_bound,
            hi: fraction_ci.upper_bound,
        },
        km_median,
        rmst,
        ert,
        mean_observed: Interval {
            value: t.point_estimate,
            lo: t.confidence_interval.lower_bound,
            hi: t.confidence_interval.upper_bound,
        },
        curve,
        observed_values,
    }
}

/// Union coding of two samples for P(a < b) on counts: censored values rank above every event
/// (the sweep's censoring is always at the horizon).
struct RankCoding {
    a: Vec<usize>,
    b: Vec<usize>,
    k: usize,
}

impl RankCoding {
    fn new(a: &[TimeToEvent], b: &[TimeToEvent]) -> Self {
        let key = |o: &TimeToEvent| if o.observed { o.time } else { f64::INFINITY };
        let mut keys: Vec<f64> = a.iter().chain(b).map(key).collect();
        keys.sort_by(f64::total_cmp);
        keys.dedup();
        let rank = |o: &TimeToEvent| keys.partition_point(|&k| k < key(o));
        RankCoding {
            a: a.iter().map(rank).collect(),
            b: b.iter().map(rank).collect(),
            k: keys.len(),
        }
    }

    fn probability(count_a: &[u64], count_b: &[u64]) -> f64 {
        let (na, nb): (u64, u64) = (count_a.iter().sum(), count_b.iter().sum());
        let mut above = nb as f64;
        let mut sum = 0.0;
        for (ca, cb) in count_a.iter().zip(count_b) {
            above -= *cb as f64;
            sum += *ca as f64 * (above + 0.5 * *cb as f64);
        }
        sum / (na as f64 * nb as f64)
    }
}

/// Compares supervised cell `ids.0` with its baseline `ids.1` on `metric`; index i of `sup` and
/// `base` is replicate i. `p_holm` is left NaN for [`analyse`] to fill in.
pub fn compare(
    ids: (usize, usize),
    sup: &[TimeToEvent],
    base: &[TimeToEvent],
    (metric, horizon): (Metric, f64),
    cfg: &BootstrapConfig,
) -> Comparison {
    let key = format!("cell={};baseline={};metric={}", ids.0, ids.1, metric.name());
    let n = sup.len();
    let tau = horizon;
    let (km_s, km_b) = (KaplanMeier::fit(sup), KaplanMeier::fit(base));
    let delta_median_hat = median_value(&km_s) - median_value(&km_b);
    let delta_rmst_hat = km_s.restricted_mean(tau) - km_b.restricted_mean(tau);
    let p_hat = probability_of_improvement(sup, base);
    let lr = log_rank(sup, base);
    let all_observed = sup.iter().chain(base).all(|o| o.observed);
    let welch_p = if all_observed {
        let v = |s: &[TimeToEvent]| s.iter().map(|o| o.time).collect::<Vec<_>>();
        welch_t_test(&v(sup), &v(base)).p_value
    } else {
        f64::NAN
    };
    if n < 2 {
        // One pair: point estimates only; no resampling can say how far they may be off.
        return Comparison {
            cell_id: ids.0,
            baseline_id: ids.1,
            metric,
            horizon,
            n_pairs: n as u64,
            delta_median: Interval {
                value: if delta_median_hat.is_finite() {
                    delta_median_hat
                } else {
                    f64::NAN
                },
                lo: f64::NAN,
                hi: f64::NAN,
            },
            delta_rmst: Interval {
                value: delta_rmst_hat,
                lo: f64::NAN,
                hi: f64::NAN,
            },
            prob_improvement: Interval {
                value: p_hat,
                lo: f64::NAN,
                hi: f64::NAN,
            },
            logrank_chi2: lr.statistic,
            logrank_p: lr.p_value,
            welch_p,
            p_holm: f64::NAN,
            seeds_for_80pct_power: None,
            note: Some("one replicate per cell: no interval can be computed".into()),
        };
    }
    let restricted = |s: &[TimeToEvent]| s.iter().map(|o| o.time.min(tau)).collect::<Vec<_>>();
    let power = seeds_for_power(
        delta_rmst_hat,
        variance(&restricted(sup)),
        variance(&restricted(base)),
        0.05,
        0.8,
    );

    let (cs, cb) = (CodedSample::new(sup), CodedSample::new(base));
    let ranks = RankCoding::new(sup, base);
    let mut rng = cfg.rng(&format!("{key};paired"));
    let (mut counts_s, mut counts_b) = (cs.counts(), cb.counts());
    let (mut rank_s, mut rank_b) = (vec![0u64; ranks.k], vec![0u64; ranks.k]);
    let mut medians = Vec::with_capacity(cfg.resamples as usize);
    let mut rmsts = Vec::with_capacity(cfg.resamples as usize);
    let mut probs = Vec::with_capacity(cfg.resamples as usize);
    for _ in 0..cfg.resamples {
        cs.clear(&mut counts_s);
        cb.clear(&mut counts_b);
        rank_s.iter_mut().for_each(|c| *c = 0);
        rank_b.iter_mut().for_each(|c| *c = 0);
        for _ in 0..n {
            let i = rng.random_range(0..n);
            cs.add(&mut counts_s, i, 1);
            cb.add(&mut counts_b, i, 1);
            rank_s[ranks.a[i]] += 1;
            rank_b[ranks.b[i]] += 1;
        }
        let (ks, kb) = (
            cs.kaplan_meier(&mut counts_s),
            cb.kaplan_meier(&mut counts_b),
        );
        let dm = median_value(&ks) - median_value(&kb);
        if !dm.is_nan() {
            medians.push(dm);
        }
        rmsts.push(ks.restricted_mean(tau) - kb.restricted_mean(tau));
        probs.push(RankCoding::probability(&rank_s, &rank_b));
    }
    let (mut full_s, mut full_b) = (cs.full_counts(), cb.full_counts());
    let jackknife: Vec<f64> = (0..n)
        .map(|i| {
            cs.add(&mut full_s, i, -1);
            cb.add(&mut full_b, i, -1);
            let d = cs.kaplan_meier(&mut full_s).restricted_mean(tau)
                - cb.kaplan_meier(&mut full_b).restricted_mean(tau);
            cs.add(&mut full_s, i, 1);
            cb.add(&mut full_b, i, 1);
            d
        })
        .collect();
    let finite = |v: f64| if v.is_finite() { v } else { f64::NAN };
    let delta_median = if delta_median_hat.is_finite()
        && medians.len() as f64 >= 0.99 * f64::from(cfg.resamples)
    {
        let (lo, hi) = percentile_interval(&mut medians, cfg.confidence);
        Interval {
            value: delta_median_hat,
            lo: finite(lo),
            hi: finite(hi),
        }
    } else {
        Interval {
            value: finite(delta_median_hat),
            lo: f64::NAN,
            hi: f64::NAN,
        }
    };
    let (lo, hi) = bca_interval(delta_rmst_hat, &mut rmsts, &jackknife, cfg.confidence);
    let delta_rmst = Interval {
        value: delta_rmst_hat,
        lo,
        hi,
    };
    let (lo, hi) = percentile_interval(&mut probs, cfg.confidence);
    Comparison {
        cell_id: ids.0,
        baseline_id: ids.1,
        metric,
        horizon,
        n_pairs: n as u64,
        delta_median,
        delta_rmst,
        prob_improvement: Interval {
            value: p_hat,
            lo,
            hi,
        },
        logrank_chi2: lr.statistic,
        logrank_p: lr.p_value,
        welch_p,
        p_holm: f64::NAN,
        seeds_for_80pct_power: power,
        note: None,
    }
}

/// The A/A check: split the cell's runs in random halves `splits` times and count log-rank
/// p < 0.05. Under H₀ (both halves are the same cell) the rate should be near 5%.
pub fn aa_check(
    obs: &[TimeToEvent],
    splits: u32,
    cfg: &BootstrapConfig,
    key: &str,
) -> (u32, Interval) {
    let mut rng = cfg.rng(&format!("{key};aa"));
    let mut order: Vec<usize> = (0..obs.len()).collect();
    let half = obs.len() / 2;
    let mut hits = 0;
    for _ in 0..splits {
        for i in (1..order.len()).rev() {
            let j = rng.random_range(0..=i);
            order.swap(i, j);
        }
        let a: Vec<TimeToEvent> = order[..half].iter().map(|&i| obs[i]).collect();
        let b: Vec<TimeToEvent> = order[half..2 * half].iter().map(|&i| obs[i]).collect();
        hits += u32::from(log_rank(&a, &b).p_value < 0.05);
    }
    let ci = wilson(u64::from(hits), u64::from(splits), cfg.confidence);
    (
        hits,
        Interval {
            value: f64::from(hits) / f64::from(splits),
            lo: ci.lower_bound,
            hi: ci.upper_bound,
        },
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

/// Runs every analysis of a sweep.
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
        .filter(|&(c, b, m)| {
            observations[c][m].len() == observations[b][m].len() && !observations[c][m].is_empty()
        })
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
            let (hits, rate) = aa_check(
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
