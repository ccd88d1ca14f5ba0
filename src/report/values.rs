//! Value metrics of the cart-pole's battery ([`Measure`]): per cell the mean (t-interval) and
//! the median (percentile bootstrap), and per supervised cell the difference of means (two-sample
//! BCa bootstrap) and the probability that a supervised run does better than a baseline run, as
//! independent samples.

use crate::stats::bootstrap::{
    BootstrapConfig, acceleration, bca_interval, expanded_confidence, percentile_interval,
};
use crate::stats::compare::{Pairing, at_boundary, welch_t_test};
use crate::stats::resample::{
    Ranks, Resampler, Values, probability_below, probability_below_jackknife, value_ranks,
};
use crate::stats::{quantile, t_interval};

use super::interval::{Caveat, Interval};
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

/// One measure of a supervised cell against its baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueComparison {
    /// The supervised cell.
    pub cell_id: usize,
    /// Its baseline.
    pub baseline_id: usize,
    /// The measure.
    pub measure: Measure,
    /// Supervised runs with a value.
    pub n_supervised: u64,
    /// Baseline runs with a value.
    pub n_baseline: u64,
    /// Mean supervised − baseline with its two-sample BCa bootstrap interval.
    pub delta_mean: Interval,
    /// P(a supervised run does better than a baseline run), ties ½, with its BCa interval.
    pub prob_improvement: Interval,
    /// Welch's t on the two samples.
    pub welch_p: f64,
    /// Holm-adjusted across the report's tests.
    pub p_holm: f64,
    /// What pairing by replicate would have bought (replicates where both runs have a value).
    pub pairing: Pairing,
}

/// Summarises `values`.
pub fn summarise_values(values: &[f64], cfg: &BootstrapConfig, key: &str) -> ValueSummary {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let t = t_interval(&sorted, cfg.confidence);
    let median_hat = quantile(&sorted, 0.5);
    let median = if n >= 2 {
        let sample = Values::new(&sorted);
        let resampler = Resampler::new(sample.counts());
        let mut rng = cfg.rng(&format!("{key};median"));
        let mut counts = vec![0; sample.counts().len()];
        let mut reps: Vec<f64> = (0..cfg.resamples)
            .map(|_| {
                resampler.draw(&mut rng, &mut counts);
                sample.quantile(&counts, 0.5)
            })
            .collect();
        let (lo, hi) = percentile_interval(&mut reps, cfg.confidence);
        Interval::new(median_hat, lo, hi).flag_zero_width()
    } else {
        Interval::point(median_hat).with(Caveat::OneReplicate)
    };
    ValueSummary {
        n: n as u64,
        mean: Interval::new(
            t.point_estimate,
            t.confidence_interval.lower_bound,
            t.confidence_interval.upper_bound,
        )
        .flag_zero_width(),
        median,
        q1: quantile(&sorted, 0.25),
        q3: quantile(&sorted, 0.75),
        values: sorted,
    }
}

/// Compares the supervised values `sup` with the baseline's `base` (index i is replicate i;
/// `None` where a run has no value), as independent samples.
pub fn compare_values(
    ids: (usize, usize),
    sup: &[Option<f64>],
    base: &[Option<f64>],
    measure: Measure,
    cfg: &BootstrapConfig,
) -> ValueComparison {
    let higher = measure.higher_is_better().unwrap_or(true);
    let present = |v: &[Option<f64>]| v.iter().flatten().copied().collect::<Vec<f64>>();
    let (a, b) = (present(sup), present(base));
    let (both_s, both_b): (Vec<f64>, Vec<f64>) = sup
        .iter()
        .zip(base)
        .filter_map(|(x, y)| Some(((*x)?, (*y)?)))
        .unzip();
    let (va, vb) = (Values::new(&a), Values::new(&b));
    let (n_s, n_b) = (va.n(), vb.n());
    let welch_p = if n_s >= 2 && n_b >= 2 {
        welch_t_test(&a, &b).p_value
    } else {
        f64::NAN
    };
    // "Better" as "below" on the right order: lower values rank first when higher is worse.
    let sign = if higher { -1.0 } else { 1.0 };
    let flip = |v: &[f64]| v.iter().map(|x| sign * x).collect::<Vec<f64>>();
    let (ra_values, rb_values) = (Values::new(&flip(&a)), Values::new(&flip(&b)));
    let ranks = value_ranks(&ra_values, &rb_values);
    let (mut rank_s, mut rank_b) = (vec![0u64; ranks.len], vec![0u64; ranks.len]);
    Ranks::fold(&ranks.a, ra_values.counts(), &mut rank_s);
    Ranks::fold(&ranks.b, rb_values.counts(), &mut rank_b);
    let mean_s = if n_s > 0 {
        va.mean(va.counts())
    } else {
        f64::NAN
    };
    let mean_b = if n_b > 0 {
        vb.mean(vb.counts())
    } else {
        f64::NAN
    };
    let p_hat = if n_s > 0 && n_b > 0 {
        probability_below(&rank_s, &rank_b)
    } else {
        f64::NAN
    };
    let mut out = ValueComparison {
        cell_id: ids.0,
        baseline_id: ids.1,
        measure,
        n_supervised: n_s,
        n_baseline: n_b,
        delta_mean: Interval::point(mean_s - mean_b),
        prob_improvement: Interval::point(p_hat),
        welch_p,
        p_holm: f64::NAN,
        pairing: Pairing::measure(&both_s, &both_b),
    };
    if n_s < 2 || n_b < 2 {
        out.delta_mean = out.delta_mean.with(Caveat::OneReplicate);
        out.prob_improvement = out.prob_improvement.with(Caveat::OneReplicate);
        return out;
    }
    let key = format!(
        "cell={};baseline={};measure={}",
        ids.0,
        ids.1,
        measure.name()
    );
    let mut rng = cfg.rng(&format!("{key};unpaired"));
    // The flipped samples hold the same counts in reverse order of value: resample those, so one
    // draw serves the mean and the ranks.
    let (rs, rb) = (
        Resampler::new(ra_values.counts()),
        Resampler::new(rb_values.counts()),
    );
    let (mut cs, mut cb) = (
        vec![0; ra_values.counts().len()],
        vec![0; rb_values.counts().len()],
    );
    let mut deltas = Vec::with_capacity(cfg.resamples as usize);
    let mut probs = Vec::with_capacity(cfg.resamples as usize);
    for _ in 0..cfg.resamples {
        rs.draw(&mut rng, &mut cs);
        rb.draw(&mut rng, &mut cb);
        deltas.push(sign * (ra_values.mean(&cs) - rb_values.mean(&cb)));
        Ranks::fold(&ranks.a, &cs, &mut rank_s);
        Ranks::fold(&ranks.b, &cb, &mut rank_b);
        probs.push(probability_below(&rank_s, &rank_b));
    }
    let jack_s = ra_values
        .jackknife(|c| ra_values.mean(c))
        .affine(sign, -mean_b);
    let jack_b = rb_values
        .jackknife(|c| rb_values.mean(c))
        .affine(-sign, mean_s);
    let level = expanded_confidence(cfg.confidence, n_s.min(n_b));
    let (lo, hi) = bca_interval(
        out.delta_mean.value,
        &mut deltas,
        acceleration(&[&jack_s, &jack_b]),
        level,
    );
    out.delta_mean = Interval::new(out.delta_mean.value, lo, hi).flag_zero_width();
    Ranks::fold(&ranks.a, ra_values.counts(), &mut rank_s);
    Ranks::fold(&ranks.b, rb_values.counts(), &mut rank_b);
    let (ja, jb) = probability_below_jackknife(&rank_s, &rank_b);
    let (lo, hi) = bca_interval(p_hat, &mut probs, acceleration(&[&ja, &jb]), cfg.confidence);
    out.prob_improvement = Interval::new(p_hat, lo, hi);
    if at_boundary(p_hat, n_s, n_b) {
        out.prob_improvement = out.prob_improvement.with(Caveat::Boundary);
    }
    out.prob_improvement = out.prob_improvement.flag_zero_width();
    out
}
