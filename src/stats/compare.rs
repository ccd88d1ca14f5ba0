//! Comparing two samples: probability of improvement (Mann–Whitney with Gehan's scoring of
//! censored pairs), Welch's t-test, Holm's adjustment and a Welch power approximation.

use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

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

/// Replicates per group for a two-sided test at level `alpha` to detect a difference in means
/// `delta` with power `power`, by the normal (Welch) approximation
/// n = (z_{1−α/2} + z_{power})² · (s_a² + s_b²) / δ². `None` when δ = 0.
pub fn seeds_for_power(delta: f64, var_a: f64, var_b: f64, alpha: f64, power: f64) -> Option<u64> {
    if delta == 0.0 || !delta.is_finite() || !(var_a + var_b).is_finite() {
        return None;
    }
    let normal = Normal::standard();
    let z = normal.inverse_cdf(1.0 - alpha / 2.0) + normal.inverse_cdf(power);
    Some(((z * z * (var_a + var_b) / (delta * delta)).ceil() as u64).max(2))
}
