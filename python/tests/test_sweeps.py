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


def test_dtypes_come_from_the_sweeps_own_record(tmp_path):
    # A cart-pole sweep's world columns: times to an event are nullable integers, failures
    # flags, scores reals, as the run record declares them in manifest.json.
    spec = {"name": "py-cart", "task": "cartpole-balance", "seed": 3, "replicates": 2,
            "episodes": 40, "sweep": {"supervisor_fraction": [0.0, 1.0]}}
    r = srl.sweep(spec, out=tmp_path / "c", report=False)
    assert r.report is None and len(r.runs) == 4
    assert str(r.runs["catch_steps"].dtype) == "Int64"
    assert str(r.runs["impulse_failed"].dtype) == "Int64"
    assert str(r.runs["final_score"].dtype) == "float64"
    assert str(r.runs["boxes"].dtype) == "string"


def test_a_progress_callable_sees_the_runs_finish(tmp_path):
    seen = []
    srl.sweep(dict(SMOKE, replicates=2000), out=tmp_path / "p", report=False,
              progress=lambda done, total: seen.append((done, total)))
    assert seen, "progress was called"
    assert all(total == 4000 and 0 <= done <= total for done, total in seen)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_an_exception_in_progress_stops_the_sweep_and_keeps_the_runs(tmp_path):
    class Enough(Exception):
        pass

    def progress(done, total):
        if done > 0:
            raise Enough()

    out = tmp_path / "e"
    with pytest.raises(Enough):
        srl.sweep(dict(SMOKE, replicates=20000), out=out, progress=progress)
    assert not (out / "runs.csv").exists()
    assert (out / "ledger.jsonl").read_text().count("\n") > 0


def test_ctrl_c_stops_the_sweep_keeps_every_finished_run_and_resumes(tmp_path):
    import os
    import signal

    big = dict(SMOKE, name="py-big", replicates=20000)
    out = tmp_path / "i"

    def progress(done, total):
        if done > 0:
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C, as the terminal sends it

    # Python's own Ctrl-C handler, as in a terminal: a shell that starts the tests in the
    # background leaves SIGINT ignored, and Python then installs none.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt) as stopped:
            srl.sweep(big, out=out, jobs=2, progress=progress)
    finally:
        signal.signal(signal.SIGINT, previous)
    message = str(stopped.value)
    assert "runs are saved in" in message and "resume=True" in message
    saved = int(message.split("interrupted: ")[1].split(" of ")[0])
    assert 0 < saved < 40000
    assert (out / "ledger.jsonl").read_text().count("\n") >= saved
    assert not (out / "runs.csv").exists()
    # Resumed, it finishes with the runs.csv of a sweep never interrupted, run by the CLI.
    r = srl.sweep(big, out=out, jobs=2, resume=True, report=False)
    assert len(r.runs) == 40000
    spec = tmp_path / "py-big.toml"
    spec.write_text(srl._spec.to_toml(big))
    subprocess.run([sys.executable, "-m", "srl", "run", str(spec), "--out", str(tmp_path / "cli"),
                    "--quiet", "--no-report", "--jobs", "1"], check=True)
    assert (tmp_path / "cli" / "runs.csv").read_bytes() == (out / "runs.csv").read_bytes()
