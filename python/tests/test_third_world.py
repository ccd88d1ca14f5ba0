"""A world outside srl's sources (examples/chain_walk.rs) loads like the built-in ones: its
runs.csv dtypes, its own column included, come from the sweep's manifest."""

import os
import subprocess
from pathlib import Path

import pytest

import srl

pd = pytest.importorskip("pandas")

SPEC = Path(__file__).parents[2] / "examples" / "chain_walk.toml"


@pytest.fixture
def chain_walk():
    binary = os.environ.get("SRL_CHAIN_WALK")
    if not binary:
        pytest.skip("SRL_CHAIN_WALK is not set: python/test.sh builds the example and sets it")
    return binary


def test_the_chain_walk_loads_with_its_own_columns(chain_walk, tmp_path):
    out = tmp_path / "chain"
    subprocess.run([chain_walk, "run", str(SPEC), "--out", str(out), "--quiet",
                    "--set", "replicates=10"], check=True)
    r = srl.load(out)
    assert len(r.runs) == 60 and set(r.runs["task"]) == {"chain-walk"}
    assert str(r.runs["left_steps"].dtype) == "Int64"
    assert str(r.runs["e_conv"].dtype) == "Int64" and str(r.runs["seed"].dtype) == "UInt64"
    # Always advised right, a run never steps left.
    advised = r.runs[r.runs["supervisor_fraction"] == 1.0]
    assert len(advised) == 20 and (advised["left_steps"] == 0).all()
    assert r.report["task"] == "chain-walk"
    assert str(r.summary["km_median"].dtype) == "float64"
