"""Expected values for tests/stats_reference.rs, computed with scipy and lifelines.

Run from the repository root:  python3 tests/stats_reference.py
(needs numpy, scipy and lifelines; CI does not run it: its output is committed as
tests/fixtures/stats_reference.json). The inputs are generated here too, so the Rust tests
feed srl exactly the data these libraries saw.
"""
import json

import numpy as np
from scipy import stats
from scipy.stats import _resampling
from lifelines import KaplanMeierFitter
from lifelines.statistics import logrank_test
from lifelines.utils import median_survival_times, restricted_mean_survival_time

rng = np.random.default_rng(20261213)
out = {"generated_by": "tests/stats_reference.py", "scipy": __import__("scipy").__version__,
       "lifelines": __import__("lifelines").__version__}

# Wilson intervals.
out["wilson"] = []
for k, n in [(0, 10), (3, 10), (10, 10), (412, 1000), (999, 1000), (1, 3)]:
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    out["wilson"].append({"k": k, "n": n, "lo": ci.low, "hi": ci.high})

# Kaplan-Meier with censoring at arbitrary times, and a discrete sample censored at a budget.
def km_case(durations, events, tau):
    kmf = KaplanMeierFitter().fit(durations, events, alpha=0.05)
    sf = kmf.survival_function_["KM_estimate"]
    ci = kmf.confidence_interval_
    lo_col = [c for c in ci.columns if "lower" in c][0]
    hi_col = [c for c in ci.columns if "upper" in c][0]
    med_ci = median_survival_times(kmf.confidence_interval_)
    def finite(v):
        v = float(v)
        return v if np.isfinite(v) else None
    return {
        "durations": [float(d) for d in durations],
        "events": [bool(e) for e in events],
        "times": [float(t) for t in sf.index[1:]],
        "survival": [float(v) for v in sf.values[1:]],
        "band_lo": [float(v) for v in ci[lo_col].values[1:]],
        "band_hi": [float(v) for v in ci[hi_col].values[1:]],
        "median": finite(kmf.median_survival_time_),
        "median_lo": finite(med_ci.iloc[0, 0]),
        "median_hi": finite(med_ci.iloc[0, 1]),
        "tau": tau,
        "rmst": float(restricted_mean_survival_time(kmf, t=tau)),
    }

d1 = [5, 6, 6, 2.5, 4, 4, 8, 9, 10, 12, 3, 7, 7, 15, 1, 11, 13, 6, 2, 9]
e1 = [1, 0, 1, 1, 1, 0, 1, 1, 0, 1, 1, 1, 0, 0, 1, 1, 0, 1, 1, 1]
geo = rng.geometric(0.04, size=300)
budget = 60
d2 = np.minimum(geo, budget)
e2 = geo <= budget
out["km"] = [km_case(d1, e1, 10.0), km_case(d2.tolist(), e2.tolist(), float(budget))]

# Log-rank.
geo_b = rng.geometric(0.06, size=250)
db = np.minimum(geo_b, budget)
eb = geo_b <= budget
lr = logrank_test(d2, db, event_observed_A=e2, event_observed_B=eb)
lr1 = logrank_test(d1, [3, 4, 4, 5, 8, 2, 1, 7, 9, 14], event_observed_A=e1,
                   event_observed_B=[1, 1, 0, 1, 1, 1, 1, 0, 1, 1])
out["logrank"] = [
    {"a": out["km"][1]["durations"], "a_events": out["km"][1]["events"],
     "b": [float(v) for v in db], "b_events": [bool(v) for v in eb],
     "statistic": float(lr.test_statistic), "p": float(lr.p_value)},
    {"a": [float(v) for v in d1], "a_events": [bool(v) for v in e1],
     "b": [3.0, 4, 4, 5, 8, 2, 1, 7, 9, 14], "b_events": [True, True, False, True, True, True, True, False, True, True],
     "statistic": float(lr1.test_statistic), "p": float(lr1.p_value)},
]

# Welch's t-test.
x = rng.normal(30.0, 8.0, size=40).round(1)
y = rng.normal(26.0, 5.0, size=55).round(1)
w = stats.ttest_ind(x, y, equal_var=False)
out["welch"] = {"a": x.tolist(), "b": y.tolist(), "statistic": float(w.statistic), "p": float(w.pvalue),
                "df": float(w.df)}

# t-interval.
t_ci = stats.t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=stats.sem(x))
out["t_interval"] = {"x": x.tolist(), "mean": float(np.mean(x)), "lo": float(t_ci[0]), "hi": float(t_ci[1])}

# Probability of improvement P(a < b), ties 1/2 = U(b, a) / (n m) (Mann-Whitney).
a = rng.integers(10, 40, size=60)
b = rng.integers(15, 45, size=70)
u = stats.mannwhitneyu(b, a).statistic
out["prob_improvement"] = [{"a": a.tolist(), "b": b.tolist(), "censored_at": None, "p": float(u) / (len(a) * len(b))}]
# Censored at a budget: a censored run is later than every converged one and ties with another
# censored one (Gehan), i.e. the value budget + 1 for Mann-Whitney.
ca = np.minimum(rng.geometric(0.05, size=80), 41)
cb = np.minimum(rng.geometric(0.03, size=90), 41)
u = stats.mannwhitneyu(cb, ca).statistic
out["prob_improvement"].append({"a": np.minimum(ca, 40).tolist(), "a_events": (ca <= 40).tolist(),
                                "b": np.minimum(cb, 40).tolist(), "b_events": (cb <= 40).tolist(),
                                "censored_at": 40, "p": float(u) / (len(ca) * len(cb))})

# Percentile and BCa bootstrap intervals of the mean, from replicates drawn here.
data = rng.exponential(20.0, size=120).round(2)
idx = rng.integers(0, len(data), size=(10_000, len(data)))
reps = data[idx].mean(axis=1)
lo, hi = np.percentile(reps, [2.5, 97.5])
a1, a2, a_hat = _resampling._bca_interval((data,), lambda s, axis: np.mean(s, axis=axis), axis=-1,
                                          alpha=0.025, theta_hat_b=reps, batch=None, xp=np)
bca = stats.quantile(reps, np.array([a1, a2]).ravel())
# theta_hat as numpy sums it (a replicate can equal it exactly; the order of summation decides).
out["bootstrap"] = {"data": data.tolist(), "theta_hat": float(np.mean(data)), "replicates": reps.tolist(), "percentile_lo": float(lo),
                    "percentile_hi": float(hi), "bca_lo": float(bca[0]), "bca_hi": float(bca[1]),
                    "acceleration": float(np.asarray(a_hat).ravel()[0])}

# Holm's adjustment, by hand: sort, multiply by (m - rank), running maximum, cap at 1.
p = [0.01, 0.04, 0.03, 0.005, 0.5, 0.04]
order = np.argsort(p, kind="stable")
adj = np.empty(len(p))
running = 0.0
for rank, i in enumerate(order):
    running = max(running, min(1.0, (len(p) - rank) * p[i]))
    adj[i] = running
out["holm"] = {"p": p, "adjusted": adj.tolist()}

# Kaplan-Meier medians where S is exactly 1/2 at an event time: a float running product can
# land a hair above 1/2 and report the next time; lifelines gives the exact answer. Samples
# found by searching random integer samples censored at 50 for such ties.
ties = [
    ([29, 50, 50, 24, 26, 33, 39, 29, 36, 50, 44, 19, 26, 24, 9, 1, 47, 25, 21, 38, 34, 50, 37, 50, 35, 20, 20, 50, 35, 12],
     [1, 0, 0, 1, 1, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 1, 0, 1, 1, 1, 0, 1, 1]),
    ([38, 21, 14, 50, 28, 50, 12, 29, 21, 27, 1, 40], [1, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1, 1]),
    ([50, 7, 30, 22, 43, 50, 32, 45, 19, 35, 30, 44, 3, 14, 3, 50, 32, 29, 29, 2, 50, 50, 2, 37, 33, 23, 29, 50, 36, 29],
     [0, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 1, 1]),
    ([41, 31, 49, 34, 37, 30, 35, 37, 50, 15, 22, 33, 20, 40, 49, 12, 4, 50, 31, 45, 45, 50, 2, 18, 50, 27, 24, 16, 2, 3],
     [1, 1, 1, 1, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 0, 1, 1, 1, 0, 1, 1, 0, 1, 1, 1, 1, 1]),
]
out["km_median_ties"] = []
for d, e in ties:
    kmf = KaplanMeierFitter().fit(d, e)
    out["km_median_ties"].append({"durations": d, "events": [bool(v) for v in e],
                                  "median": float(kmf.median_survival_time_)})


# Two-sample BCa (scipy's multi-sample acceleration) for a difference of means, from
# independent resamples of each sample drawn here.
xa = rng.exponential(12.0, size=40).round(1)
xb = rng.exponential(20.0, size=55).round(1)
ia = rng.integers(0, len(xa), size=(5_000, len(xa)))
ib = rng.integers(0, len(xb), size=(5_000, len(xb)))
reps2 = xa[ia].mean(axis=1) - xb[ib].mean(axis=1)
stat2 = lambda a, b, axis: np.mean(a, axis=axis) - np.mean(b, axis=axis)
a1, a2, a_hat2 = _resampling._bca_interval((xa, xb), stat2, axis=-1, alpha=0.025,
                                           theta_hat_b=reps2, batch=None, xp=np)
bca2 = stats.quantile(reps2, np.array([a1, a2]).ravel())
out["bootstrap_two_sample"] = {"a": xa.tolist(), "b": xb.tolist(), "theta_hat": float(np.mean(xa) - np.mean(xb)),
                               "replicates": reps2.tolist(), "bca_lo": float(bca2[0]), "bca_hi": float(bca2[1]),
                               "acceleration": float(np.asarray(a_hat2).ravel()[0])}

# Clopper-Pearson ("exact") intervals.
out["clopper_pearson"] = []
for k, n in [(0, 10), (0, 30), (1, 30), (3, 30), (10, 10), (412, 1000), (4, 7)]:
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    out["clopper_pearson"].append({"k": k, "n": n, "lo": ci.low, "hi": ci.high})

# The log-rank's most extreme 2 + 2 and 3 + 3 samples: one arm's events all at one time before
# the other's (its smallest possible p with 2 runs per arm is 1/12).
out["logrank_extreme"] = []
for n in (2, 3):
    r = logrank_test([1.0] * n, [2.0 + i for i in range(n)], [1] * n, [1] * n)
    out["logrank_extreme"].append({"n": n, "statistic": float(r.test_statistic), "p": float(r.p_value)})


# Agresti-Coull intervals.
from statsmodels.stats.proportion import proportion_confint
out["agresti_coull"] = []
for k, n in [(0, 30), (1, 30), (2, 30), (22, 30), (29, 30), (30, 30), (3, 100), (97, 100), (50, 100), (412, 1000)]:
    lo, hi = proportion_confint(k, n, alpha=0.05, method="agresti_coull")
    out["agresti_coull"].append({"k": k, "n": n, "lo": float(max(lo, 0.0)), "hi": float(min(hi, 1.0))})

# Student's t quantiles over the degrees of freedom a sweep's cells reach (srl's t_quantile:
# statrs up to 1000, a Cornish-Fisher expansion beyond).
out["t_quantile"] = []
for df in [1, 2, 3, 5, 10, 29, 99, 999, 1000, 1001, 1e4, 2e4, 5e4, 1e5, 1e6, 1e7, 1e8, 1e12]:
    for p in (0.9, 0.95, 0.975, 0.995, 0.9995):
        out["t_quantile"].append({"df": float(df), "p": p, "q": float(stats.t.ppf(p, df))})

with open("tests/fixtures/stats_reference.json", "w") as f:
    json.dump(out, f, indent=1)
print("wrote tests/fixtures/stats_reference.json")
