//! Resampling by counts. A sample is held as its distinct values (categories) with their
//! multiplicities, and a bootstrap resample is a new set of multiplicities drawn from
//! Multinomial(n; counts / n). Every estimate then costs O(categories), whatever n: a grid-world
//! metric has at most 2 × (budget + 1) categories, so the report of a million-run sweep resamples
//! as fast as that of a thousand runs.
//!
//! The multinomial is drawn by [`Resampler`] in one of two exact ways, chosen by the sample's
//! shape alone (so the random stream is fixed by the data): n uniform indices when n is small
//! against the number of categories, sequential binomial draws otherwise. The estimates computed
//! from counts are the same functions of the data as from the observations themselves (tested).

use rand::Rng;
use rand_distr::{Binomial, Distribution};

use super::survival::{KaplanMeier, LogRank, TimeToEvent, half_verdict, log_rank_from};

/// Draws a resample's multiplicities by sequential binomials: category i gets
/// Binomial(left, counts\[i\] / weight left), exact for any n in O(categories).
pub fn multinomial<R: Rng + ?Sized>(counts: &[u64], n: u64, rng: &mut R, out: &mut [u64]) {
    let total: u64 = counts.iter().sum();
    let (mut left, mut weight) = (n, total);
    for (i, (&c, o)) in counts.iter().zip(out.iter_mut()).enumerate() {
        *o = if left == 0 || c == 0 {
            0
        } else if c >= weight || i + 1 == counts.len() {
            left
        } else {
            Binomial::new(left, c as f64 / weight as f64)
                .expect("a probability in [0, 1]")
                .sample(rng)
        };
        left -= *o;
        weight -= c;
    }
}

/// Below this many observations per category a resample is drawn as n indices (O(n) cheap
/// draws); above it as binomials (O(categories) draws, each dearer for its setup).
const INDEX_DRAWS_PER_CATEGORY: u64 = 64;

/// Draws bootstrap resamples (as multiplicities) of one sample given by its multiplicities.
#[derive(Debug, Clone)]
pub struct Resampler {
    counts: Vec<u64>,
    n: u64,
    /// The category of each observation, when resamples are drawn as indices.
    category_of: Option<Vec<u32>>,
}

impl Resampler {
    /// A resampler of the sample with multiplicities `counts`.
    pub fn new(counts: &[u64]) -> Self {
        let n: u64 = counts.iter().sum();
        let by_index =
            n <= INDEX_DRAWS_PER_CATEGORY * counts.len() as u64 && n < u64::from(u32::MAX);
        let category_of = by_index.then(|| {
            counts
                .iter()
                .enumerate()
                .flat_map(|(k, &c)| std::iter::repeat_n(k as u32, c as usize))
                .collect()
        });
        Resampler {
            counts: counts.to_vec(),
            n,
            category_of,
        }
    }

    /// Observations per resample.
    pub fn n(&self) -> u64 {
        self.n
    }

    /// Draws the multiplicities of one resample of n observations into `out`.
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [u64]) {
        self.draw_size(self.n, rng, out);
    }

    /// Draws the multiplicities of `size` observations drawn with replacement into `out` (for
    /// simulating a sweep of another size from this sample).
    pub fn draw_size<R: Rng + ?Sized>(&self, size: u64, rng: &mut R, out: &mut [u64]) {
        out.fill(0);
        match &self.category_of {
            Some(category_of) if size <= INDEX_DRAWS_PER_CATEGORY * self.counts.len() as u64 => {
                draw_runs::<R, 1>(category_of, size, rng, out)
            }
            _ => multinomial(&self.counts, size, rng, out),
        }
    }
}

/// Below this many runs per category (summed over the metrics) a set of runs observed under
/// several metrics is resampled by drawing runs, each draw counting in every metric at once;
/// above it each metric's multiplicities are drawn as binomials on their own.
const JOINT_DRAWS_PER_CATEGORY: u64 = 32;

/// Bootstrap resamples of one set of runs observed under several metrics. Drawing runs (while
/// n is small against the categories) makes every metric's resample one of the same runs, and
/// costs one draw per run for all the metrics; for large n each metric's multiplicities are
/// drawn as binomials on their own, in O(categories) — their joint distribution is then not
/// kept, which no estimate uses (each is of one metric).
#[derive(Debug, Clone)]
pub struct JointResampler {
    per_metric: Vec<Resampler>,
    /// Where each metric's multiplicities start in the flat counts (and, last, their length).
    offsets: Vec<usize>,
    /// `slots[run · metrics + m]`: where run's category under metric m sits in the flat
    /// counts, when runs are drawn.
    slots: Option<Vec<u32>>,
    n: u64,
}

impl JointResampler {
    /// A resampler of `runs` observations, metric m's run i falling in category
    /// `category_of[m][i]` of `categories[m]`.
    pub fn new(categories: &[&Categories], category_of: Vec<Vec<u32>>) -> Self {
        let n = categories.first().map_or(0, |c| c.n());
        let mut offsets = vec![0];
        for c in categories {
            offsets.push(offsets.last().copied().unwrap_or(0) + c.len());
        }
        let total = *offsets.last().unwrap_or(&0) as u64;
        let joint = n <= JOINT_DRAWS_PER_CATEGORY * total && total < u64::from(u32::MAX);
        let metrics = categories.len();
        let slots = joint.then(|| {
            let mut slots = vec![0u32; n as usize * metrics];
            for (m, cats) in category_of.iter().enumerate() {
                for (run, &k) in cats.iter().enumerate() {
                    slots[run * metrics + m] = (offsets[m] + k as usize) as u32;
                }
            }
            slots
        });
        JointResampler {
            per_metric: categories
                .iter()
                .map(|c| Resampler {
                    counts: c.counts().to_vec(),
                    n,
                    category_of: None,
                })
                .collect(),
            offsets,
            slots,
            n,
        }
    }

    /// Whether runs are drawn (one stream for all metrics) rather than each metric's counts.
    pub fn joint(&self) -> bool {
        self.slots.is_some()
    }

    /// The flat counts' layout: metric m's multiplicities are `counts[offsets[m]..offsets[m + 1]]`.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Draws one resample into the flat `counts` (see [`Self::offsets`]); `rngs[0]` serves every
    /// metric when runs are drawn, `rngs[m]` metric m otherwise.
    pub fn draw<R: Rng>(&self, rngs: &mut [R], counts: &mut [u64]) {
        counts.fill(0);
        match &self.slots {
            Some(slots) => match self.per_metric.len() {
                1 => draw_runs::<R, 1>(slots, self.n, &mut rngs[0], counts),
                2 => draw_runs::<R, 2>(slots, self.n, &mut rngs[0], counts),
                3 => draw_runs::<R, 3>(slots, self.n, &mut rngs[0], counts),
                4 => draw_runs::<R, 4>(slots, self.n, &mut rngs[0], counts),
                5 => draw_runs::<R, 5>(slots, self.n, &mut rngs[0], counts),
                m => draw_runs_dyn(slots, m, self.n, &mut rngs[0], counts),
            },
            None => {
                for (m, (resampler, rng)) in self.per_metric.iter().zip(rngs).enumerate() {
                    let out = &mut counts[self.offsets[m]..self.offsets[m + 1]];
                    multinomial(&resampler.counts, self.n, rng, out);
                }
            }
        }
    }
}

/// Draws `size` of the `slots.len() / M` runs uniformly with replacement (32 bits of a 64-bit
/// output each, Lemire's multiply-and-reject: exactly uniform) and counts each in its `M` slots.
/// (Four 16-bit draws per output measured slower: the counting, not the generator, is the cost.)
fn draw_runs<R: Rng + ?Sized, const M: usize>(
    slots: &[u32],
    size: u64,
    rng: &mut R,
    counts: &mut [u64],
) {
    let (slots, _) = slots.as_chunks::<M>();
    let n = slots.len() as u64;
    if n == 0 {
        return;
    }
    let mask = (1u64 << 32) - 1;
    let threshold = ((1u64 << 32) - n) % n;
    let mut count = |x: u64| -> bool {
        let m = x * n;
        if m & mask < threshold {
            return false;
        }
        for &slot in &slots[(m >> 32) as usize] {
            counts[slot as usize] += 1;
        }
        true
    };
    let mut left = size;
    while left >= 2 {
        let word = rng.next_u64();
        left -= u64::from(count(word & mask));
        left -= u64::from(count(word >> 32));
    }
    while left > 0 {
        left -= u64::from(count(rng.next_u64() & mask));
    }
}

/// [`draw_runs`] for any number of metrics.
fn draw_runs_dyn<R: Rng + ?Sized>(
    slots: &[u32],
    metrics: usize,
    n: u64,
    rng: &mut R,
    counts: &mut [u64],
) {
    if n == 0 {
        return;
    }
    let mask = (1u64 << 32) - 1;
    let threshold = ((1u64 << 32) - n) % n;
    let mut left = n;
    while left > 0 {
        let m = (rng.next_u64() & mask) * n;
        if m & mask < threshold {
            continue;
        }
        let run = (m >> 32) as usize;
        for &slot in &slots[run * metrics..(run + 1) * metrics] {
            counts[slot as usize] += 1;
        }
        left -= 1;
    }
}

/// A censored sample as its distinct (time, observed) categories, in time order (an event
/// before a censoring at the same time), with their multiplicities.
#[derive(Debug, Clone, PartialEq)]
pub struct Categories {
    times: Vec<f64>,
    observed: Vec<bool>,
    counts: Vec<u64>,
}

impl Categories {
    /// The categories of `data`.
    pub fn new(data: &[TimeToEvent]) -> Self {
        let mut keys: Vec<(f64, bool)> = data.iter().map(|o| (o.time, o.observed)).collect();
        keys.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
        let mut c = Categories {
            times: Vec::new(),
            observed: Vec::new(),
            counts: Vec::new(),
        };
        for (t, o) in keys {
            match (c.times.last(), c.observed.last()) {
                (Some(&lt), Some(&lo)) if lt == t && lo == o => {
                    *c.counts.last_mut().expect("a category") += 1;
                }
                _ => {
                    c.times.push(t);
                    c.observed.push(o);
                    c.counts.push(1);
                }
            }
        }
        c
    }

    /// Number of observations.
    pub fn n(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The category of observation `o` (one of the sample's).
    pub fn index_of(&self, o: &TimeToEvent) -> usize {
        let first = self.times.partition_point(|&t| t < o.time);
        (first..self.times.len())
            .find(|&k| self.times[k] == o.time && self.observed[k] == o.observed)
            .expect("an observation of the sample")
    }

    /// Number of categories.
    pub fn len(&self) -> usize {
        self.counts.len()
    }

    /// Whether the sample is empty.
    pub fn is_empty(&self) -> bool {
        self.counts.is_empty()
    }

    /// The sample's own multiplicities.
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    /// The categories' times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Whether each category is an event.
    pub fn observed(&self) -> &[bool] {
        &self.observed
    }

    /// Events among multiplicities `counts`.
    pub fn events(&self, counts: &[u64]) -> u64 {
        counts
            .iter()
            .zip(&self.observed)
            .filter(|(_, o)| **o)
            .map(|(c, _)| c)
            .sum()
    }

    /// Calls `visit(time, at_risk, events, leaving)` for each distinct time with a positive
    /// multiplicity, in time order.
    fn walk(&self, counts: &[u64], mut visit: impl FnMut(f64, u64, u64, u64) -> bool) {
        let mut at_risk: u64 = counts.iter().sum();
        let mut i = 0;
        while i < self.times.len() && at_risk > 0 {
            let t = self.times[i];
            let (mut d, mut total) = (0u64, 0u64);
            while i < self.times.len() && self.times[i] == t {
                total += counts[i];
                if self.observed[i] {
                    d += counts[i];
                }
                i += 1;
            }
            if total == 0 {
                continue;
            }
            if !visit(t, at_risk, d, total) {
                return;
            }
            at_risk -= total;
        }
    }

    /// The Kaplan–Meier estimate of the sample with multiplicities `counts`.
    pub fn kaplan_meier(&self, counts: &[u64]) -> KaplanMeier {
        let mut rows: Vec<(f64, u64, u64)> = Vec::with_capacity(self.times.len());
        self.walk(counts, |t, _, d, total| {
            rows.push((t, d, total));
            true
        });
        KaplanMeier::from_counts(&rows, counts.iter().sum())
    }

    /// The restricted mean to `tau` of the sample with multiplicities `counts`, with the same
    /// operations in the same order as [`KaplanMeier::restricted_mean`], without building it.
    pub fn restricted_mean(&self, counts: &[u64], tau: f64) -> f64 {
        let (mut area, mut previous_time, mut previous_s, mut s) = (0.0, 0.0, 1.0, 1.0);
        self.walk(counts, |t, at_risk, d, _| {
            s *= 1.0 - d as f64 / at_risk as f64;
            if t >= tau {
                return false;
            }
            area += previous_s * (t - previous_time);
            previous_time = t;
            previous_s = s;
            true
        });
        area + previous_s * (tau - previous_time)
    }

    /// In one pass over multiplicities `counts`: the restricted mean to `tau` (as
    /// [`Self::restricted_mean`]), the events (as [`Self::events`]) and, when `median` is
    /// asked for, the median (as [`Self::median`]; ∞ where not reached).
    pub fn restricted_mean_events_median(
        &self,
        counts: &[u64],
        tau: f64,
        median: bool,
    ) -> (f64, u64, f64) {
        let mut at_risk: u64 = counts.iter().sum();
        let (mut area, mut previous_time, mut previous_s, mut s) = (0.0, 0.0, 1.0, 1.0);
        let (mut events, mut k, mut found) = (0u64, 0u32, !median);
        let mut med = f64::INFINITY;
        let mut area_done = false;
        let mut i = 0;
        while i < self.times.len() && at_risk > 0 {
            let t = self.times[i];
            let (mut d, mut total) = (0u64, 0u64);
            while i < self.times.len() && self.times[i] == t {
                total += counts[i];
                if self.observed[i] {
                    d += counts[i];
                }
                i += 1;
            }
            if total == 0 {
                continue;
            }
            events += d;
            s *= 1.0 - d as f64 / at_risk as f64;
            if !area_done {
                if t >= tau {
                    area_done = true;
                } else {
                    area += previous_s * (t - previous_time);
                    previous_time = t;
                    previous_s = s;
                }
            }
            if !found && d > 0 {
                k += 1;
                let factors = || {
                    let mut f = Vec::new();
                    self.walk(counts, |u, n, d, _| {
                        if d > 0 {
                            f.push((n, d));
                        }
                        u < t
                    });
                    f
                };
                if half_verdict(s, k, factors) {
                    med = t;
                    found = true;
                }
            }
            at_risk -= total;
        }
        (area + previous_s * (tau - previous_time), events, med)
    }

    /// The Kaplan–Meier median of the sample with multiplicities `counts` (as
    /// [`KaplanMeier::median`]; `None` when S stays above ½).
    pub fn median(&self, counts: &[u64]) -> Option<f64> {
        let mut k = 0;
        let mut s = 1.0;
        let mut found = None;
        self.walk(counts, |t, at_risk, d, _| {
            if d == 0 {
                return true;
            }
            k += 1;
            s *= 1.0 - d as f64 / at_risk as f64;
            let factors = || {
                let mut f = Vec::new();
                self.walk(counts, |u, n, d, _| {
                    if d > 0 {
                        f.push((n, d));
                    }
                    u < t
                });
                f
            };
            if half_verdict(s, k, factors) {
                found = Some(t);
                return false;
            }
            true
        });
        found
    }

    /// `estimate(counts with one observation of category k left out)` for every category k,
    /// with the multiplicity of each: the jackknife in O(categories × cost of `estimate`).
    pub fn jackknife(&self, mut estimate: impl FnMut(&[u64]) -> f64) -> Jackknife {
        let mut counts = self.counts.clone();
        let values = (0..counts.len())
            .map(|k| {
                counts[k] -= 1;
                let v = estimate(&counts);
                counts[k] += 1;
                v
            })
            .collect();
        Jackknife {
            values,
            counts: self.counts.clone(),
        }
    }
}

/// A sample's jackknife grouped by category: leaving out any one of the `counts[k]` observations
/// of category k gives `values[k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Jackknife {
    /// The leave-one-out estimate per category.
    pub values: Vec<f64>,
    /// Observations per category.
    pub counts: Vec<u64>,
}

impl Jackknife {
    /// The jackknife of a sample of distinct observations (`values[i]` leaves out observation i).
    pub fn ungrouped(values: Vec<f64>) -> Self {
        let counts = vec![1; values.len()];
        Jackknife { values, counts }
    }

    /// The same values shifted by `offset` and scaled by `scale` (the jackknife of a · θ + b).
    pub fn affine(&self, scale: f64, offset: f64) -> Self {
        Jackknife {
            values: self.values.iter().map(|v| scale * v + offset).collect(),
            counts: self.counts.clone(),
        }
    }
}

/// The log-rank test between the samples with multiplicities `counts_a` over `a` and
/// `counts_b` over `b` (the same test as [`super::survival::log_rank`] on the observations).
pub fn log_rank_counts(
    a: &Categories,
    counts_a: &[u64],
    b: &Categories,
    counts_b: &[u64],
) -> LogRank {
    let (oe, v) = log_rank_terms(a, counts_a, b, counts_b);
    log_rank_from(oe, v)
}

/// Observed − expected events of group a and the hypergeometric variance, summed over the
/// distinct times (Mantel).
pub fn log_rank_terms(
    a: &Categories,
    counts_a: &[u64],
    b: &Categories,
    counts_b: &[u64],
) -> (f64, f64) {
    let (mut n_a, mut n_b): (f64, f64) = (
        counts_a.iter().sum::<u64>() as f64,
        counts_b.iter().sum::<u64>() as f64,
    );
    let (mut ia, mut ib) = (0, 0);
    let (mut observed_minus_expected, mut variance) = (0.0, 0.0);
    while ia < a.len() || ib < b.len() {
        let t = match (a.times.get(ia), b.times.get(ib)) {
            (Some(&x), Some(&y)) => x.min(y),
            (Some(&x), None) => x,
            (None, Some(&y)) => y,
            (None, None) => break,
        };
        let (mut d_a, mut d_b, mut leave_a, mut leave_b) = (0.0, 0.0, 0.0, 0.0);
        while ia < a.len() && a.times[ia] == t {
            let c = counts_a[ia] as f64;
            leave_a += c;
            if a.observed[ia] {
                d_a += c;
            }
            ia += 1;
        }
        while ib < b.len() && b.times[ib] == t {
            let c = counts_b[ib] as f64;
            leave_b += c;
            if b.observed[ib] {
                d_b += c;
            }
            ib += 1;
        }
        let d = d_a + d_b;
        let n = n_a + n_b;
        if d > 0.0 && n > 0.0 {
            observed_minus_expected += d_a - d * n_a / n;
            if n > 1.0 {
                variance += d * (n_a / n) * (n_b / n) * (n - d) / (n - 1.0);
            }
        }
        n_a -= leave_a;
        n_b -= leave_b;
    }
    (observed_minus_expected, variance)
}

/// The ranks of two censored samples' categories in their union, for P(A < B): an event ranks by
/// its time, and every censored observation above every event, tied with the others (the sweep
/// censors only at the horizon, where Gehan's scoring and this ranking agree).
#[derive(Debug, Clone)]
pub struct Ranks {
    /// Rank of each category of a.
    pub a: Vec<usize>,
    /// Rank of each category of b.
    pub b: Vec<usize>,
    /// Number of ranks.
    pub len: usize,
}

impl Ranks {
    /// Ranks of `a` and `b` in their union.
    pub fn new(a: &Categories, b: &Categories) -> Self {
        let key = |c: &Categories, k: usize| {
            if c.observed[k] {
                c.times[k]
            } else {
                f64::INFINITY
            }
        };
        let mut keys: Vec<f64> = (0..a.len())
            .map(|k| key(a, k))
            .chain((0..b.len()).map(|k| key(b, k)))
            .collect();
        keys.sort_by(f64::total_cmp);
        keys.dedup();
        let rank = |c: &Categories, k: usize| keys.partition_point(|&x| x < key(c, k));
        Ranks {
            a: (0..a.len()).map(|k| rank(a, k)).collect(),
            b: (0..b.len()).map(|k| rank(b, k)).collect(),
            len: keys.len(),
        }
    }

    /// Multiplicities by rank of a sample's multiplicities by category.
    pub fn fold(ranks: &[usize], counts: &[u64], out: &mut [u64]) {
        out.fill(0);
        for (&r, &c) in ranks.iter().zip(counts) {
            out[r] += c;
        }
    }
}

/// P(A < B) with ties ½, from the multiplicities of two samples over a common ordering of
/// their values: `rank_a[k]` and `rank_b[k]` count the observations of rank k.
pub fn probability_below(rank_a: &[u64], rank_b: &[u64]) -> f64 {
    let (na, nb): (u64, u64) = (rank_a.iter().sum(), rank_b.iter().sum());
    let mut above = nb as f64;
    let mut sum = 0.0;
    for (ca, cb) in rank_a.iter().zip(rank_b) {
        above -= *cb as f64;
        sum += *ca as f64 * (above + 0.5 * *cb as f64);
    }
    sum / (na as f64 * nb as f64)
}

/// The jackknife of [`probability_below`] for both samples, grouped by rank: leaving out one
/// observation of rank k from a (first) or from b (second).
pub fn probability_below_jackknife(rank_a: &[u64], rank_b: &[u64]) -> (Jackknife, Jackknife) {
    let (na, nb): (u64, u64) = (rank_a.iter().sum(), rank_b.iter().sum());
    let (na_f, nb_f) = (na as f64, nb as f64);
    // score_a[k]: pairs won by one a of rank k (b above, ½ per b tied); score_b[k]: pairs won
    // against one b of rank k (a below, ½ per a tied).
    let mut score_a = vec![0.0; rank_a.len()];
    let mut score_b = vec![0.0; rank_b.len()];
    let mut b_above = nb_f;
    let mut a_below = 0.0;
    for k in 0..rank_a.len() {
        b_above -= rank_b[k] as f64;
        score_a[k] = b_above + 0.5 * rank_b[k] as f64;
        score_b[k] = a_below + 0.5 * rank_a[k] as f64;
        a_below += rank_a[k] as f64;
    }
    let total: f64 = rank_a
        .iter()
        .zip(&score_a)
        .map(|(&c, s)| c as f64 * s)
        .sum();
    let keep =
        |counts: &[u64]| -> Vec<usize> { (0..counts.len()).filter(|&k| counts[k] > 0).collect() };
    let (ka, kb) = (keep(rank_a), keep(rank_b));
    let a = Jackknife {
        values: ka
            .iter()
            .map(|&k| (total - score_a[k]) / ((na_f - 1.0) * nb_f))
            .collect(),
        counts: ka.iter().map(|&k| rank_a[k]).collect(),
    };
    let b = Jackknife {
        values: kb
            .iter()
            .map(|&k| (total - score_b[k]) / (na_f * (nb_f - 1.0)))
            .collect(),
        counts: kb.iter().map(|&k| rank_b[k]).collect(),
    };
    (a, b)
}

/// An uncensored sample of values as its distinct values, ascending, with their multiplicities.
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    values: Vec<f64>,
    counts: Vec<u64>,
}

impl Values {
    /// The distinct values of `data` (NaNs are not allowed).
    pub fn new(data: &[f64]) -> Self {
        let mut sorted = data.to_vec();
        sorted.sort_by(f64::total_cmp);
        let mut v = Values {
            values: Vec::new(),
            counts: Vec::new(),
        };
        for x in sorted {
            if v.values.last() == Some(&x) {
                *v.counts.last_mut().expect("a value") += 1;
            } else {
                v.values.push(x);
                v.counts.push(1);
            }
        }
        v
    }

    /// The distinct values, ascending.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Their multiplicities.
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    /// Number of observations.
    pub fn n(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The mean of the sample with multiplicities `counts`.
    pub fn mean(&self, counts: &[u64]) -> f64 {
        let n: u64 = counts.iter().sum();
        let sum: f64 = self
            .values
            .iter()
            .zip(counts)
            .map(|(v, &c)| v * c as f64)
            .sum();
        sum / n as f64
    }

    /// The type-7 quantile (numpy's default) of the sample with multiplicities `counts`.
    pub fn quantile(&self, counts: &[u64], p: f64) -> f64 {
        let n: u64 = counts.iter().sum();
        if n == 0 {
            return f64::NAN;
        }
        let h = (n - 1) as f64 * p;
        let lower = h.floor() as u64;
        let frac = h - lower as f64;
        let (a, b) = (
            self.at(counts, lower),
            self.at(counts, (lower + 1).min(n - 1)),
        );
        a + (b - a) * frac
    }

    /// The value of sorted position `i` (from 0).
    fn at(&self, counts: &[u64], i: u64) -> f64 {
        let mut seen = 0;
        for (v, &c) in self.values.iter().zip(counts) {
            seen += c;
            if i < seen {
                return *v;
            }
        }
        f64::NAN
    }

    /// `estimate(counts with one observation of value k left out)` for every distinct value.
    pub fn jackknife(&self, mut estimate: impl FnMut(&[u64]) -> f64) -> Jackknife {
        let mut counts = self.counts.clone();
        let values = (0..counts.len())
            .map(|k| {
                counts[k] -= 1;
                let v = estimate(&counts);
                counts[k] += 1;
                v
            })
            .collect();
        Jackknife {
            values,
            counts: self.counts.clone(),
        }
    }
}

/// The ranks of two value samples in their union (ascending), for P(A < B).
pub fn value_ranks(a: &Values, b: &Values) -> Ranks {
    let mut keys: Vec<f64> = a.values.iter().chain(&b.values).copied().collect();
    keys.sort_by(f64::total_cmp);
    keys.dedup();
    let rank = |v: &f64| keys.partition_point(|x| x < v);
    Ranks {
        a: a.values.iter().map(rank).collect(),
        b: b.values.iter().map(rank).collect(),
        len: keys.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::compare::probability_of_improvement;
    use crate::stats::survival::log_rank;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn sample() -> Vec<TimeToEvent> {
        [3.0, 5.0, 5.0, 7.0, 7.0, 9.0]
            .into_iter()
            .map(TimeToEvent::event)
            .chain([TimeToEvent::censored(5.0), TimeToEvent::censored(10.0)])
            .collect()
    }

    #[test]
    fn counts_give_the_same_estimates_as_observations() {
        let data = sample();
        let c = Categories::new(&data);
        assert_eq!(c.len(), 6);
        let km = c.kaplan_meier(c.counts());
        assert_eq!(km, KaplanMeier::fit(&data));
        assert_eq!(c.median(c.counts()), km.median());
        for tau in [4.0, 8.0, 10.0, 12.0] {
            assert_eq!(c.restricted_mean(c.counts(), tau), km.restricted_mean(tau));
        }
        let other: Vec<TimeToEvent> = [2.0, 4.0, 6.0]
            .into_iter()
            .map(TimeToEvent::event)
            .collect();
        let o = Categories::new(&other);
        let lr = log_rank_counts(&c, c.counts(), &o, o.counts());
        assert_eq!(lr, log_rank(&data, &other));
    }

    #[test]
    fn one_pass_gives_the_restricted_mean_the_events_and_the_median() {
        let c = Categories::new(&sample());
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let resampler = Resampler::new(c.counts());
        let mut counts = vec![0; c.len()];
        for _ in 0..500 {
            resampler.draw(&mut rng, &mut counts);
            for tau in [4.0, 6.5, 9.5, 10.0, 12.0] {
                let (r, e, m) = c.restricted_mean_events_median(&counts, tau, true);
                assert_eq!(r, c.restricted_mean(&counts, tau));
                assert_eq!(e, c.events(&counts));
                assert_eq!(m, c.median(&counts).unwrap_or(f64::INFINITY));
            }
        }
    }

    #[test]
    fn jackknife_by_category_equals_leaving_out_each_observation() {
        let data = sample();
        let c = Categories::new(&data);
        let jack = c.jackknife(|counts| c.restricted_mean(counts, 9.5));
        for (i, _) in data.iter().enumerate() {
            let rest: Vec<TimeToEvent> = data
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, o)| *o)
                .collect();
            let want = KaplanMeier::fit(&rest).restricted_mean(9.5);
            let o = data[i];
            let k = (0..c.len())
                .find(|&k| c.times()[k] == o.time && c.observed()[k] == o.observed)
                .unwrap();
            assert!((jack.values[k] - want).abs() < 1e-12);
        }
        assert_eq!(jack.counts.iter().sum::<u64>(), 8);
    }

    #[test]
    fn rank_probability_and_its_jackknife_match_the_pairwise_definition() {
        let a = sample();
        let b: Vec<TimeToEvent> = [4.0, 5.0, 8.0]
            .into_iter()
            .map(TimeToEvent::event)
            .chain([TimeToEvent::censored(10.0)])
            .collect();
        let (ca, cb) = (Categories::new(&a), Categories::new(&b));
        let ranks = Ranks::new(&ca, &cb);
        let (mut ra, mut rb) = (vec![0; ranks.len], vec![0; ranks.len]);
        Ranks::fold(&ranks.a, ca.counts(), &mut ra);
        Ranks::fold(&ranks.b, cb.counts(), &mut rb);
        // The censored 5 in `a` ranks with the censored (not by Gehan at time 5): compare on
        // samples whose censoring is at the end.
        let a_end: Vec<TimeToEvent> = a
            .iter()
            .map(|o| {
                if o.observed {
                    *o
                } else {
                    TimeToEvent::censored(10.0)
                }
            })
            .collect();
        assert_eq!(
            probability_below(&ra, &rb),
            probability_of_improvement(&a_end, &b)
        );
        let (ja, jb) = probability_below_jackknife(&ra, &rb);
        for i in 0..a_end.len() {
            let rest: Vec<TimeToEvent> = (0..a_end.len())
                .filter(|&j| j != i)
                .map(|j| a_end[j])
                .collect();
            let want = probability_of_improvement(&rest, &b);
            assert!(
                ja.values.iter().any(|v| (v - want).abs() < 1e-12),
                "{want} {:?}",
                ja.values
            );
        }
        for i in 0..b.len() {
            let rest: Vec<TimeToEvent> = (0..b.len()).filter(|&j| j != i).map(|j| b[j]).collect();
            let want = probability_of_improvement(&a_end, &rest);
            assert!(
                jb.values.iter().any(|v| (v - want).abs() < 1e-12),
                "{want} {:?}",
                jb.values
            );
        }
        assert_eq!(ja.counts.iter().sum::<u64>(), 8);
        assert_eq!(jb.counts.iter().sum::<u64>(), 4);
    }

    #[test]
    fn both_draws_keep_the_total_and_the_proportions() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let counts = [100, 0, 300, 600];
        let mut out = [0; 4];
        let by_index = Resampler::new(&[1, 0, 3, 6]).category_of.unwrap();
        assert_eq!(by_index, [0, 2, 2, 2, 3, 3, 3, 3, 3, 3]);
        // 1 000 runs in 4 categories: binomials; the same as indices.
        let binomials = Resampler::new(&counts);
        assert!(binomials.category_of.is_none());
        let indices = Resampler {
            category_of: Some(
                by_index
                    .iter()
                    .flat_map(|&k| std::iter::repeat_n(k, 100))
                    .collect(),
            ),
            ..binomials.clone()
        };
        for (resampler, name) in [(indices, "indices"), (binomials, "binomials")] {
            let mut sums = [0u64; 4];
            for _ in 0..4_000 {
                resampler.draw(&mut rng, &mut out);
                assert_eq!(out.iter().sum::<u64>(), 1_000);
                assert_eq!(out[1], 0);
                for (s, o) in sums.iter_mut().zip(out) {
                    *s += o;
                }
            }
            // Means 100, 0, 300, 600 per draw: over 4 000 draws within 4 standard errors.
            for (s, c) in sums.iter().zip(counts) {
                let p = c as f64 / 1_000.0;
                let se = (1_000.0 * p * (1.0 - p) / 4_000.0).sqrt();
                assert!(
                    (*s as f64 / 4_000.0 - c as f64).abs() <= 4.0 * se + 1e-9,
                    "{name}: {sums:?}"
                );
            }
        }
    }

    #[test]
    fn probability_below_counts_ties_half() {
        // a = {1, 2}, b = {2, 3}: pairs (1,2) (1,3) (2,3) below, (2,2) tied: (3 + 0.5) / 4.
        assert_eq!(probability_below(&[1, 1, 0], &[0, 1, 1]), 3.5 / 4.0);
    }

    #[test]
    fn value_quantiles_by_counts_match_sorted_quantiles() {
        let data = [3.0, 1.0, 2.0, 2.0, 8.0, 5.0, 5.0, 5.0];
        let v = Values::new(&data);
        let mut sorted = data.to_vec();
        sorted.sort_by(f64::total_cmp);
        for p in [0.0, 0.1, 0.25, 0.5, 0.8, 1.0] {
            assert_eq!(
                v.quantile(v.counts(), p),
                crate::stats::quantile(&sorted, p)
            );
        }
        assert_eq!(v.mean(v.counts()), data.iter().sum::<f64>() / 8.0);
    }
}
