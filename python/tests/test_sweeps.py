"""Sweeps from Python: the Rust engine runs them, `srl.load` reads them with stable dtypes."""

import subprocess
import sys

import pytest

import srl

pd = pytest.importorskip("pandas")

SMOKE = {
    "name": "py-smoke",
    "task": "gridworld",
    "seed": 7,
    "replicates": 20,
    "episodes": 60,
    "sweep": {"supervisor_fraction": [0.0, 1.0]},
    "report": {"aa_splits": 50},
}


def test_a_sweep_from_a_dict_runs_and_loads(tmp_path):
    r = srl.sweep(SMOKE, out=tmp_path / "s", jobs=2)
    assert len(r.runs) == 40
    assert str(r.runs["waypoints"].dtype) == "string"
    assert set(r.runs["waypoints"]) == {"none", "paper"}  # a baseline is `none`, never empty
    assert str(r.runs["e_conv"].dtype) == "Int64" and str(r.runs["seed"].dtype) == "UInt64"
    assert str(r.summary["km_median"].dtype) == "float64"
    assert r.report["report_version"] == 3
    # The same sweep through the command line gives the same runs.csv, byte for byte.
    spec = tmp_path / "py-smoke.toml"
    spec.write_text(srl._spec.to_toml(SMOKE))
    subprocess.run([sys.executable, "-m", "srl", "run", str(spec), "--out", str(tmp_path / "cli"), "--quiet"], check=True)
    assert (tmp_path / "cli" / "runs.csv").read_bytes() == (tmp_path / "s" / "runs.csv").read_bytes()


def test_dtypes_do_not_depend_on_the_data(tmp_path):
    # Every run censored in one sweep, none in the other: the columns keep their dtypes.
    a = srl.sweep(dict(SMOKE, episodes=5), out=tmp_path / "a")
    b = srl.sweep(SMOKE, out=tmp_path / "b")
    assert a.runs["e_conv"].isna().all()
    assert dict(a.runs.dtypes) == dict(b.runs.dtypes)
    assert dict(a.summary.dtypes) == dict(b.summary.dtypes)


def test_a_failing_sweep_raises_with_srls_message(tmp_path):
    with pytest.raises(RuntimeError, match="epsilon"):
        srl.sweep(dict(SMOKE, agent={"epsilon": 2.0}), out=tmp_path / "bad")
