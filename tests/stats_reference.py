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

# Welch power approximation: n = (z_{0.975} + z_{0.8})^2 (s1^2 + s2^2) / delta^2.
z = stats.norm.ppf(0.975) + stats.norm.ppf(0.8)
out["power"] = {"delta": 3.0, "var_a": 64.0, "var_b": 25.0, "n": int(np.ceil(z * z * 89.0 / 9.0))}

with open("tests/fixtures/stats_reference.json", "w") as f:
    json.dump(out, f, indent=1)
print("wrote tests/fixtures/stats_reference.json")
