//! Every estimator against values computed by scipy and lifelines (`tests/stats_reference.py`,
//! output committed as `tests/fixtures/stats_reference.json`).

use serde_json::Value;
use srl::stats::bootstrap::{acceleration, bca_interval, percentile_interval};
use srl::stats::compare::{holm, probability_of_improvement, welch_t_test};
use srl::stats::resample::Jackknife;
use srl::stats::{
    KaplanMeier, TimeToEvent, agresti_coull, clopper_pearson, log_rank, t_interval, t_quantile,
    wilson,
};

fn reference() -> Value {
    let path = format!(
        "{}/tests/fixtures/stats_reference.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn bools(v: &Value) -> Vec<bool> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_bool().unwrap())
        .collect()
}

fn sample(times: &Value, events: &Value) -> Vec<TimeToEvent> {
    floats(times)
        .into_iter()
        .zip(bools(events))
        .map(|(time, observed)| TimeToEvent { time, observed })
        .collect()
}

fn close(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol * want.abs().max(1.0),
        "{what}: got {got}, want {want}"
    );
}

#[test]
fn t_quantiles_match_scipy_at_every_degrees_of_freedom_a_sweep_reaches() {
    // 1 to 10¹² degrees of freedom: statrs' own quantile drifts past 1000 (0.07 off at 10⁷)
    // and does not return at 10⁸; the cells of a large sweep are there.
    let r = reference();
    let cases = r["t_quantile"].as_array().unwrap();
    assert_eq!(cases.len(), 90);
    for case in cases {
        let (df, p) = (case["df"].as_f64().unwrap(), case["p"].as_f64().unwrap());
        let want = case["q"].as_f64().unwrap();
        close(
            t_quantile(p, df),
            want,
            2e-12,
            &format!("t quantile {p} at {df} df"),
        );
    }
}

#[test]
fn wilson_matches_scipy() {
    for case in reference()["wilson"].as_array().unwrap() {
        let (k, n) = (case["k"].as_u64().unwrap(), case["n"].as_u64().unwrap());
        let ci = wilson(k, n, 0.95);
        close(
            ci.lower_bound,
            case["lo"].as_f64().unwrap(),
            1e-12,
            &format!("wilson lo {k}/{n}"),
        );
        close(
            ci.upper_bound,
            case["hi"].as_f64().unwrap(),
            1e-12,
            &format!("wilson hi {k}/{n}"),
        );
    }
}

#[test]
fn kaplan_meier_curve_bands_median_and_rmst_match_lifelines() {
    for (c, case) in reference()["km"].as_array().unwrap().iter().enumerate() {
        let km = KaplanMeier::fit(&sample(&case["durations"], &case["events"]));
        let times = floats(&case["times"]);
        assert_eq!(km.times, times, "case {c}: times");
        let bands = km.log_log_bands(0.95);
        for (i, s) in floats(&case["survival"]).iter().enumerate() {
            close(
                km.survival[i],
                *s,
                1e-12,
                &format!("case {c}: S({})", times[i]),
            );
            close(
                bands[i].0,
                floats(&case["band_lo"])[i],
                1e-9,
                &format!("case {c}: lower band at {}", times[i]),
            );
            close(
                bands[i].1,
                floats(&case["band_hi"])[i],
                1e-9,
                &format!("case {c}: upper band at {}", times[i]),
            );
        }
        assert_eq!(km.median(), case["median"].as_f64(), "case {c}: median");
        let (lo, hi) = km.median_interval(0.95);
        assert_eq!(lo, case["median_lo"].as_f64(), "case {c}: median lower");
        assert_eq!(hi, case["median_hi"].as_f64(), "case {c}: median upper");
        let tau = case["tau"].as_f64().unwrap();
        close(
            km.restricted_mean(tau),
            case["rmst"].as_f64().unwrap(),
            1e-12,
            &format!("case {c}: rmst"),
        );
    }
}

#[test]
fn log_rank_matches_lifelines() {
    for (c, case) in reference()["logrank"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let a = sample(&case["a"], &case["a_events"]);
        let b = sample(&case["b"], &case["b_events"]);
        let lr = log_rank(&a, &b);
        close(
            lr.statistic,
            case["statistic"].as_f64().unwrap(),
            1e-9,
            &format!("case {c}: chi2"),
        );
        close(
            lr.p_value,
            case["p"].as_f64().unwrap(),
            1e-9,
            &format!("case {c}: p"),
        );
    }
}

#[test]
fn welch_and_t_interval_match_scipy() {
    let r = reference();
    let w = &r["welch"];
    let t = welch_t_test(&floats(&w["a"]), &floats(&w["b"]));
    close(
        t.statistic,
        w["statistic"].as_f64().unwrap(),
        1e-10,
        "welch t",
    );
    close(t.df, w["df"].as_f64().unwrap(), 1e-10, "welch df");
    close(t.p_value, w["p"].as_f64().unwrap(), 1e-9, "welch p");
    let ti = &r["t_interval"];
    let e = t_interval(&floats(&ti["x"]), 0.95);
    close(
        e.point_estimate,
        ti["mean"].as_f64().unwrap(),
        1e-12,
        "mean",
    );
    close(
        e.confidence_interval.lower_bound,
        ti["lo"].as_f64().unwrap(),
        1e-9,
        "t lo",
    );
    close(
        e.confidence_interval.upper_bound,
        ti["hi"].as_f64().unwrap(),
        1e-9,
        "t hi",
    );
}

#[test]
fn probability_of_improvement_matches_mann_whitney() {
    for (c, case) in reference()["prob_improvement"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let (a, b) = if case["censored_at"].is_null() {
            let obs = |v: &Value| {
                floats(v)
                    .into_iter()
                    .map(TimeToEvent::event)
                    .collect::<Vec<_>>()
            };
            (obs(&case["a"]), obs(&case["b"]))
        } else {
            (
                sample(&case["a"], &case["a_events"]),
                sample(&case["b"], &case["b_events"]),
            )
        };
        close(
            probability_of_improvement(&a, &b),
            case["p"].as_f64().unwrap(),
            1e-12,
            &format!("case {c}"),
        );
    }
}

#[test]
fn gehan_scoring_by_hand_with_interior_censoring() {
    // a = {2, 5+}, b = {3, 4+}: pairs (2,3) a first: 1; (2,4+) a first: 1; (5+,3) b first: 0;
    // (5+,4+) undecidable: ½. P = 2.5 / 4.
    let a = [TimeToEvent::event(2.0), TimeToEvent::censored(5.0)];
    let b = [TimeToEvent::event(3.0), TimeToEvent::censored(4.0)];
    assert_eq!(probability_of_improvement(&a, &b), 0.625);
}

#[test]
fn percentile_and_bca_intervals_match_scipy() {
    let r = reference();
    let bs = &r["bootstrap"];
    let data = floats(&bs["data"]);
    let mut reps = floats(&bs["replicates"]);
    let (lo, hi) = percentile_interval(&mut reps.clone(), 0.95);
    close(
        lo,
        bs["percentile_lo"].as_f64().unwrap(),
        1e-12,
        "percentile lo",
    );
    close(
        hi,
        bs["percentile_hi"].as_f64().unwrap(),
        1e-12,
        "percentile hi",
    );
    let n = data.len() as f64;
    let total: f64 = data.iter().sum();
    let jackknife: Vec<f64> = data.iter().map(|x| (total - x) / (n - 1.0)).collect();
    // θ̂ as numpy summed it: one replicate equals it exactly, so its last bit decides a tie.
    let theta_hat = bs["theta_hat"].as_f64().unwrap();
    assert!((theta_hat - total / n).abs() < 1e-12);
    let a = acceleration(&[&Jackknife::ungrouped(jackknife)]);
    close(
        a,
        bs["acceleration"].as_f64().unwrap(),
        1e-12,
        "acceleration",
    );
    let (lo, hi) = bca_interval(theta_hat, &mut reps, a, 0.95);
    close(lo, bs["bca_lo"].as_f64().unwrap(), 1e-9, "bca lo");
    close(hi, bs["bca_hi"].as_f64().unwrap(), 1e-9, "bca hi");
}

#[test]
fn two_sample_bca_matches_scipy() {
    let r = reference();
    let bs = &r["bootstrap_two_sample"];
    let (a, b) = (floats(&bs["a"]), floats(&bs["b"]));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let loo = |v: &[f64]| -> Vec<f64> {
        let total: f64 = v.iter().sum();
        v.iter()
            .map(|x| (total - x) / (v.len() - 1) as f64)
            .collect()
    };
    // Leave-one-out values of mean(a) − mean(b), for a and for b.
    let ja: Vec<f64> = loo(&a).iter().map(|m| m - mean(&b)).collect();
    let jb: Vec<f64> = loo(&b).iter().map(|m| mean(&a) - m).collect();
    let acc = acceleration(&[&Jackknife::ungrouped(ja), &Jackknife::ungrouped(jb)]);
    close(
        acc,
        bs["acceleration"].as_f64().unwrap(),
        1e-12,
        "two-sample acceleration",
    );
    let mut reps = floats(&bs["replicates"]);
    let (lo, hi) = bca_interval(bs["theta_hat"].as_f64().unwrap(), &mut reps, acc, 0.95);
    close(
        lo,
        bs["bca_lo"].as_f64().unwrap(),
        1e-9,
        "two-sample bca lo",
    );
    close(
        hi,
        bs["bca_hi"].as_f64().unwrap(),
        1e-9,
        "two-sample bca hi",
    );
}

#[test]
fn agresti_coull_matches_statsmodels() {
    for case in reference()["agresti_coull"].as_array().unwrap() {
        let (k, n) = (case["k"].as_u64().unwrap(), case["n"].as_u64().unwrap());
        let ci = agresti_coull(k, n, 0.95);
        close(
            ci.lower_bound,
            case["lo"].as_f64().unwrap(),
            1e-12,
            "agresti-coull lo",
        );
        close(
            ci.upper_bound,
            case["hi"].as_f64().unwrap(),
            1e-12,
            "agresti-coull hi",
        );
    }
}

#[test]
fn clopper_pearson_matches_scipy() {
    for case in reference()["clopper_pearson"].as_array().unwrap() {
        let (k, n) = (case["k"].as_u64().unwrap(), case["n"].as_u64().unwrap());
        let ci = clopper_pearson(k, n, 0.95);
        close(
            ci.lower_bound,
            case["lo"].as_f64().unwrap(),
            1e-10,
            "clopper-pearson lo",
        );
        close(
            ci.upper_bound,
            case["hi"].as_f64().unwrap(),
            1e-10,
            "clopper-pearson hi",
        );
    }
}

#[test]
fn the_most_extreme_small_log_rank_matches_lifelines() {
    for case in reference()["logrank_extreme"].as_array().unwrap() {
        let n = case["n"].as_u64().unwrap();
        let a: Vec<TimeToEvent> = (0..n).map(|_| TimeToEvent::event(1.0)).collect();
        let b: Vec<TimeToEvent> = (0..n).map(|i| TimeToEvent::event(2.0 + i as f64)).collect();
        let lr = log_rank(&a, &b);
        close(
            lr.statistic,
            case["statistic"].as_f64().unwrap(),
            1e-12,
            "extreme statistic",
        );
        close(lr.p_value, case["p"].as_f64().unwrap(), 1e-12, "extreme p");
    }
}

#[test]
fn holm_matches_the_hand_computation() {
    let r = reference();
    let got = holm(&floats(&r["holm"]["p"]));
    for (g, w) in got.iter().zip(floats(&r["holm"]["adjusted"])) {
        close(*g, w, 1e-12, "holm");
    }
}

#[test]
fn kaplan_meier_median_is_exact_where_survival_is_one_half() {
    // Samples where S is exactly 1/2 at an event time; a float running product reports the next
    // event time (tests/stats_reference.py found them); lifelines gives the exact answer.
    for case in reference()["km_median_ties"].as_array().unwrap() {
        let data = sample(&case["durations"], &case["events"]);
        let km = KaplanMeier::fit(&data);
        assert_eq!(km.median(), case["median"].as_f64(), "{case}");
    }
}
