//! The numbers of a report: per-cell summaries of each time-to-event metric, supervised-vs-
//! baseline comparisons of independent samples, and the A/A check (docs/method.md §6).
//!
//! Every bootstrap draws from a generator keyed by the recorded seed and a stable name of the
//! estimate, and the jobs are reduced in a fixed order, so the numbers do not depend on threads.
//! Resamples are multiplicities over a sample's distinct values ([`crate::stats::resample`]),
//! so their cost does not grow with the number of runs.

use rand::RngExt;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::seed::{mix, stable_key};
use crate::stats::bootstrap::{
    BootstrapConfig, acceleration, bca_interval, expanded_confidence, percentile_interval,
};
pub use crate::stats::compare::Pairing;
use crate::stats::compare::{at_boundary, holm, probability_of_improvement, welch_t_test};
use crate::stats::power::{PowerSearch, SeedsForPower, log_rank_seeds};
use crate::stats::resample::{
    Categories, JointResampler, Ranks, log_rank_counts, probability_below,
    probability_below_jackknife,
};
use crate::stats::{TimeToEvent, agresti_coull, clopper_pearson, log_rank, t_interval, wilson};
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
    /// Observed fraction with its Agresti–Coull interval.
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
pub const AA_THRESHOLD: f64 = 0.10;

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

impl Analysis {
    /// The position of `metric` among the metrics.
    ///
    /// # Panics
    /// If it is not one of them.
    pub fn metric_index(&self, metric: Metric) -> usize {
        self.metric_index_named(metric.name())
    }

    /// The position of the metric called `name`.
    ///
    /// # Panics
    /// If there is none.
    pub fn metric_index_named(&self, name: &str) -> usize {
        self.metrics
            .iter()
            .position(|m| m.name() == name)
            .unwrap_or_else(|| panic!("the report has a metric {name}"))
    }

    /// The position of `measure` among the measures.
    ///
    /// # Panics
    /// If it is not one of them.
    pub fn measure_index(&self, measure: Measure) -> usize {
        self.measures
            .iter()
            .position(|&m| m == measure)
            .unwrap_or_else(|| panic!("the report has a measure {}", measure.name()))
    }

    /// The positions of the metrics whose Kaplan–Meier curves and distributions are drawn.
    pub fn with_figures(&self) -> Vec<usize> {
        (0..self.metrics.len())
            .filter(|&m| self.metrics[m].has_figures())
            .collect()
    }
}

/// The bootstrap settings of `spec`'s `[report]` table.
pub fn bootstrap_config(spec: &crate::spec::Spec) -> BootstrapConfig {
    BootstrapConfig {
        resamples: spec.report.bootstrap_resamples,
        confidence: spec.report.confidence,
        seed: spec.report.bootstrap_seed,
    }
}

/// How many resamples a chunk of the bootstrap holds: chunks are drawn in parallel, each from
/// its own stream, and joined in order, so the replicates do not depend on the threads.
pub const CHUNK: u32 = 1_000;

/// The bootstrap replicates of one metric for a family of cells — a baseline and the cells
/// compared with it — each cell's resamples drawn once and shared by its summary and every
/// comparison it takes part in.
#[derive(Debug, Clone, Default)]
pub struct FamilyReplicates {
    /// Per cell: RMST of each resample.
    pub rmst: Vec<Vec<f64>>,
    /// Per cell: ERT of each resample (∞ without an event).
    pub ert: Vec<Vec<f64>>,
    /// Per cell: the KM median of each resample (∞ where not reached).
    pub median: Vec<Vec<f64>>,
    /// Per pair: P(first sooner than second) of each pair of resamples.
    pub prob: Vec<Vec<f64>>,
}

impl FamilyReplicates {
    fn empty(cells: usize, pairs: usize) -> Self {
        FamilyReplicates {
            rmst: vec![Vec::new(); cells],
            ert: vec![Vec::new(); cells],
            median: vec![Vec::new(); cells],
            prob: vec![Vec::new(); pairs],
        }
    }

    fn extend(&mut self, part: FamilyReplicates) {
        let join = |all: &mut Vec<Vec<f64>>, part: Vec<Vec<f64>>| {
            for (a, p) in all.iter_mut().zip(part) {
                a.extend(p);
            }
        };
        join(&mut self.rmst, part.rmst);
        join(&mut self.ert, part.ert);
        join(&mut self.median, part.median);
        join(&mut self.prob, part.prob);
    }
}

/// One cell's runs under every metric of a report, ready to resample.
#[derive(Debug, Clone)]
pub struct CellSample<'a> {
    /// The cell's stream key (`cell=3`): its resamples derive from it alone.
    pub key: String,
    /// Per metric: the observations, in replicate order.
    pub observations: Vec<&'a [TimeToEvent]>,
    /// Per metric: their distinct values.
    pub categories: Vec<Categories>,
    resampler: JointResampler,
}

impl<'a> CellSample<'a> {
    /// The sample of a cell whose runs, in replicate order, give `observations[m]` under
    /// metric m.
    pub fn new(key: String, observations: Vec<&'a [TimeToEvent]>) -> Self {
        let categories: Vec<Categories> = observations.iter().map(|o| Categories::new(o)).collect();
        let category_of = observations
            .iter()
            .zip(&categories)
            .map(|(obs, cats)| obs.iter().map(|o| cats.index_of(o) as u32).collect())
            .collect();
        let resampler = JointResampler::new(&categories.iter().collect::<Vec<_>>(), category_of);
        CellSample {
            key,
            observations,
            categories,
            resampler,
        }
    }

    /// Runs in the cell.
    pub fn n(&self) -> u64 {
        self.categories.first().map_or(0, Categories::n)
    }
}

/// Draws a family's replicates for every metric: `metrics` are (name, horizon), `pairs` index
/// into `cells` (supervised, baseline). Parallel over chunks of [`CHUNK`] resamples, each from
/// its own streams, joined in order.
pub fn family_replicates(
    cells: &[CellSample<'_>],
    pairs: &[(usize, usize)],
    metrics: &[(&str, f64)],
    cfg: &BootstrapConfig,
) -> Vec<FamilyReplicates> {
    let ranks: Vec<Vec<Ranks>> = (0..metrics.len())
        .map(|m| {
            pairs
                .iter()
                .map(|&(a, b)| Ranks::new(&cells[a].categories[m], &cells[b].categories[m]))
                .collect()
        })
        .collect();
    let wants_median: Vec<bool> = (0..cells.len())
        .map(|k| pairs.iter().any(|&(a, b)| a == k || b == k))
        .collect();
    let chunks = cfg.resamples.div_ceil(CHUNK);
    let parts: Vec<Vec<FamilyReplicates>> = (0..chunks)
        .into_par_iter()
        .map(|chunk| {
            let size = CHUNK.min(cfg.resamples - chunk * CHUNK) as usize;
            let mut rngs: Vec<Vec<_>> = cells
                .iter()
                .map(|c| {
                    if c.resampler.joint() {
                        vec![cfg.rng(&format!("{};resamples;chunk={chunk}", c.key))]
                    } else {
                        metrics
                            .iter()
                            .map(|(name, _)| {
                                cfg.rng(&format!("{};metric={name};resamples;chunk={chunk}", c.key))
                            })
                            .collect()
                    }
                })
                .collect();
            let mut counts: Vec<Vec<u64>> = cells
                .iter()
                .map(|c| vec![0; *c.resampler.offsets().last().unwrap_or(&0)])
                .collect();
            let mut rank_counts: Vec<Vec<(Vec<u64>, Vec<u64>)>> = ranks
                .iter()
                .map(|rs| {
                    rs.iter()
                        .map(|r| (vec![0; r.len], vec![0; r.len]))
                        .collect()
                })
                .collect();
            let mut out: Vec<FamilyReplicates> = (0..metrics.len())
                .map(|_| FamilyReplicates::empty(cells.len(), pairs.len()))
                .collect();
            for _ in 0..size {
                for (k, cell) in cells.iter().enumerate() {
                    cell.resampler.draw(&mut rngs[k], &mut counts[k]);
                }
                for (m, &(_, tau)) in metrics.iter().enumerate() {
                    let o = &mut out[m];
                    for (k, cell) in cells.iter().enumerate() {
                        let off = cell.resampler.offsets();
                        let (cats, c) = (&cell.categories[m], &counts[k][off[m]..off[m + 1]]);
                        let (r, events, median) =
                            cats.restricted_mean_events_median(c, tau, wants_median[k]);
                        o.rmst[k].push(r);
                        o.ert[k].push(if events > 0 {
                            r * cats.n() as f64 / events as f64
                        } else {
                            f64::INFINITY
                        });
                        if wants_median[k] {
                            o.median[k].push(median);
                        }
                    }
                    for (p, (&(a, b), r)) in pairs.iter().zip(&ranks[m]).enumerate() {
                        let (ra, rb) = &mut rank_counts[m][p];
                        let (oa, ob) = (cells[a].resampler.offsets(), cells[b].resampler.offsets());
                        Ranks::fold(&r.a, &counts[a][oa[m]..oa[m + 1]], ra);
                        Ranks::fold(&r.b, &counts[b][ob[m]..ob[m + 1]], rb);
                        o.prob[p].push(probability_below(ra, rb));
                    }
                }
            }
            out
        })
        .collect();
    let mut all: Vec<FamilyReplicates> = (0..metrics.len())
        .map(|_| FamilyReplicates::empty(cells.len(), pairs.len()))
        .collect();
    for part in parts {
        for (a, p) in all.iter_mut().zip(part) {
            a.extend(p);
        }
    }
    all
}

/// Summarises `obs` (one cell, one metric), resampling from the stream of `key`.
pub fn summarise(
    obs: &[TimeToEvent],
    horizon: f64,
    cfg: &BootstrapConfig,
    key: &str,
) -> MetricSummary {
    let cell = CellSample::new(key.to_string(), vec![obs]);
    let (rmst, ert) = if cell.n() >= 2 {
        let mut reps = family_replicates(std::slice::from_ref(&cell), &[], &[("", horizon)], cfg);
        let mut r = reps.pop().expect("one metric");
        (
            r.rmst.pop().unwrap_or_default(),
            r.ert.pop().unwrap_or_default(),
        )
    } else {
        (Vec::new(), Vec::new())
    };
    summary_of(obs, &cell.categories[0], horizon, cfg, rmst, ert)
}

/// The summary of one cell from its sample and its bootstrap replicates of RMST and ERT.
pub fn summary_of(
    obs: &[TimeToEvent],
    cats: &Categories,
    horizon: f64,
    cfg: &BootstrapConfig,
    mut rmst_reps: Vec<f64>,
    mut ert_reps: Vec<f64>,
) -> MetricSummary {
    let n = cats.n();
    let events = cats.events(cats.counts());
    let fraction_ci = agresti_coull(events, n, cfg.confidence);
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
    let cells = [
        CellSample::new(cell_key(ids.0), vec![sup]),
        CellSample::new(cell_key(ids.1), vec![base]),
    ];
    let reps = if cells[0].n() >= 2 && cells[1].n() >= 2 {
        family_replicates(&cells, &[(0, 1)], &[(metric.name(), horizon)], cfg)
            .pop()
            .expect("one metric")
    } else {
        FamilyReplicates::default()
    };
    let (cs, cb) = (&cells[0].categories[0], &cells[1].categories[0]);
    comparison_of(
        ids,
        (sup, cs),
        (base, cb),
        (metric, horizon),
        cfg,
        power,
        &reps,
        (0, 1, 0),
    )
}

/// The stream key of a cell: its summaries and its comparisons resample from it.
pub fn cell_key(cell: usize) -> String {
    format!("cell={cell}")
}

/// A comparison from the two samples and the family's replicates: `which` = (index of the
/// supervised cell, of the baseline, of the pair) in `reps`.
#[allow(clippy::too_many_arguments)]
pub fn comparison_of(
    ids: (usize, usize),
    (sup, cs): (&[TimeToEvent], &Categories),
    (base, cb): (&[TimeToEvent], &Categories),
    (metric, horizon): (Metric, f64),
    cfg: &BootstrapConfig,
    power: Option<&PowerSearch>,
    reps: &FamilyReplicates,
    (which_s, which_b, which_pair): (usize, usize, usize),
) -> Comparison {
    let key = format!("cell={};baseline={};metric={}", ids.0, ids.1, metric.name());
    let tau = horizon;
    let (n_s, n_b) = (cs.n(), cb.n());
    let median_of = |c: &Categories, counts: &[u64]| c.median(counts).unwrap_or(f64::INFINITY);
    let delta_median_hat = median_of(cs, cs.counts()) - median_of(cb, cb.counts());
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
                cs,
                cb,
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

    let ranks = Ranks::new(cs, cb);
    let (rank_s, rank_b) = (&mut vec![0u64; ranks.len], &mut vec![0u64; ranks.len]);
    let mut medians: Vec<f64> = reps.median[which_s]
        .iter()
        .zip(&reps.median[which_b])
        .map(|(a, b)| a - b)
        .filter(|d| !d.is_nan())
        .collect();
    let mut rmsts: Vec<f64> = reps.rmst[which_s]
        .iter()
        .zip(&reps.rmst[which_b])
        .map(|(a, b)| a - b)
        .collect();
    let mut probs = reps.prob[which_pair].clone();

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
    let (events_s, events_b) = (before(cs), before(cb));
    if events_s + events_b == 0 {
        out.delta_rmst = out.delta_rmst.with(Caveat::NoEvents);
    } else if events_s.min(events_b) < FEW_EVENTS {
        out.delta_rmst = out.delta_rmst.with(Caveat::FewEvents);
    }
    out.delta_rmst = out.delta_rmst.flag_zero_width();

    Ranks::fold(&ranks.a, cs.counts(), rank_s);
    Ranks::fold(&ranks.b, cb.counts(), rank_b);
    let (ja, jb) = probability_below_jackknife(rank_s, rank_b);
    let p_ranked = probability_below(rank_s, rank_b);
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
/// p < 0.05. The splits run in parallel, each with its own generator.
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
    // A split is the first half of a partial Fisher–Yates shuffle of the runs, O(n) per split
    // (a hypergeometric draw per distinct value costs far more at every size measured).
    let runs: Vec<u32> = cats
        .counts()
        .iter()
        .enumerate()
        .flat_map(|(k, &c)| std::iter::repeat_n(k as u32, c as usize))
        .collect();
    let hits: u32 = (0..splits)
        .into_par_iter()
        .map(|i| {
            let mut rng =
                <crate::seed::SrlRng as rand::SeedableRng>::seed_from_u64(mix(seed, u64::from(i)));
            let mut a = vec![0; cats.len()];
            let mut order = runs.clone();
            for j in 0..half as usize {
                let pick = rng.random_range(j..order.len());
                order.swap(j, pick);
                a[order[j] as usize] += 1;
            }
            let b: Vec<u64> = cats.counts().iter().zip(&a).map(|(c, x)| c - x).collect();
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

/// The time-to-event part of a report: every cell's summary of every metric and every
/// comparison, each cell resampled once for all of them.
#[derive(Debug, Clone)]
pub struct TimeToEventAnalysis {
    /// Metrics, in report order.
    pub metrics: Vec<Metric>,
    /// Their horizons.
    pub horizons: Vec<f64>,
    /// `observations[cell][metric]`, in replicate order.
    pub observations: Vec<Vec<Vec<TimeToEvent>>>,
    /// `summaries[cell][metric]`.
    pub summaries: Vec<Vec<MetricSummary>>,
    /// Comparisons, by supervised cell then metric.
    pub comparisons: Vec<Comparison>,
}

/// Summarises and compares every cell on every time-to-event metric (power simulated when
/// `power` is given); `None` when `stop` was set before it finished.
pub fn time_to_event(
    experiment: &Experiment,
    runs: &[RunRecord],
    cfg: &BootstrapConfig,
    power: Option<&PowerSearch>,
    stop: &AtomicBool,
) -> Option<TimeToEventAnalysis> {
    let stopped = || stop.load(Ordering::Relaxed);
    let cells = experiment.cells();
    let metrics = Metric::of(experiment);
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
    // Families: each baseline with the supervised cells compared with it, every other cell on
    // its own; a cell's resamples are drawn once and serve its summary and its comparisons.
    let mut families: Vec<Vec<usize>> = Vec::new();
    let mut family_of: Vec<Option<usize>> = vec![None; cells.len()];
    for cell in cells {
        let baseline = (!cell.is_baseline())
            .then(|| baseline_of(cells, cell))
            .flatten();
        match baseline {
            Some(b) => {
                let f = *family_of[b].get_or_insert_with(|| {
                    families.push(vec![b]);
                    families.len() - 1
                });
                if family_of[cell.id].is_none() {
                    families[f].push(cell.id);
                    family_of[cell.id] = Some(f);
                }
            }
            None if family_of[cell.id].is_none() => {
                families.push(vec![cell.id]);
                family_of[cell.id] = Some(families.len() - 1);
            }
            None => {}
        }
    }
    type FamilyResult = (Vec<(usize, usize, MetricSummary)>, Vec<(usize, Comparison)>);
    let named: Vec<(&str, f64)> = metrics
        .iter()
        .map(|m| m.name())
        .zip(horizons.iter().copied())
        .collect();
    let results: Option<Vec<FamilyResult>> = families
        .par_iter()
        .map(|members| {
            (!stopped()).then(|| {
                let cells_of: Vec<CellSample<'_>> = members
                    .iter()
                    .map(|&c| {
                        CellSample::new(
                            cell_key(c),
                            observations[c].iter().map(Vec::as_slice).collect(),
                        )
                    })
                    .collect();
                // Member 0 is the baseline of the others (when it is one).
                let pairs: Vec<(usize, usize)> = (1..members.len()).map(|k| (k, 0)).collect();
                let reps = family_replicates(&cells_of, &pairs, &named, cfg);
                let mut summaries = Vec::new();
                let mut comparisons = Vec::new();
                for (m, (&metric, &tau)) in metrics.iter().zip(&horizons).enumerate() {
                    for (k, &c) in members.iter().enumerate() {
                        let (rmst, ert) = if cells_of[k].n() >= 2 {
                            (reps[m].rmst[k].clone(), reps[m].ert[k].clone())
                        } else {
                            (Vec::new(), Vec::new())
                        };
                        let cats = &cells_of[k].categories[m];
                        summaries.push((
                            c,
                            m,
                            summary_of(&observations[c][m], cats, tau, cfg, rmst, ert),
                        ));
                    }
                    for (p, &(k, b)) in pairs.iter().enumerate() {
                        let (c, base) = (members[k], members[b]);
                        let comparison = comparison_of(
                            (c, base),
                            (&observations[c][m], &cells_of[k].categories[m]),
                            (&observations[base][m], &cells_of[b].categories[m]),
                            (metric, tau),
                            cfg,
                            power,
                            &reps[m],
                            (k, b, p),
                        );
                        comparisons.push((c * metrics.len() + m, comparison));
                    }
                }
                (summaries, comparisons)
            })
        })
        .collect();
    let mut summaries: Vec<Vec<Option<MetricSummary>>> =
        vec![vec![None; metrics.len()]; cells.len()];
    let mut comparisons: Vec<(usize, Comparison)> = Vec::new();
    for (sums, comps) in results? {
        for (c, m, summary) in sums {
            summaries[c][m] = Some(summary);
        }
        comparisons.extend(comps);
    }
    let summaries: Vec<Vec<MetricSummary>> = summaries
        .into_iter()
        .map(|row| {
            row.into_iter()
                .map(|s| s.expect("every cell summarised"))
                .collect()
        })
        .collect();
    comparisons.sort_by_key(|(order, _)| *order);
    let comparisons: Vec<Comparison> = comparisons.into_iter().map(|(_, c)| c).collect();
    Some(TimeToEventAnalysis {
        metrics,
        horizons,
        observations,
        summaries,
        comparisons,
    })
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
    let cells = experiment.cells();
    let TimeToEventAnalysis {
        metrics,
        horizons,
        observations,
        summaries,
        comparisons,
    } = time_to_event(experiment, runs, cfg, Some(&PowerSearch::default()), stop)?;
    let mut comparisons = comparisons;

    let measures = Measure::of(experiment);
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
