//! Coverage of the 95% intervals on data with a known answer: over 1 000 simulated datasets each
//! interval must cover the true value 93–97% of the time. (About 10 s in release mode.)

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use srl::report::Metric;
use srl::report::analysis::{aa_check, compare, summarise};
use srl::stats::bootstrap::BootstrapConfig;
use srl::stats::{KaplanMeier, TimeToEvent, wilson};

const DATASETS: u32 = 1_000;

fn geometric(rng: &mut Xoshiro256PlusPlus, p: f64) -> f64 {
    // Trials until the first success, from 1: ⌈ln U / ln(1 − p)⌉.
    let u: f64 = 1.0 - rng.random::<f64>();
    (u.ln() / (1.0 - p).ln()).ceil().max(1.0)
}

fn censor(t: f64, budget: f64) -> TimeToEvent {
    if t <= budget {
        TimeToEvent::event(t)
    } else {
        TimeToEvent::censored(budget)
    }
}

fn assert_coverage(hits: u32, what: &str) {
    let rate = f64::from(hits) / f64::from(DATASETS);
    eprintln!("{what}: coverage {rate}");
    assert!((0.93..=0.97).contains(&rate), "{what}: coverage {rate}");
}

#[test]
fn wilson_interval_covers_95_percent() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let (p, n) = (0.3, 200u64);
    let hits = (0..DATASETS)
        .filter(|_| {
            let k = (0..n).filter(|_| rng.random::<f64>() < p).count() as u64;
            let ci = wilson(k, n, 0.95);
            ci.lower_bound <= p && p <= ci.upper_bound
        })
        .count() as u32;
    assert_coverage(hits, "Wilson");
}

#[test]
fn kaplan_meier_median_interval_covers_95_percent() {
    // Exponential times with median 20, censored at 60 (about 12% censored), n = 150.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let median = 20.0;
    let rate = std::f64::consts::LN_2 / median;
    let hits = (0..DATASETS)
        .filter(|_| {
            let data: Vec<TimeToEvent> = (0..150)
                .map(|_| censor(-(1.0 - rng.random::<f64>()).ln() / rate, 60.0))
                .collect();
            let (lo, hi) = KaplanMeier::fit(&data).median_interval(0.95);
            lo.is_some_and(|l| l <= median) && hi.is_some_and(|h| median <= h)
        })
        .count() as u32;
    assert_coverage(hits, "KM median");
}

fn bootstrap(seed: u64) -> BootstrapConfig {
    BootstrapConfig {
        resamples: 2_000,
        confidence: 0.95,
        seed,
    }
}

#[test]
fn rmst_bca_interval_covers_95_percent_under_censoring() {
    // Geometric episodes to convergence (p = 0.05) censored at a budget of 40: about 13% censored.
    // True RMST = E[min(T, 40)] = Σ_{k<40} (1 − p)^k = (1 − (1 − p)^40) / p.
    let (p, budget) = (0.05, 40.0);
    let truth = (1.0 - (1.0f64 - p).powi(40)) / p;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut hits = 0;
    for d in 0..DATASETS {
        let data: Vec<TimeToEvent> = (0..150)
            .map(|_| censor(geometric(&mut rng, p), budget))
            .collect();
        let s = summarise(&data, budget, &bootstrap(u64::from(d)), "coverage");
        hits += u32::from(s.rmst.lo <= truth && truth <= s.rmst.hi);
    }
    assert_coverage(hits, "RMST (BCa)");
}

#[test]
fn paired_comparison_intervals_cover_95_percent() {
    // Supervised ~ geometric(0.08), baseline ~ geometric(0.05), both censored at 40.
    let (ps, pb, budget) = (0.08f64, 0.05f64, 40u32);
    let survival = |p: f64, k: u32| (1.0 - p).powi(k as i32);
    let rmst = |p: f64| (0..budget).map(|k| survival(p, k)).sum::<f64>();
    let true_delta = rmst(ps) - rmst(pb);
    // P(S < B) with ties ½ and both-censored pairs ½: Σ_k P(S = k)·(P(B > k) + ½P(B = k)) over
    // k ≤ budget, plus ½·P(S > budget)·P(B > budget).
    let pmf = |p: f64, k: u32| survival(p, k - 1) * p;
    let mut true_p = 0.5 * survival(ps, budget) * survival(pb, budget);
    for k in 1..=budget {
        true_p += pmf(ps, k) * (survival(pb, k) + 0.5 * pmf(pb, k));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let (mut hits_delta, mut hits_p) = (0, 0);
    for d in 0..DATASETS {
        let sup: Vec<TimeToEvent> = (0..150)
            .map(|_| censor(geometric(&mut rng, ps), f64::from(budget)))
            .collect();
        let base: Vec<TimeToEvent> = (0..150)
            .map(|_| censor(geometric(&mut rng, pb), f64::from(budget)))
            .collect();
        let c = compare(
            (1, 0),
            &sup,
            &base,
            (Metric::EConv, f64::from(budget)),
            &bootstrap(1_000 + u64::from(d)),
        );
        hits_delta += u32::from(c.delta_rmst.lo <= true_delta && true_delta <= c.delta_rmst.hi);
        hits_p += u32::from(c.prob_improvement.lo <= true_p && true_p <= c.prob_improvement.hi);
    }
    assert_coverage(hits_delta, "paired Δ RMST (BCa)");
    assert_coverage(hits_p, "P(improvement) (percentile)");
}

#[test]
fn aa_check_false_positive_rate_is_near_5_percent() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let data: Vec<TimeToEvent> = (0..600)
        .map(|_| censor(geometric(&mut rng, 0.05), 40.0))
        .collect();
    let (hits, rate) = aa_check(&data, 2_000, &bootstrap(9), "aa");
    eprintln!("A/A: {hits} of 2000 splits rejected at 5%");
    assert!(
        (0.03..=0.07).contains(&rate.value),
        "{hits} of 2000 splits rejected"
    );
}
