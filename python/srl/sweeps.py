"""Running srl's sweep engine from Python, in this process."""

import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Dict, Optional, Sequence, Union

from . import _srl
from ._spec import to_toml
from .results import Results, load

Progress = Callable[[int, int], Any]


def _stderr_progress(done: int, total: int) -> None:
    end = "\n" if done >= total else ""
    print(f"\r{done}/{total} runs", end=end, file=sys.stderr, flush=True)


def sweep(
    spec: Union[str, Path, Dict[str, Any]],
    out: Union[str, Path],
    jobs: Optional[int] = None,
    set: Sequence[str] = (),
    resume: bool = False,
    quiet: bool = True,
    force: bool = False,
    report: bool = True,
    save_curves: bool = False,
    draft: bool = False,
    progress: Optional[Progress] = None,
) -> Results:
    """Runs a sweep with srl's Rust engine, in this process, and returns its loaded results.

    `spec` is a spec file or a dict of the same tables (`{"task": "gridworld", "replicates":
    100, "sweep": {"supervisor_fraction": [0.0, 1.0]}}`); `out` the output directory; `set`
    extra `KEY=VALUE` overrides; `resume`, `force`, `save_curves` and `draft` as the command
    line's flags; `report=False` skips the report. The outputs are those of `srl-sweep run`,
    byte for byte.

    The engine runs on threads of its own with the GIL released. `progress(done, total)`, when
    given, is called on this thread as runs finish (`quiet=False` without one prints a line to
    stderr). Ctrl-C, or an exception raised by `progress`, stops the sweep: the runs in flight
    finish and every finished run is kept, then `KeyboardInterrupt` (saying how to resume) or
    that exception is raised. Raises `RuntimeError` with srl's message when the sweep fails.
    """
    if progress is None and not quiet:
        progress = _stderr_progress
    with tempfile.TemporaryDirectory() as tmp:
        if isinstance(spec, dict):
            name = spec.get("name", Path(out).name)
            path = Path(tmp) / f"{name}.toml"
            path.write_text(to_toml(spec))
        else:
            path = Path(spec)
        outcome = _srl.run_sweep(
            str(path),
            str(out),
            [str(s) for s in set],
            jobs=jobs,
            resume=resume,
            force=force,
            save_curves=save_curves,
            report=report,
            draft=draft,
            progress=progress,
        )
    if outcome["interrupted"] or outcome["status"] == "interrupted":
        again = f"srl.sweep({spec!r}, out={str(out)!r}{_sets(set)}, resume=True)"
        if outcome["status"] == "interrupted":
            raise KeyboardInterrupt(
                f"interrupted: {outcome['saved']} of {outcome['planned']} runs are saved in "
                f"{outcome['ledger']}; continue with:\n  {again}"
            )
        if report and not outcome["report"]:
            raise KeyboardInterrupt(
                f"interrupted: the runs are complete, the report was not written; rebuild it "
                f"with:\n  python -m srl report {out}"
            )
    return load(out)


def _sets(sets: Sequence[str]) -> str:
    return f", set={list(sets)!r}" if sets else ""
