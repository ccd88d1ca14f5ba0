//! The seeded bootstrap: percentile and BCa intervals.
//!
//! Unlike criterion we never seed from the clock: every interval's generator derives from the
//! recorded bootstrap seed and a stable key of what is estimated, so intervals do not depend on
//! the order (or the thread) in which they are computed.

use rand::SeedableRng;
use statrs::distribution::{ContinuousCDF, Normal};

use super::descriptive::{quantile, t_quantile};
use super::resample::Jackknife;
use crate::seed::{SrlRng, mix, stable_key};

/// How bootstrap intervals are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootstrapConfig {
    /// Resamples B.
    pub resamples: u32,
    /// Confidence level.
    pub confidence: f64,
    /// The recorded seed.
    pub seed: u64,
}

impl BootstrapConfig {
    /// The generator for the estimate named `what` (e.g. `cell=3;metric=e_conv;rmst`).
    pub fn rng(&self, what: &str) -> SrlRng {
        SrlRng::seed_from_u64(mix(self.seed, stable_key(what)))
    }
}

/// Percentile interval: the (1−c)/2 and (1+c)/2 type-7 quantiles of the replicates
/// (numpy's `percentile`, method "linear"). `replicates` is sorted in place.
pub fn percentile_interval(replicates: &mut [f64], confidence: f64) -> (f64, f64) {
    replicates.sort_by(f64::total_cmp);
    let tail = (1.0 - confidence) / 2.0;
    (
        quantile_of_sorted(replicates, tail),
        quantile_of_sorted(replicates, 1.0 - tail),
    )
}

/// The level at which to read a bootstrap distribution for a nominal `confidence` with `n`
/// observations: Hesterberg's (2015) expansion for small samples, whose normal quantile is
/// √(n/(n−1))·t_{n−1} at the nominal quantile. The bootstrap distribution is too narrow by
/// about √((n−1)/n) and has normal rather than t tails; at n = 30 the expansion reads a 95%
/// interval at 96.2%, at n = 100 at 95.4%, and it vanishes as n grows. (The coverage harness
/// measured BCa at 91.7–93% for a nominal 95% at n = 30 without it.)
pub fn expanded_confidence(confidence: f64, n: u64) -> f64 {
    if n < 2 {
        return confidence;
    }
    let nf = n as f64;
    let t = t_quantile(0.5 + confidence / 2.0, nf - 1.0);
    2.0 * Normal::standard().cdf((nf / (nf - 1.0)).sqrt() * t) - 1.0
}

/// The BCa acceleration from the jackknife of each sample, as scipy's `bootstrap` computes it
/// for one or several independent samples: with Uⱼᵢ = (nⱼ − 1)(θ̄ⱼ − θ₍ⱼᵢ₎) over the
/// leave-one-out estimates of sample j, a = Σⱼ(ΣᵢUⱼᵢ³/nⱼ³) / (6·(Σⱼ ΣᵢUⱼᵢ²/nⱼ²)^{3/2}). For one
/// sample this is Efron's Σd³ / (6(Σd²)^{3/2}). NaN when a leave-one-out estimate is not finite.
pub fn acceleration(samples: &[&Jackknife]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for jack in samples {
        let n = jack.counts.iter().sum::<u64>() as f64;
        let mean = jack
            .values
            .iter()
            .zip(&jack.counts)
            .map(|(v, &c)| v * c as f64)
            .sum::<f64>()
            / n;
        let (mut cubes, mut squares) = (0.0, 0.0);
        for (v, &c) in jack.values.iter().zip(&jack.counts) {
            let u = (n - 1.0) * (mean - v);
            cubes += c as f64 * u * u * u;
            squares += c as f64 * u * u;
        }
        num += cubes / (n * n * n);
        den += squares / (n * n);
    }
    if !(num.is_finite() && den.is_finite()) {
        f64::NAN
    } else if den > 0.0 {
        num / (6.0 * den.powf(1.5))
    } else {
        0.0
    }
}

/// Bias-corrected and accelerated interval (Efron 1987) from the bootstrap replicates and the
/// acceleration `a` ([`acceleration`]), as scipy's `bootstrap(method="BCa")` computes it:
/// z₀ = Φ⁻¹((#{θ* < θ̂} + #{θ* ≤ θ̂}) / 2B) (ties count half),
/// α₁,₂ = Φ(z₀ + (z₀ + z_{α})/(1 − a·(z₀ + z_{α}))), then the α₁ and α₂ percentiles of θ*.
/// Returns NaNs when the bias correction is infinite (θ̂ outside the replicates' range) or `a`
/// is not finite. Replicates may be infinite (an estimate that does not exist in a resample).
pub fn bca_interval(theta_hat: f64, replicates: &mut [f64], a: f64, confidence: f64) -> (f64, f64) {
    replicates.sort_by(f64::total_cmp);
    let b = replicates.len() as f64;
    let below = replicates.partition_point(|&x| x < theta_hat) as f64;
    let at_or_below = replicates.partition_point(|&x| x <= theta_hat) as f64;
    let normal = Normal::standard();
    let z0 = normal.inverse_cdf((below + at_or_below) / (2.0 * b));
    if !z0.is_finite() || !a.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    let tail = (1.0 - confidence) / 2.0;
    let adjust = |alpha: f64| {
        let z = normal.inverse_cdf(alpha);
        normal.cdf(z0 + (z0 + z) / (1.0 - a * (z0 + z)))
    };
    (
        quantile_of_sorted(replicates, adjust(tail)),
        quantile_of_sorted(replicates, adjust(1.0 - tail)),
    )
}

/// The type-7 quantile of sorted values that may hold infinities: where an infinite value is
/// one of the two interpolated, the quantile is that infinity.
fn quantile_of_sorted(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    if sorted[hi].is_infinite() && h > lo as f64 {
        sorted[hi]
    } else if sorted[lo].is_infinite() {
        sorted[lo]
    } else {
        quantile(sorted, p.clamp(0.0, 1.0))
    }
}
