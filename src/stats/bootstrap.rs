//! The seeded bootstrap: percentile and BCa intervals, and fast resampling of censored samples.
//!
//! Unlike criterion we never seed from the clock: every interval's generator derives from the
//! recorded bootstrap seed and a stable key of what is estimated, so intervals do not depend on
//! the order (or the thread) in which they are computed.

use rand::RngExt;
use rand::SeedableRng;
use statrs::distribution::{ContinuousCDF, Normal};

use super::descriptive::quantile;
use super::survival::{KaplanMeier, TimeToEvent};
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
    (quantile(replicates, tail), quantile(replicates, 1.0 - tail))
}

/// Bias-corrected and accelerated interval (Efron 1987) from the bootstrap replicates and the
/// jackknife (leave-one-out) values, as scipy's `bootstrap(method="BCa")` computes it:
/// z₀ = Φ⁻¹((#{θ* < θ̂} + #{θ* ≤ θ̂}) / 2B) (ties count half), a = Σ(θ̄₍.₎ − θ₍ᵢ₎)³ / (6·(Σ(θ̄₍.₎ − θ₍ᵢ₎)²)^{3/2}),
/// α₁,₂ = Φ(z₀ + (z₀ + z_{α})/(1 − a·(z₀ + z_{α}))), then the α₁ and α₂ percentiles of θ*.
/// Returns NaNs when the bias correction is infinite (θ̂ outside the replicates' range).
pub fn bca_interval(
    theta_hat: f64,
    replicates: &mut [f64],
    jackknife: &[f64],
    confidence: f64,
) -> (f64, f64) {
    replicates.sort_by(f64::total_cmp);
    let b = replicates.len() as f64;
    let below = replicates.partition_point(|&x| x < theta_hat) as f64;
    let at_or_below = replicates.partition_point(|&x| x <= theta_hat) as f64;
    let normal = Normal::standard();
    let z0 = normal.inverse_cdf((below + at_or_below) / (2.0 * b));
    if !z0.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    let n = jackknife.len() as f64;
    let jack_mean = jackknife.iter().sum::<f64>() / n;
    let (mut num, mut den) = (0.0, 0.0);
    for &j in jackknife {
        let d = jack_mean - j;
        num += d * d * d;
        den += d * d;
    }
    let a = if den > 0.0 {
        num / (6.0 * den.powf(1.5))
    } else {
        0.0
    };
    let tail = (1.0 - confidence) / 2.0;
    let adjust = |alpha: f64| {
        let z = normal.inverse_cdf(alpha);
        normal.cdf(z0 + (z0 + z) / (1.0 - a * (z0 + z)))
    };
    (
        quantile(replicates, adjust(tail)),
        quantile(replicates, adjust(1.0 - tail)),
    )
}

/// A censored sample coded for fast resampling: each observation is an index into the sample's
/// distinct times plus its event flag, so a resample's Kaplan–Meier needs only counts.
#[derive(Debug, Clone)]
pub struct CodedSample {
    times: Vec<f64>,
    codes: Vec<u32>,
}

/// Reusable counts of one resample.
#[derive(Debug, Clone, Default)]
pub struct Counts {
    events: Vec<u64>,
    totals: Vec<u64>,
    buffer: Vec<(f64, u64, u64)>,
}

impl CodedSample {
    /// Codes `data`.
    pub fn new(data: &[TimeToEvent]) -> Self {
        let mut times: Vec<f64> = data.iter().map(|o| o.time).collect();
        times.sort_by(f64::total_cmp);
        times.dedup();
        let codes = data
            .iter()
            .map(|o| {
                let i = times.partition_point(|&t| t < o.time) as u32;
                (i << 1) | u32::from(o.observed)
            })
            .collect();
        CodedSample { times, codes }
    }

    /// Number of observations.
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// Whether the sample is empty.
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }

    /// Empty counts for this sample.
    pub fn counts(&self) -> Counts {
        Counts {
            events: vec![0; self.times.len()],
            totals: vec![0; self.times.len()],
            buffer: Vec::with_capacity(self.times.len()),
        }
    }

    /// Clears `counts`.
    pub fn clear(&self, counts: &mut Counts) {
        counts.events.iter_mut().for_each(|c| *c = 0);
        counts.totals.iter_mut().for_each(|c| *c = 0);
    }

    /// Adds observation `i` to `counts` (`weight` copies; may be negative for the jackknife).
    #[inline]
    pub fn add(&self, counts: &mut Counts, i: usize, weight: i64) {
        let code = self.codes[i];
        let slot = (code >> 1) as usize;
        counts.totals[slot] = counts.totals[slot].wrapping_add_signed(weight);
        if code & 1 == 1 {
            counts.events[slot] = counts.events[slot].wrapping_add_signed(weight);
        }
    }

    /// The Kaplan–Meier estimate of the counted observations.
    pub fn kaplan_meier(&self, counts: &mut Counts) -> KaplanMeier {
        counts.buffer.clear();
        let mut n = 0;
        for (k, &t) in self.times.iter().enumerate() {
            if counts.totals[k] > 0 {
                counts.buffer.push((t, counts.events[k], counts.totals[k]));
                n += counts.totals[k];
            }
        }
        KaplanMeier::from_counts(&counts.buffer, n)
    }

    /// Counts of the whole sample.
    pub fn full_counts(&self) -> Counts {
        let mut c = self.counts();
        for i in 0..self.len() {
            self.add(&mut c, i, 1);
        }
        c
    }
}

/// Draws `n` indices in 0..n with replacement.
#[inline]
pub fn draw_indices(rng: &mut SrlRng, n: usize, out: &mut Vec<usize>) {
    out.clear();
    out.extend((0..n).map(|_| rng.random_range(0..n)));
}
