"""A sweep directory's outputs as DataFrames with stable dtypes (the same columns get the same
dtype in every sweep): `srl.load("reports/epsilon")`."""

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Optional, Union

# The columns of the report's tables (summary, comparisons, curves), which are the same for
# every world. runs.csv's columns, and so the world's own, come from manifest.json.
_TEXT = {
    "task", "waypoints", "boxes", "role", "metric", "kind", "power_status", "estimator",
    "method", "parameters",
}
_INT = {
    "run_id", "cell_id", "baseline_id", "advice_episodes", "replicate", "episodes",
    "converged", "total_steps", "block", "episode_first", "episode_last", "step", "n", "alive",
    "cell_a", "cell_b", "seeds_for_80pct_power",
}
# Time-to-event values: integers, empty (<NA>) when censored.
_EVENT = {"e_conv", "e_find"}


def _dtype(column: str) -> str:
    if column in _TEXT or column.endswith("_caveat"):
        return "string"
    if column == "seed":
        return "UInt64"
    if column in _INT or column in _EVENT or column.startswith("n_") or column.endswith("_n"):
        return "Int64"
    return "float64"


def runs_dtypes(dir: Union[str, Path]) -> Optional[Dict[str, str]]:
    """The dtype of each column of a sweep's runs.csv, as the sweep recorded them
    (`runs_columns` of manifest.json: the run record's schema, whatever the world); `None`
    for a directory written by an srl that did not record them."""
    manifest = Path(dir) / "manifest.json"
    if not manifest.exists():
        return None
    columns = json.loads(manifest.read_text()).get("runs_columns")
    if columns is None:
        return None
    return {c["name"]: c["dtype"] for c in columns}


def read_csv(path: Union[str, Path], dtypes: Optional[Dict[str, str]] = None):
    """One of srl's CSV files with srl's dtypes: text as `string`, counts and episodes as
    nullable `Int64` (censored values are <NA>), seeds as `UInt64`, the rest `float64`;
    `dtypes` names those of columns srl's report tables do not have (a world's own)."""
    import pandas as pd

    path = Path(path)
    with open(path, newline="") as f:
        header = f.readline().strip().split(",")
    known = dtypes or {}
    return pd.read_csv(
        path,
        dtype={c: known.get(c) or _dtype(c) for c in header},
        keep_default_na=False,
        na_values=[""],
    )


@dataclass
class Results:
    """A sweep's outputs: `runs`, `curves`, `summary`, `comparisons` (DataFrames; `None` when
    the file is absent, e.g. before the report), `report` (report.json as a dict), `spec`
    (spec.toml's text) and `dir`."""

    dir: Path
    spec: str
    runs: Any
    curves: Any
    summary: Any
    comparisons: Any
    report: Optional[Dict[str, Any]]

    def __repr__(self) -> str:
        n = 0 if self.runs is None else len(self.runs)
        return f"Results({str(self.dir)!r}, {n} runs)"


def load(dir: Union[str, Path]) -> Results:
    """Loads a sweep directory (needs pandas: `pip install ./python[pandas]`)."""
    try:
        import pandas  # noqa: F401
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("srl.load needs pandas: pip install 'srl[pandas]'") from e
    root = Path(dir)
    spec = root / "spec.toml"
    if not spec.exists():
        raise FileNotFoundError(f"{root}: no spec.toml; is this a sweep directory?")

    def table(name: str, dtypes: Optional[Dict[str, str]] = None):
        p = root / name
        return read_csv(p, dtypes) if p.exists() else None

    report = root / "report.json"
    return Results(
        dir=root,
        spec=spec.read_text(),
        runs=table("runs.csv", runs_dtypes(root)),
        curves=table("curves.csv"),
        summary=table("summary.csv"),
        comparisons=table("comparisons.csv"),
        report=json.loads(report.read_text()) if report.exists() else None,
    )
