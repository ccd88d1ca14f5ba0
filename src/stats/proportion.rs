//! Success fractions.

use statrs::distribution::{Beta, ContinuousCDF, Normal};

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

/// Agresti & Coull's (1998) interval: the Wald interval around Wilson's centre, with n and k
/// augmented by z² and z²/2 — ñ = n + z², p̃ = (k + z²/2)/ñ, p̃ ± z·√(p̃(1 − p̃)/ñ), clipped to
/// [0, 1]. Reference: statsmodels' `proportion_confint(method="agresti_coull")`.
///
/// Why this and not Wilson's for a report's fractions: summed exactly over the binomial, Wilson's
/// coverage dips to 91.7% (n = 30) and below 93% for 3% of p in [0.02, 0.98], and to 84% at
/// p = 0.994; Agresti–Coull's never drops below 93.4% (n = 30) or 93.8% (n = 100) at any p, at
/// the price of being conservative (over 97.5%) for p below 2% or above 98% (tests/coverage.rs).
pub fn agresti_coull(successes: u64, n: u64, confidence: f64) -> ConfidenceInterval {
    if n == 0 {
        return ConfidenceInterval {
            confidence_level: confidence,
            lower_bound: f64::NAN,
            upper_bound: f64::NAN,
        };
    }
    let z = z_for(confidence);
    let z2 = z * z;
    let n_tilde = n as f64 + z2;
    let p_tilde = (successes as f64 + z2 / 2.0) / n_tilde;
    let half = z * (p_tilde * (1.0 - p_tilde) / n_tilde).sqrt();
    ConfidenceInterval {
        confidence_level: confidence,
        lower_bound: if successes == 0 {
            0.0
        } else {
            (p_tilde - half).max(0.0)
        },
        upper_bound: if successes == n {
            1.0
        } else {
            (p_tilde + half).min(1.0)
        },
    }
}
