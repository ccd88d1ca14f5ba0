//! Success fractions.

use statrs::distribution::{Beta, ChiSquared, ContinuousCDF, Normal};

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
        // At k = 0 and k = n the end is 0 or 1 exactly (in floating point centre ± half can
        // miss it by an ulp, and an interval [0.88, 0.9999999999999999] does not hold p = 1).
        lower_bound: if successes == 0 {
            0.0
        } else {
            (centre - half).max(0.0)
        },
        upper_bound: if successes == n {
            1.0
        } else {
            (centre + half).min(1.0)
        },
    }
}

/// The Clopper–Pearson ("exact") interval for k/n: the α/2 quantile of Beta(k, n − k + 1) and
/// the 1 − α/2 quantile of Beta(k + 1, n − k), with 0 and 1 at the ends (α = 1 − confidence).
/// It never undercovers, which is why the report uses it to bound what few or no events allow.
/// Reference: scipy's `binomtest(k, n).proportion_ci(method="exact")`.
pub fn clopper_pearson(successes: u64, n: u64, confidence: f64) -> ConfidenceInterval {
    let tail = (1.0 - confidence) / 2.0;
    let (k, n_f) = (successes as f64, n as f64);
    let beta = |a: f64, b: f64, p: f64| {
        Beta::new(a, b)
            .expect("positive shape parameters")
            .inverse_cdf(p)
    };
    let (lower_bound, upper_bound) = if n == 0 {
        (f64::NAN, f64::NAN)
    } else {
        (
            if successes == 0 {
                0.0
            } else {
                beta(k, n_f - k + 1.0, tail)
            },
            if successes == n {
                1.0
            } else if successes == 0 {
                // Closed form of the Beta(1, n) quantile, exact where it matters most.
                1.0 - tail.powf(1.0 / n_f)
            } else {
                beta(k + 1.0, n_f - k, 1.0 - tail)
            },
        )
    };
    ConfidenceInterval {
        confidence_level: confidence,
        lower_bound,
        upper_bound,
    }
}

/// Brown, Cai & DasGupta's (2001, §4.1.1) modified Wilson interval: Wilson's, except that with
/// x ≤ x* successes the lower end is the one-sided Poisson bound λₓ/n, λₓ = ½·χ²₂ₓ quantile at
/// α, and with n − x ≤ x* failures the upper end is 1 − λₙ₋ₓ/n (x* = 2 for n ≤ 50, else 3).
///
/// Wilson's interval dips far below its level for p near 0 or 1: with n = 30 it covers 84% at
/// p = 0.994 (one failure in 30 gives an upper end of 0.994); with the Poisson ends its minimum
/// over p is 91.6% at n = 30 and 92.7% at n = 100 (exact binomial sums, tests/coverage.rs).
pub fn modified_wilson(successes: u64, n: u64, confidence: f64) -> ConfidenceInterval {
    let mut ci = wilson(successes, n, confidence);
    if n == 0 {
        return ci;
    }
    let limit = if n <= 50 { 2 } else { 3 };
    let alpha = 1.0 - confidence;
    let poisson = |x: u64| {
        ChiSquared::new(2.0 * x as f64)
            .expect("positive degrees of freedom")
            .inverse_cdf(alpha)
            / 2.0
    };
    let n_f = n as f64;
    if (1..=limit).contains(&successes) {
        ci.lower_bound = poisson(successes) / n_f;
    }
    let failures = n - successes;
    if (1..=limit).contains(&failures) {
        ci.upper_bound = 1.0 - poisson(failures) / n_f;
    }
    ci
}
