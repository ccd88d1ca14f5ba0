//! Value metrics of the cart-pole's battery ([`Measure`]): per cell the mean (t-interval) and
//! the median (percentile bootstrap), and per supervised cell the paired difference of means
//! (BCa bootstrap) and the probability that the supervised run of a pair does better.

use rand::RngExt;

use crate::stats::bootstrap::{BootstrapConfig, bca_interval, percentile_interval};
use crate::stats::compare::welch_t_test;
use crate::stats::{quantile, t_interval};

use super::interval::Interval;
use super::metric::Measure;

/// One measure of one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueSummary {
    /// Runs with a value.
    pub n: u64,
    /// Mean with its Student-t interval.
    pub mean: Interval,
    /// Median with its percentile bootstrap interval.
    pub median: Interval,
    /// First quartile.
    pub q1: f64,
    /// Third quartile.
    pub q3: f64,
    /// The values, sorted (for distribution plots).
    pub values: Vec<f64>,
}

/// One measure of a supervised cell against its baseline, paired by replicate.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueComparison {
    /// The supervised cell.
    pub cell_id: usize,
    /// Its baseline.
    pub baseline_id: usize,
    /// The measure.
    pub measure: Measure,
    /// Pairs compared (replicates where both runs have a value).
    pub n_pairs: u64,
    /// Mean supervised − baseline with its paired BCa bootstrap interval.
    pub delta_mean: Interval,
    /// P(the supervised run of a pair does better), ties ½, with its paired percentile interval.
    pub prob_improvement: Interval,
    /// Welch's t on the two samples.
    pub welch_p: f64,
    /// Holm-adjusted across the report's tests.
    pub p_holm: f64,
    /// Why the intervals are empty, when they are.
    pub note: Option<String>,
}

/// Summarises `values`.
pub fn summarise_values(values: &[f64], cfg: &BootstrapConfig, key: &str) -> ValueSummary {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let t = t_interval(&sorted, cfg.confidence);
    let median_hat = quantile(&sorted, 0.5);
    let median = if n >= 2 {
        let mut rng = cfg.rng(&format!("{key};median"));
        let mut sample = vec![0.0; n];
        let mut reps: Vec<f64> = (0..cfg.resamples)
            .map(|_| {
                for v in sample.iter_mut() {
                    *v = sorted[rng.random_range(0..n)];
                }
                sample.sort_by(f64::total_cmp);
                quantile(&sample, 0.5)
            })
            .collect();
        let (lo, hi) = percentile_interval(&mut reps, cfg.confidence);
        Interval {
            value: median_hat,
            lo,
            hi,
        }
    } else {
        Interval {
            value: median_hat,
            lo: f64::NAN,
            hi: f64::NAN,
        }
    };
    ValueSummary {
        n: n as u64,
        mean: Interval {
            value: t.point_estimate,
            lo: t.confidence_interval.lower_bound,
            hi: t.confidence_interval.upper_bound,
        },
        median,
        q1: quantile(&sorted, 0.25),
        q3: quantile(&sorted, 0.75),
        values: sorted,
    }
}

/// P(a better than b) over pairs, ties ½.
fn better(pairs: &[(f64, f64)], higher: bool) -> f64 {
    let score: f64 = pairs
        .iter()
        .map(|&(a, b)| {
            if a == b {
                0.5
            } else if (a > b) == higher {
                1.0
            } else {
                0.0
            }
        })
        .sum();
    score / pairs.len() as f64
}

fn mean_difference(pairs: &[(f64, f64)]) -> f64 {
    pairs.iter().map(|(a, b)| a - b).sum::<f64>() / pairs.len() as f64
}

/// Compares the supervised values `sup` with the baseline's `base`, index i being replicate i.
pub fn compare_values(
    ids: (usize, usize),
    sup: &[Option<f64>],
    base: &[Option<f64>],
    measure: Measure,
    cfg: &BootstrapConfig,
) -> ValueComparison {
    let higher = measure.higher_is_better().unwrap_or(true);
    let pairs: Vec<(f64, f64)> = sup
        .iter()
        .zip(base)
        .filter_map(|(a, b)| Some(((*a)?, (*b)?)))
        .collect();
    let n = pairs.len();
    let (a, b): (Vec<f64>, Vec<f64>) = pairs.iter().copied().unzip();
    let welch_p = if n >= 2 {
        welch_t_test(&a, &b).p_value
    } else {
        f64::NAN
    };
    let mut out = ValueComparison {
        cell_id: ids.0,
        baseline_id: ids.1,
        measure,
        n_pairs: n as u64,
        delta_mean: Interval {
            value: if n > 0 {
                mean_difference(&pairs)
            } else {
                f64::NAN
            },
            lo: f64::NAN,
            hi: f64::NAN,
        },
        prob_improvement: Interval {
            value: if n > 0 {
                better(&pairs, higher)
            } else {
                f64::NAN
            },
            lo: f64::NAN,
            hi: f64::NAN,
        },
        welch_p,
        p_holm: f64::NAN,
        note: None,
    };
    if n < 2 {
        out.note = Some(if n == 0 {
            "no pair of runs has a value: nothing to compare".into()
        } else {
            "one pair of runs: no interval can be computed".into()
        });
        return out;
    }
    let key = format!(
        "cell={};baseline={};measure={}",
        ids.0,
        ids.1,
        crate::named::Named::name(measure)
    );
    let mut rng = cfg.rng(&format!("{key};paired"));
    let mut resample = vec![(0.0, 0.0); n];
    let mut deltas = Vec::with_capacity(cfg.resamples as usize);
    let mut probs = Vec::with_capacity(cfg.resamples as usize);
    for _ in 0..cfg.resamples {
        for p in resample.iter_mut() {
            *p = pairs[rng.random_range(0..n)];
        }
        deltas.push(mean_difference(&resample));
        probs.push(better(&resample, higher));
    }
    let jackknife: Vec<f64> = (0..n)
        .map(|i| {
            let rest: Vec<(f64, f64)> = pairs
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, &p)| p)
                .collect();
            mean_difference(&rest)
        })
        .collect();
    let (lo, hi) = bca_interval(
        out.delta_mean.value,
        &mut deltas,
        &jackknife,
        cfg.confidence,
    );
    out.delta_mean.lo = lo;
    out.delta_mean.hi = hi;
    let (lo, hi) = percentile_interval(&mut probs, cfg.confidence);
    out.prob_improvement.lo = lo;
    out.prob_improvement.hi = hi;
    out
}
