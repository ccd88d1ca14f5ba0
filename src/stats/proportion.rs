//! Success fractions.

use statrs::distribution::{ContinuousCDF, Normal};

use super::ConfidenceInterval;

/// The two-sided standard-normal quantile z with P(|Z| ≤ z) = `confidence`.
pub fn z_for(confidence: f64) -> f64 {
    Normal::standard().inverse_cdf(0.5 + confidence / 2.0)
}

/// Wilson's (1927) score interval for a binomial proportion k/n:
/// (p̂ + z²/2n ± z·√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n).
///
/// Unlike the Wald interval it stays inside [0, 1] and keeps its coverage near 0 and 1, where
/// "fraction of runs converged" often lives. Reference: scipy's
/// `binomtest(k, n).proportion_ci(method="wilson")`.
pub fn wilson(successes: u64, n: u64, confidence: f64) -> ConfidenceInterval {
    if n == 0 {
        return ConfidenceInterval {
            confidence_level: confidence,
            lower_bound: f64::NAN,
            upper_bound: f64::NAN,
        };
    }
    let z = z_for(confidence);
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = z * z;
    let denominator = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denominator;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denominator;
    ConfidenceInterval {
        confidence_level: confidence,
        lower_bound: (centre - half).max(0.0),
        upper_bound: (centre + half).min(1.0),
    }
}
