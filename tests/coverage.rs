//! The short version of the coverage harness (`cargo bench --bench coverage` is the long one, on
//! srl's own runs; docs/coverage.md): on data whose truth is known exactly (geometric episodes to
//! convergence censored at a budget), each 95% interval the report prints must cover 93–97.5%
//! of simulated datasets at n = 30, and the fraction's interval is checked by exact binomial sums. About
//! 15 s in release mode.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use srl::report::Metric;
use srl::report::analysis::{AaVerdict, aa_check, compare, summarise};
use srl::report::sequential::next_size;
use srl::stats::bootstrap::BootstrapConfig;
use srl::stats::{KaplanMeier, TimeToEvent, agresti_coull, wilson};

const DATASETS: u32 = 1_000;
const N: usize = 30;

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

fn sample(rng: &mut Xoshiro256PlusPlus, p: f64, budget: f64, n: usize) -> Vec<TimeToEvent> {
    (0..n).map(|_| censor(geometric(rng, p), budget)).collect()
}

/// True RMST of a geometric(p) time censored at `budget`: Σ_{k<budget} (1 − p)^k.
fn true_rmst(p: f64, budget: u32) -> f64 {
    (0..budget).map(|k| (1.0 - p).powi(k as i32)).sum()
}

fn assert_coverage(hits: u32, of: u32, what: &str) {
    let rate = f64::from(hits) / f64::from(of);
    eprintln!("{what}: coverage {rate} of {of}");
    assert!(
        (0.93..=0.975).contains(&rate),
        "{what}: coverage {rate} of {of}"
    );
}

fn bootstrap(seed: u64) -> BootstrapConfig {
    BootstrapConfig {
        resamples: 2_000,
        confidence: 0.95,
        seed,
    }
}

/// The exact coverage of an interval method for k ~ Binomial(n, p).
fn exact_coverage(n: u64, p: f64, interval: impl Fn(u64, u64) -> (f64, f64)) -> f64 {
    let mut log_choose = 0.0f64;
    let mut total = 0.0;
    for k in 0..=n {
        if k > 0 {
            log_choose += ((n - k + 1) as f64).ln() - (k as f64).ln();
        }
        let log_pmf = log_choose + k as f64 * p.ln() + (n - k) as f64 * (1.0 - p).ln();
        let (lo, hi) = interval(k, n);
        if lo <= p && p <= hi {
            total += log_pmf.exp();
        }
    }
    total
}

#[test]
fn the_fraction_interval_never_dips_below_93_percent() {
    // Summed exactly over the binomial: Wilson's interval covers 84% at p = 0.994 with 30 runs
    // and dips below 93% at 3% of p in [0.02, 0.98]; Agresti–Coull's never drops below 93%, and
    // exceeds 97.5% only near the edges (the report says it is conservative there).
    let wilson_at = |k, n| {
        let c = wilson(k, n, 0.95);
        (c.lower_bound, c.upper_bound)
    };
    let ac_at = |k, n| {
        let c = agresti_coull(k, n, 0.95);
        (c.lower_bound, c.upper_bound)
    };
    assert!(exact_coverage(30, 0.9941, wilson_at) < 0.85);
    for n in [30, 100, 1_000] {
        let (mut worst, mut above) = (1.0f64, 0);
        let grid = 2_000;
        for i in 0..=grid {
            let p = 0.0005 + 0.999 * f64::from(i) / f64::from(grid);
            let c = exact_coverage(n, p, ac_at);
            worst = worst.min(c);
            if (0.02..=0.98).contains(&p) && c > 0.975 {
                above += 1;
            }
        }
        assert!(worst >= 0.93, "n = {n}: worst coverage {worst}");
        assert!(
            f64::from(above) / f64::from(grid) <= 0.11,
            "n = {n}: {above} conservative"
        );
    }
    assert_eq!(agresti_coull(30, 30, 0.95).upper_bound, 1.0);
}

#[test]
fn kaplan_meier_median_interval_is_conservative_on_integer_times() {
    // Geometric(0.05) censored at 60: median ⌈ln ½ / ln 0.95⌉ = 14. The Brookmeyer–Crowley
    // interval is conservative on integer times (the report says so): at least 95%.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let median = (0.5f64.ln() / 0.95f64.ln()).ceil();
    let hits = (0..DATASETS)
        .filter(|_| {
            let (lo, hi) = KaplanMeier::fit(&sample(&mut rng, 0.05, 60.0, N)).median_interval(0.95);
            lo.is_some_and(|l| l <= median) && hi.is_none_or(|h| median <= h)
        })
        .count() as u32;
    let rate = f64::from(hits) / f64::from(DATASETS);
    assert!(rate >= 0.95, "KM median: coverage {rate}");
}

#[test]
fn rmst_and_ert_intervals_cover_95_percent_under_censoring() {
    // Geometric(0.05) censored at a budget of 40: about 13% censored.
    let (p, budget) = (0.05, 40);
    let rmst = true_rmst(p, budget);
    let fraction = 1.0 - (1.0f64 - p).powi(budget as i32);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (mut hits_rmst, mut hits_ert) = (0, 0);
    for d in 0..DATASETS {
        let data = sample(&mut rng, p, f64::from(budget), N);
        let s = summarise(
            &data,
            f64::from(budget),
            &bootstrap(u64::from(d)),
            "coverage",
        );
        hits_rmst += u32::from(s.rmst.lo <= rmst && rmst <= s.rmst.hi);
        let ert = rmst / fraction;
        hits_ert += u32::from(s.ert.lo <= ert && ert <= s.ert.hi);
    }
    assert_coverage(hits_rmst, DATASETS, "RMST (BCa, expanded)");
    assert_coverage(hits_ert, DATASETS, "ERT (BCa, expanded)");
}

#[test]
fn rmst_without_events_is_bounded_not_zero_width() {
    // Geometric(0.002) censored at 25: 4.9% converge; with 30 runs most samples have 0–2
    // events, where the bootstrap collapses. The Clopper–Pearson bound keeps the coverage.
    let (p, budget) = (0.002, 25);
    let rmst = true_rmst(p, budget);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(6);
    let mut hits = 0;
    for d in 0..DATASETS {
        let data = sample(&mut rng, p, f64::from(budget), N);
        let s = summarise(&data, f64::from(budget), &bootstrap(u64::from(d)), "rare");
        assert!(
            s.rmst.lo < s.rmst.hi,
            "zero-width RMST interval {:?}",
            s.rmst
        );
        hits += u32::from(s.rmst.lo <= rmst && rmst <= s.rmst.hi);
    }
    let rate = f64::from(hits) / f64::from(DATASETS);
    assert!(rate >= 0.93, "RMST with rare events: coverage {rate}");
}

/// Supervised ~ geometric(0.08), baseline ~ geometric(0.05), both censored at 40.
fn two_arms() -> (f64, f64, f64, u32) {
    (0.08, 0.05, 40.0, 40)
}

fn true_p_sooner(ps: f64, pb: f64, budget: u32) -> f64 {
    // P(S < B) with ties ½ and both-censored pairs ½: Σ_k P(S = k)·(P(B > k) + ½P(B = k)) over
    // k ≤ budget, plus ½·P(S > budget)·P(B > budget).
    let survival = |p: f64, k: u32| (1.0 - p).powi(k as i32);
    let pmf = |p: f64, k: u32| survival(p, k - 1) * p;
    let mut total = 0.5 * survival(ps, budget) * survival(pb, budget);
    for k in 1..=budget {
        total += pmf(ps, k) * (survival(pb, k) + 0.5 * pmf(pb, k));
    }
    total
}

#[test]
fn comparison_intervals_cover_95_percent() {
    let (ps, pb, budget, b) = two_arms();
    let true_delta = true_rmst(ps, b) - true_rmst(pb, b);
    let true_p = true_p_sooner(ps, pb, b);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let (mut hits_delta, mut hits_p) = (0, 0);
    for d in 0..DATASETS {
        let sup = sample(&mut rng, ps, budget, N);
        let base = sample(&mut rng, pb, budget, N);
        let c = compare(
            (1, 0),
            &sup,
            &base,
            (Metric::E_CONV, budget),
            &bootstrap(1_000 + u64::from(d)),
            None,
        );
        assert!(c.prob_improvement.caveat.is_none());
        hits_delta += u32::from(c.delta_rmst.lo <= true_delta && true_delta <= c.delta_rmst.hi);
        hits_p += u32::from(c.prob_improvement.lo <= true_p && true_p <= c.prob_improvement.hi);
    }
    assert_coverage(hits_delta, DATASETS, "Δ RMST (two-sample BCa)");
    assert_coverage(hits_p, DATASETS, "P(sooner) (two-sample BCa)");
}

#[test]
fn sequential_replication_keeps_the_coverage() {
    // From a pilot of 30 per arm (half-width about 5.4 episodes), batches until the Δ RMST
    // half-width is at most 3 episodes (about 100 per arm), at most 400.
    let (ps, pb, budget, b) = two_arms();
    let truth = true_rmst(ps, b) - true_rmst(pb, b);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let datasets = 400;
    let (mut hits, mut reached) = (0, 0);
    for d in 0..datasets {
        let sup = sample(&mut rng, ps, budget, 400);
        let base = sample(&mut rng, pb, budget, 400);
        let cfg = bootstrap(3_000 + u64::from(d));
        let mut n = 30u32;
        let c = loop {
            let c = compare(
                (1, 0),
                &sup[..n as usize],
                &base[..n as usize],
                (Metric::E_CONV, budget),
                &cfg,
                None,
            );
            match next_size(n, (c.delta_rmst.hi - c.delta_rmst.lo) / 2.0, 3.0, 400) {
                Some(next) => n = next,
                None => break c,
            }
        };
        reached += u32::from((c.delta_rmst.hi - c.delta_rmst.lo) / 2.0 <= 3.0);
        hits += u32::from(c.delta_rmst.lo <= truth && truth <= c.delta_rmst.hi);
    }
    assert_eq!(
        reached, datasets,
        "every dataset reaches the target below the cap"
    );
    assert_coverage(hits, datasets, "Δ RMST after sequential replication");
}

#[test]
fn the_aa_check_warns_in_at_most_5_percent_of_correct_reports() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let reports = 200;
    let mut warned = 0;
    for r in 0..reports {
        let data = sample(&mut rng, 0.05, 40.0, 100);
        let (_, _, verdict) = aa_check(&data, 1_000, &bootstrap(9 + r), "aa");
        warned += u32::from(verdict == AaVerdict::TooManyRejections);
    }
    let rate = f64::from(warned) / f64::from(reports as u32);
    assert!(
        rate <= 0.05,
        "A/A warned in {warned} of {reports} correct reports"
    );
}
