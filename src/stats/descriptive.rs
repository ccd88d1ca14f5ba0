//! Means, quantiles and the t-interval.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// A two-sided confidence interval (criterion's naming).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConfidenceInterval {
    /// Nominal coverage, e.g. 0.95.
    pub confidence_level: f64,
    /// Lower bound.
    pub lower_bound: f64,
    /// Upper bound.
    pub upper_bound: f64,
}

/// A point estimate with its standard error and interval (criterion's naming).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The estimate.
    pub point_estimate: f64,
    /// Its standard error (NaN where the method gives none).
    pub standard_error: f64,
    /// Its interval.
    pub confidence_interval: ConfidenceInterval,
}

/// Arithmetic mean, summed in the order given (NaN for no data).
pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

/// Sample variance with n − 1 in the denominator (NaN for fewer than two values).
pub fn variance(values: &[f64]) -> f64 {
    if values.len() < 2 {
        return f64::NAN;
    }
    let m = mean(values);
    values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (values.len() - 1) as f64
}

/// The p-quantile of **sorted** data by linear interpolation between order statistics
/// (Hyndman & Fan type 7, numpy's default): h = (n − 1)·p, x[⌊h⌋] + (h − ⌊h⌋)·(x[⌊h⌋+1] − x[⌊h⌋]).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The p-quantile of Student's t with `df` degrees of freedom (`df` > 0, 0 < p < 1).
///
/// statrs' `inverse_cdf` agrees with scipy to about 5·10⁻¹³ up to 1000 degrees of freedom,
/// but beyond that its root search drifts (10⁻⁸ off at 10⁴, 3·10⁻⁶ at 10⁵, 3·10⁻⁴ at 10⁶,
/// 0.07 at 10⁷) and at 10⁸ it does not return. A cell of 10⁵ runs is an ordinary sweep, so
/// above [`T_EXPANSION_DF`] the quantile is the Cornish–Fisher expansion of t about the
/// normal quantile z (Abramowitz & Stegun 26.7.5) to the fourth power of 1/df, within
/// 3·10⁻¹⁴ of scipy from 1000 degrees of freedom on (`tests/stats_reference.rs`).
pub fn t_quantile(p: f64, df: f64) -> f64 {
    if df <= T_EXPANSION_DF {
        return StudentsT::new(0.0, 1.0, df)
            .expect("positive degrees of freedom")
            .inverse_cdf(p);
    }
    let z = Normal::standard().inverse_cdf(p);
    let z2 = z * z;
    let g1 = z * (z2 + 1.0) / 4.0;
    let g2 = z * ((5.0 * z2 + 16.0) * z2 + 3.0) / 96.0;
    let g3 = z * (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) / 384.0;
    let g4 = z * ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) / 92160.0;
    let v = 1.0 / df;
    z + v * (g1 + v * (g2 + v * (g3 + v * g4)))
}

/// Degrees of freedom above which [`t_quantile`] uses its expansion rather than statrs.
pub const T_EXPANSION_DF: f64 = 1000.0;

/// Mean with the Student-t interval x̄ ± t_{n−1, (1+c)/2}·s/√n ([`t_quantile`]).
/// With fewer than two values the interval is NaN.
pub fn t_interval(values: &[f64], confidence: f64) -> Estimate {
    let n = values.len();
    let m = mean(values);
    let se = (variance(values) / n as f64).sqrt();
    let (lo, hi) = if n >= 2 && se.is_finite() {
        if se == 0.0 {
            (m, m)
        } else {
            let t = t_quantile(0.5 + confidence / 2.0, (n - 1) as f64);
            (m - t * se, m + t * se)
        }
    } else {
        (f64::NAN, f64::NAN)
    };
    Estimate {
        point_estimate: m,
        standard_error: se,
        confidence_interval: ConfidenceInterval {
            confidence_level: confidence,
            lower_bound: lo,
            upper_bound: hi,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_numpy_linear() {
        // numpy.quantile([1, 2, 4, 8, 16], [0.25, 0.5, 0.9]) = [2.0, 4.0, 12.8]
        let x = [1.0, 2.0, 4.0, 8.0, 16.0];
        assert_eq!(quantile(&x, 0.25), 2.0);
        assert_eq!(quantile(&x, 0.5), 4.0);
        assert!((quantile(&x, 0.9) - 12.8).abs() < 1e-12);
    }

    #[test]
    fn t_interval_matches_scipy() {
        // scipy.stats.t.interval(0.95, 4, loc=mean, scale=sem) for [1, 2, 4, 8, 16]:
        // mean 6.2, sem sqrt(37.2 / 5) = 2.7276363393971716.
        // t_{4, 0.975} = 2.7764451051977987.
        let e = t_interval(&[1.0, 2.0, 4.0, 8.0, 16.0], 0.95);
        assert!((e.point_estimate - 6.2).abs() < 1e-12);
        assert!((e.standard_error - 2.727_636_339_397_171_6).abs() < 1e-12);
        let half = 2.776_445_105_197_799 * 2.727_636_339_397_171_6;
        assert!((e.confidence_interval.lower_bound - (6.2 - half)).abs() < 1e-9);
        assert!((e.confidence_interval.upper_bound - (6.2 + half)).abs() < 1e-9);
    }
}
