//! Replicates needed for power, for the test a report actually uses (the log-rank), by
//! simulation from the observed samples: draw each arm with replacement at a candidate size,
//! count how often the test rejects, and search for the smallest size reaching the target.
//!
//! A normal approximation is not used: it ignores the log-rank's discreteness (with 2 + 2 runs
//! its smallest p is 1/12, so it can never reject at 5%), and it is for another test.

use rand::SeedableRng;
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};

use super::resample::{Categories, Resampler, log_rank_terms};
use crate::seed::{SrlRng, mix};

/// How the search runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerSearch {
    /// Two-sided level of the test.
    pub alpha: f64,
    /// Power to reach.
    pub power: f64,
    /// Simulated sweeps per candidate size.
    pub simulations: u32,
    /// The largest size tried per cell.
    pub max_n: u64,
}

impl Default for PowerSearch {
    /// 80% power at α = 0.05, 400 simulations per size, at most 10⁶ replicates per cell.
    fn default() -> Self {
        PowerSearch {
            alpha: 0.05,
            power: 0.8,
            simulations: 400,
            max_n: 1_000_000,
        }
    }
}

/// Replicates per cell for the target power.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeedsForPower {
    /// This many per cell reach the target (in simulation).
    Needed(u64),
    /// Not reached at the largest size tried: the observed difference is too small to detect.
    Beyond(u64),
    /// The samples give nothing to simulate from.
    NotEstimable(NoPower),
}

/// Why power cannot be estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoPower {
    /// Neither arm has an event: the log-rank cannot reject at any size.
    NoEvents,
    /// The two samples are the same: the truth they stand for is "no difference".
    NoDifference,
    /// Fewer than two runs in an arm.
    TooFewRuns,
}

/// The log-rank χ² rejection threshold for level `alpha`.
fn critical_value(alpha: f64) -> f64 {
    ChiSquared::new(1.0)
        .expect("one degree of freedom")
        .inverse_cdf(1.0 - alpha)
}

/// The simulated power of the log-rank at `n` runs per arm: the fraction of `simulations` pairs
/// of resamples of size n (drawn from `a` and `b`) with p < α. Seeded by `seed` and n alone.
pub fn log_rank_power(
    a: &Categories,
    b: &Categories,
    n: u64,
    search: &PowerSearch,
    seed: u64,
) -> f64 {
    let crit = critical_value(search.alpha);
    let (ra, rb) = (Resampler::new(a.counts()), Resampler::new(b.counts()));
    let mut rng = SrlRng::seed_from_u64(mix(seed, n));
    let (mut ca, mut cb) = (vec![0; a.len()], vec![0; b.len()]);
    let mut rejections = 0u32;
    for _ in 0..search.simulations {
        ra.draw_size(n, &mut rng, &mut ca);
        rb.draw_size(n, &mut rng, &mut cb);
        let (oe, v) = log_rank_terms(a, &ca, b, &cb);
        rejections += u32::from(v > 0.0 && oe * oe / v > crit);
    }
    f64::from(rejections) / f64::from(search.simulations)
}

/// The smallest replicates per cell whose simulated log-rank power reaches the target, within
/// 2% (or 1 replicate). The search starts from Schoenfeld's approximation — events
/// D = 4(z₁₋α/₂ + z_power)²/ln²HR with ln HR ≈ (O − E)/V, sizes D/(p_a + p_b) — brackets the
/// answer by factors of 1.5, then bisects. A size qualifies only if the test rejected in the
/// target fraction of its simulated sweeps, so the answer is never below the smallest size at
/// which the log-rank can reject at all (3 per arm at 5%: with 2 + 2 runs its smallest p is
/// 1/12).
pub fn log_rank_seeds(
    a: &Categories,
    b: &Categories,
    search: &PowerSearch,
    seed: u64,
) -> SeedsForPower {
    let (na, nb) = (a.n(), b.n());
    if na < 2 || nb < 2 {
        return SeedsForPower::NotEstimable(NoPower::TooFewRuns);
    }
    let (ea, eb) = (a.events(a.counts()), b.events(b.counts()));
    if ea + eb == 0 {
        return SeedsForPower::NotEstimable(NoPower::NoEvents);
    }
    let same = a.times() == b.times()
        && a.observed() == b.observed()
        && a.counts()
            .iter()
            .zip(b.counts())
            .all(|(&x, &y)| u128::from(x) * u128::from(nb) == u128::from(y) * u128::from(na));
    if same {
        return SeedsForPower::NotEstimable(NoPower::NoDifference);
    }
    let power = |n: u64| log_rank_power(a, b, n, search, seed);
    let lowest = 2;
    let (oe, v) = log_rank_terms(a, a.counts(), b, b.counts());
    let normal = Normal::standard();
    let z = normal.inverse_cdf(1.0 - search.alpha / 2.0) + normal.inverse_cdf(search.power);
    let log_hr = oe / v;
    let event_fraction = ea as f64 / na as f64 + eb as f64 / nb as f64;
    let guess = 4.0 * z * z / (log_hr * log_hr) / event_fraction;
    let guess = if guess.is_finite() {
        (guess.ceil() as u64).clamp(lowest, search.max_n)
    } else {
        search.max_n
    };
    // Bracket: `fail` below the target (or below `lowest`), `pass` at or above it.
    let (mut fail, mut pass);
    if power(guess) >= search.power {
        pass = guess;
        fail = lowest - 1;
        let mut n = guess;
        while n > lowest {
            let down = ((n as f64 / 1.5).floor() as u64).max(lowest);
            if power(down) >= search.power {
                pass = down;
                n = down;
            } else {
                fail = down;
                break;
            }
        }
    } else {
        fail = guess;
        let mut n = guess;
        loop {
            if n >= search.max_n {
                return SeedsForPower::Beyond(search.max_n);
            }
            let up = ((n as f64 * 1.5).ceil() as u64).min(search.max_n);
            if power(up) >= search.power {
                pass = up;
                break;
            }
            fail = up;
            n = up;
        }
    }
    while pass - fail > 1 && (pass - fail) as f64 > 0.02 * pass as f64 {
        let mid = fail + (pass - fail) / 2;
        if power(mid) >= search.power {
            pass = mid;
        } else {
            fail = mid;
        }
    }
    SeedsForPower::Needed(pass)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::TimeToEvent;
    use crate::stats::survival::log_rank;

    fn largest_statistic(n: usize) -> f64 {
        // Every pair of samples of n runs with times in 1..=3, each an event or censored.
        let options: Vec<TimeToEvent> = (1..=3)
            .flat_map(|t| {
                [
                    TimeToEvent::event(f64::from(t)),
                    TimeToEvent::censored(f64::from(t)),
                ]
            })
            .collect();
        let k = options.len();
        let mut best = 0.0f64;
        for code in 0..k.pow(2 * n as u32) {
            let mut c = code;
            let mut pick = || {
                let o = options[c % k];
                c /= k;
                o
            };
            let a: Vec<TimeToEvent> = (0..n).map(|_| pick()).collect();
            let b: Vec<TimeToEvent> = (0..n).map(|_| pick()).collect();
            best = best.max(log_rank(&a, &b).statistic);
        }
        best
    }

    #[test]
    fn two_runs_per_arm_can_never_reject_at_five_percent_and_three_can() {
        let crit = critical_value(0.05);
        // 2 + 2: the largest χ² is 3 (p = 1/12), from one arm's events at one time first.
        let best = largest_statistic(2);
        assert!((best - 3.0).abs() < 1e-12 && best < crit, "{best}");
        assert!(largest_statistic(3) > crit);
    }

    #[test]
    fn identical_or_eventless_samples_are_not_estimable() {
        let a: Vec<TimeToEvent> = [3.0, 4.0, 5.0]
            .into_iter()
            .map(TimeToEvent::event)
            .collect();
        let double: Vec<TimeToEvent> = a.iter().chain(&a).copied().collect();
        let s = PowerSearch::default();
        assert_eq!(
            log_rank_seeds(&Categories::new(&a), &Categories::new(&double), &s, 1),
            SeedsForPower::NotEstimable(NoPower::NoDifference)
        );
        let none: Vec<TimeToEvent> = (0..4).map(|_| TimeToEvent::censored(9.0)).collect();
        assert_eq!(
            log_rank_seeds(&Categories::new(&none), &Categories::new(&none), &s, 1),
            SeedsForPower::NotEstimable(NoPower::NoEvents)
        );
    }

    #[test]
    fn a_clear_difference_needs_few_seeds_and_never_fewer_than_can_reject() {
        // Two arms that never overlap: power is 1 at the smallest size that can reject.
        let a: Vec<TimeToEvent> = (1..=10).map(|t| TimeToEvent::event(f64::from(t))).collect();
        let b: Vec<TimeToEvent> = (21..=30)
            .map(|t| TimeToEvent::event(f64::from(t)))
            .collect();
        let got = log_rank_seeds(
            &Categories::new(&a),
            &Categories::new(&b),
            &PowerSearch::default(),
            7,
        );
        let SeedsForPower::Needed(n) = got else {
            panic!("{got:?}")
        };
        assert!((3..=6).contains(&n), "{n}");
        assert_eq!(
            log_rank_power(
                &Categories::new(&a),
                &Categories::new(&b),
                2,
                &PowerSearch::default(),
                7
            ),
            0.0
        );
    }
}
