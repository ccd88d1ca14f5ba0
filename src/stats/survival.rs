//! Time-to-event statistics for censored data: Kaplan–Meier, its log-log bands, the median and
//! its interval, the restricted mean, and the log-rank test.
//!
//! A run that never converges is *censored* at the budget: it is neither dropped nor averaged as
//! if it had converged at the budget.

use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::proportion::z_for;

/// One time-to-event observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeToEvent {
    /// Event time, or the censoring time when `observed` is false.
    pub time: f64,
    /// Whether the event (convergence, recovery) was observed.
    pub observed: bool,
}

impl TimeToEvent {
    /// An observed event at `time`.
    pub fn event(time: f64) -> Self {
        TimeToEvent {
            time,
            observed: true,
        }
    }

    /// Censored at `time` (the event had not happened by then).
    pub fn censored(time: f64) -> Self {
        TimeToEvent {
            time,
            observed: false,
        }
    }
}

/// The Kaplan–Meier estimate of S(t) = P(T > t).
///
/// At each distinct time t_i with n_i at risk and d_i events, S drops by the factor
/// (1 − d_i/n_i); observations censored at t_i are at risk at t_i (the usual convention).
/// Greenwood's Σ d/(n(n−d)) gives the variance of log S.
#[derive(Debug, Clone, PartialEq)]
pub struct KaplanMeier {
    /// Distinct observation times, ascending.
    pub times: Vec<f64>,
    /// Number at risk just before each time.
    pub at_risk: Vec<u64>,
    /// Events at each time.
    pub events: Vec<u64>,
    /// S just after each time.
    pub survival: Vec<f64>,
    /// Greenwood's cumulative Σ d/(n(n−d)) up to each time.
    pub greenwood: Vec<f64>,
}

impl KaplanMeier {
    /// Fits the estimate (O(n log n)).
    pub fn fit(data: &[TimeToEvent]) -> KaplanMeier {
        let mut sorted: Vec<TimeToEvent> = data.to_vec();
        sorted.sort_by(|a, b| a.time.total_cmp(&b.time));
        let mut counts: Vec<(f64, u64, u64)> = Vec::new();
        for obs in &sorted {
            match counts.last_mut() {
                Some(last) if last.0 == obs.time => {
                    last.1 += u64::from(obs.observed);
                    last.2 += 1;
                }
                _ => counts.push((obs.time, u64::from(obs.observed), 1)),
            }
        }
        Self::from_counts(&counts, sorted.len() as u64)
    }

    /// Fits from (time, events, total observations at that time), times ascending.
    pub fn from_counts(counts: &[(f64, u64, u64)], n: u64) -> KaplanMeier {
        let mut km = KaplanMeier {
            times: Vec::with_capacity(counts.len()),
            at_risk: Vec::with_capacity(counts.len()),
            events: Vec::with_capacity(counts.len()),
            survival: Vec::with_capacity(counts.len()),
            greenwood: Vec::with_capacity(counts.len()),
        };
        let mut at_risk = n;
        let mut s = 1.0;
        let mut g = 0.0;
        for &(t, d, total) in counts {
            if at_risk == 0 {
                break;
            }
            let n_f = at_risk as f64;
            let d_f = d as f64;
            s *= 1.0 - d_f / n_f;
            if d > 0 {
                g += if d < at_risk {
                    d_f / (n_f * (n_f - d_f))
                } else {
                    f64::INFINITY
                };
            }
            km.times.push(t);
            km.at_risk.push(at_risk);
            km.events.push(d);
            km.survival.push(s);
            km.greenwood.push(g);
            at_risk -= total;
        }
        km
    }

    /// S(t), right-continuous: the product over times ≤ t.
    pub fn survival_at(&self, t: f64) -> f64 {
        let i = self.times.partition_point(|&x| x <= t);
        if i == 0 { 1.0 } else { self.survival[i - 1] }
    }

    /// Pointwise log-log ("exponential Greenwood") band at each time: with
    /// σ = √Greenwood / |log S|, lower = S^exp(+zσ), upper = S^exp(−zσ) (Kalbfleisch & Prentice;
    /// lifelines' default). Where S is 1 the band is [1, 1]; where S is 0, [0, 0].
    pub fn log_log_bands(&self, confidence: f64) -> Vec<(f64, f64)> {
        let z = z_for(confidence);
        self.survival
            .iter()
            .zip(&self.greenwood)
            .map(|(&s, &g)| {
                if s >= 1.0 {
                    (1.0, 1.0)
                } else if s <= 0.0 || !g.is_finite() {
                    (0.0, 0.0)
                } else {
                    let sigma = g.sqrt() / s.ln().abs();
                    (s.powf((z * sigma).exp()), s.powf((-z * sigma).exp()))
                }
            })
            .collect()
    }

    /// First time at which `curve` (aligned with `times`) is ≤ q; `None` if it never is.
    fn first_at_or_below(&self, curve: impl Iterator<Item = f64>, q: f64) -> Option<f64> {
        curve
            .zip(&self.times)
            .find(|(s, _)| *s <= q)
            .map(|(_, &t)| t)
    }

    /// The median: the first time at which S ≤ ½; `None` when fewer than half had the event.
    ///
    /// S is compared with ½ exactly: the float running product can land a hair above ½ where S
    /// is exactly ½ (0.5000000000000001) and report the next event time. Where the float is
    /// within its rounding bound of ½ (8·k ulps after k factors), the rational ∏(nᵢ − dᵢ)/nᵢ
    /// decides, in lowest terms; should it outgrow 128 bits (thousands of factors with censoring
    /// between events), the float within that bound does.
    pub fn median(&self) -> Option<f64> {
        let mut k = 0;
        for i in 0..self.times.len() {
            if self.events[i] == 0 {
                continue;
            }
            k += 1;
            let factors = || {
                (0..=i)
                    .filter(|&j| self.events[j] > 0)
                    .map(|j| (self.at_risk[j], self.events[j]))
                    .collect()
            };
            if half_verdict(self.survival[i], k, factors) {
                return Some(self.times[i]);
            }
        }
        None
    }

    /// The median's interval: the times at which the lower and upper log-log bands first reach
    /// 0.5 (Brookmeyer & Crowley's construction, as lifelines does it). An end is `None` when its
    /// band never reaches 0.5 (the interval is open to the right).
    pub fn median_interval(&self, confidence: f64) -> (Option<f64>, Option<f64>) {
        let bands = self.log_log_bands(confidence);
        (
            self.first_at_or_below(bands.iter().map(|b| b.0), 0.5),
            self.first_at_or_below(bands.iter().map(|b| b.1), 0.5),
        )
    }

    /// Restricted mean to `tau`: ∫₀^τ S(t) dt of the step function (= E[min(T, τ)]).
    pub fn restricted_mean(&self, tau: f64) -> f64 {
        let mut area = 0.0;
        let mut previous_time = 0.0;
        let mut previous_s = 1.0;
        for (&t, &s) in self.times.iter().zip(&self.survival) {
            if t >= tau {
                break;
            }
            area += previous_s * (t - previous_time);
            previous_time = t;
            previous_s = s;
        }
        area + previous_s * (tau - previous_time)
    }
}

/// Whether a Kaplan–Meier product of `k` factors whose float value is `survival` is ≤ ½,
/// when the float decides it: each factor and product is correctly rounded, so the float is
/// within a relative 8·k·2⁻⁵³ of the exact product (factors far below ½ put the product far
/// below ½ at once). `None` inside that band, where only the exact product can tell.
pub(crate) fn float_half_verdict(survival: f64, k: u32) -> Option<bool> {
    let tolerance = 8.0 * f64::from(k) * f64::EPSILON;
    if survival > 0.5 * (1.0 + tolerance) {
        Some(false)
    } else if survival < 0.5 * (1.0 - tolerance) {
        Some(true)
    } else {
        None
    }
}

/// Whether ∏(nᵢ − dᵢ)/nᵢ over `factors` (n at risk, d events) is ≤ ½, computed as a rational
/// in lowest terms; `None` if it outgrows 128 bits.
pub(crate) fn exact_half_verdict(factors: impl Iterator<Item = (u64, u64)>) -> Option<bool> {
    let (mut num, mut den) = (1u128, 1u128);
    for (n, d) in factors {
        let (n, d) = (u128::from(n), u128::from(d));
        let (a, b) = (num.checked_mul(n - d)?, den.checked_mul(n)?);
        let g = gcd(a, b).max(1);
        (num, den) = (a / g, b / g);
    }
    Some(num <= den - num)
}

/// The verdict at one event time: the float where it decides, else the exact product of
/// `factors` (all factors so far), else the float within its rounding band.
pub(crate) fn half_verdict(
    survival: f64,
    k: u32,
    factors: impl FnOnce() -> Vec<(u64, u64)>,
) -> bool {
    float_half_verdict(survival, k)
        .or_else(|| exact_half_verdict(factors().into_iter()))
        .unwrap_or(survival <= 0.5 * (1.0 + 8.0 * f64::from(k) * f64::EPSILON))
}

fn gcd(mut a: u128, mut b: u128) -> u128 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// The result of a log-rank test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRank {
    /// χ² statistic with one degree of freedom.
    pub statistic: f64,
    /// Its p-value.
    pub p_value: f64,
}

/// Mantel's two-sample log-rank test: at each distinct event time, observed minus expected
/// events of group a under H₀, with the hypergeometric variance
/// d·(n_a/n)·(n_b/n)·(n − d)/(n − 1); χ² = (O − E)²/V on one degree of freedom.
/// Reference: lifelines' `logrank_test`.
pub fn log_rank(a: &[TimeToEvent], b: &[TimeToEvent]) -> LogRank {
    let mut all: Vec<(f64, bool, bool)> = a
        .iter()
        .map(|o| (o.time, o.observed, true))
        .chain(b.iter().map(|o| (o.time, o.observed, false)))
        .collect();
    all.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut n_a, mut n_b) = (a.len() as f64, b.len() as f64);
    let (mut observed_minus_expected, mut variance) = (0.0, 0.0);
    let mut i = 0;
    while i < all.len() {
        let t = all[i].0;
        let (mut d_a, mut d_b, mut leave_a, mut leave_b) = (0.0, 0.0, 0.0, 0.0);
        while i < all.len() && all[i].0 == t {
            let (_, observed, in_a) = all[i];
            if in_a {
                leave_a += 1.0;
                d_a += f64::from(u8::from(observed));
            } else {
                leave_b += 1.0;
                d_b += f64::from(u8::from(observed));
            }
            i += 1;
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
    log_rank_from(observed_minus_expected, variance)
}

/// The test from group a's observed − expected events and their variance: χ² = (O − E)²/V on one
/// degree of freedom; χ² = 0, p = 1 where V = 0 (no events, or no one left to compare).
pub fn log_rank_from(observed_minus_expected: f64, variance: f64) -> LogRank {
    if variance <= 0.0 {
        return LogRank {
            statistic: 0.0,
            p_value: 1.0,
        };
    }
    let statistic = observed_minus_expected * observed_minus_expected / variance;
    let p_value = ChiSquared::new(1.0)
        .expect("one degree of freedom")
        .sf(statistic);
    LogRank { statistic, p_value }
}
