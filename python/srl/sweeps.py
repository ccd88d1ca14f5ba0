"""Running srl's sweep engine from Python."""

import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Dict, Optional, Sequence, Union

from ._spec import to_toml
from .results import Results, load


def sweep(
    spec: Union[str, Path, Dict[str, Any]],
    out: Union[str, Path],
    jobs: Optional[int] = None,
    set: Sequence[str] = (),
    resume: bool = False,
    quiet: bool = True,
) -> Results:
    """Runs a sweep with srl's Rust engine and returns its loaded results.

    `spec` is a spec file or a dict of the same tables (`{"task": "gridworld", "replicates":
    100, "sweep": {"supervisor_fraction": [0.0, 1.0]}}`); `out` the output directory;
    `set` extra `KEY=VALUE` overrides. The engine runs in its own process (`python -m srl`),
    so that its signal handling never touches this interpreter. Raises `RuntimeError` with
    srl's message when it fails.
    """
    with tempfile.TemporaryDirectory() as tmp:
        if isinstance(spec, dict):
            name = spec.get("name", Path(out).name)
            path = Path(tmp) / f"{name}.toml"
            path.write_text(to_toml(spec))
        else:
            path = Path(spec)
        argv = [sys.executable, "-m", "srl", "run", str(path), "--out", str(out)]
        if jobs is not None:
            argv += ["--jobs", str(jobs)]
        if resume:
            argv.append("--resume")
        if quiet:
            argv.append("--quiet")
        for s in set:
            argv += ["--set", s]
        done = subprocess.run(argv, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    if done.returncode != 0:
        raise RuntimeError(f"srl-sweep exited with code {done.returncode}:\n{done.stderr.strip()}")
    return load(out)
