//! Comparing two samples: probability of improvement (Mann–Whitney with Gehan's scoring of
//! censored pairs), Welch's t-test and Holm's adjustment.

use statrs::distribution::{ContinuousCDF, StudentsT};

use super::descriptive::{mean, variance};
use super::survival::TimeToEvent;

/// Gehan's score of one pair: 1 if `x` is definitely earlier than `y`, 0 if definitely later,
/// ½ if tied or undecidable (a censored value is only known to exceed its censoring time).
pub fn gehan_score(x: &TimeToEvent, y: &TimeToEvent) -> f64 {
    let x_before = x.observed && (x.time < y.time || (x.time == y.time && !y.observed));
    let y_before = y.observed && (y.time < x.time || (y.time == x.time && !x.observed));
    if x_before {
        1.0
    } else if y_before {
        0.0
    } else {
        0.5
    }
}

/// P(X < Y) over all pairs, ties and undecidable pairs counted ½ (Mann–Whitney's U/(n·m) with
/// Gehan scoring; without censoring it is scipy's `mannwhitneyu(y, x).statistic / (n·m)`).
///
/// O((n + m) log(n + m)) when every censored value sits at or after every event (censoring at the
/// budget, the sweep's case); O(n·m) otherwise.
pub fn probability_of_improvement(x: &[TimeToEvent], y: &[TimeToEvent]) -> f64 {
    if x.is_empty() || y.is_empty() {
        return f64::NAN;
    }
    let last_event = x
        .iter()
        .chain(y)
        .filter(|o| o.observed)
        .map(|o| o.time)
        .fold(f64::NEG_INFINITY, f64::max);
    let first_censored = x
        .iter()
        .chain(y)
        .filter(|o| !o.observed)
        .map(|o| o.time)
        .fold(f64::INFINITY, f64::min);
    let total = (x.len() * y.len()) as f64;
    if first_censored < last_event {
        let sum: f64 = x
            .iter()
            .map(|a| y.iter().map(|b| gehan_score(a, b)).sum::<f64>())
            .sum();
        return sum / total;
    }
    // Censored values are all ≥ every event: rank them together above every event.
    let key = |o: &TimeToEvent| if o.observed { o.time } else { f64::INFINITY };
    let mut ys: Vec<f64> = y.iter().map(key).collect();
    ys.sort_by(f64::total_cmp);
    let mut sum = 0.0;
    for a in x {
        let v = key(a);
        let below_or_equal = ys.partition_point(|&b| b <= v);
        let below = ys.partition_point(|&b| b < v);
        let above = ys.len() - below_or_equal;
        sum += above as f64 + 0.5 * (below_or_equal - below) as f64;
    }
    sum / total
}

/// The result of a t-test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TTest {
    /// The t statistic.
    pub statistic: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// Two-sided p-value.
    pub p_value: f64,
}

/// Welch's unequal-variance t-test of mean(a) − mean(b) (scipy's `ttest_ind(equal_var=False)`).
pub fn welch_t_test(a: &[f64], b: &[f64]) -> TTest {
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (va, vb) = (variance(a) / na, variance(b) / nb);
    let se2 = va + vb;
    let statistic = (mean(a) - mean(b)) / se2.sqrt();
    let df = se2 * se2 / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    let p_value = if statistic.is_finite() && df.is_finite() && df > 0.0 {
        let t = StudentsT::new(0.0, 1.0, df).expect("positive degrees of freedom");
        2.0 * t.sf(statistic.abs())
    } else if se2 == 0.0 && mean(a) == mean(b) {
        1.0
    } else {
        f64::NAN
    };
    TTest {
        statistic,
        df,
        p_value,
    }
}

/// Holm's step-down adjustment of a family of p-values (same order as given; NaN stays NaN and
/// is not counted in the family).
pub fn holm(p_values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..p_values.len())
        .filter(|&i| !p_values[i].is_nan())
        .collect();
    order.sort_by(|&i, &j| p_values[i].total_cmp(&p_values[j]).then(i.cmp(&j)));
    let m = order.len();
    let mut adjusted = vec![f64::NAN; p_values.len()];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p_values[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// How much pairing runs of the same replicate would have bought: the correlation of the two
/// cells' restricted values min(T, horizon) by replicate, and Var(s − b) / (Var(s) + Var(b)),
/// the paired variance of a difference relative to the unpaired one. Measured, not assumed: the
/// report analyses the cells as independent samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pairing {
    /// Replicates present in both cells.
    pub pairs: u64,
    /// Pearson's correlation (NaN when a cell has no variation).
    pub correlation: f64,
    /// Paired over unpaired variance of the difference.
    pub variance_ratio: f64,
}

impl Pairing {
    /// The pairing of `s` and `b` by index (NaN with fewer than 2 pairs).
    pub fn measure(s: &[f64], b: &[f64]) -> Pairing {
        let n = s.len().min(b.len());
        let (s, b) = (&s[..n], &b[..n]);
        let nf = n as f64;
        let (ms, mb) = (s.iter().sum::<f64>() / nf, b.iter().sum::<f64>() / nf);
        let (mut vs, mut vb, mut c) = (0.0, 0.0, 0.0);
        for (x, y) in s.iter().zip(b) {
            vs += (x - ms) * (x - ms);
            vb += (y - mb) * (y - mb);
            c += (x - ms) * (y - mb);
        }
        let (correlation, variance_ratio) = if n < 2 {
            (f64::NAN, f64::NAN)
        } else {
            (c / (vs * vb).sqrt(), (vs + vb - 2.0 * c) / (vs + vb))
        };
        Pairing {
            pairs: n as u64,
            correlation,
            variance_ratio,
        }
    }
}

/// Below this many expected discordant runs in the smaller arm, min(n)·min(p, 1 − p), an
/// interval for P(sooner) is flagged as at the boundary.
pub const BOUNDARY_RUNS: f64 = 3.0;

/// Whether P(sooner) = `p` from `n_s` and `n_b` runs is too near 0 or 1 for any interval to
/// hold its coverage: fewer than [`BOUNDARY_RUNS`] discordant runs expected in the smaller arm,
/// where the coverage harness measures the bootstrap intervals below 93%.
pub fn at_boundary(p: f64, n_s: u64, n_b: u64) -> bool {
    n_s.min(n_b) as f64 * p.min(1.0 - p) < BOUNDARY_RUNS
}
