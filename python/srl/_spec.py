"""Keyword arguments to spec overrides: `friction="barto"` in the `[cartpole]` table becomes
`cartpole.friction="barto"`, exactly what `srl-sweep --set` takes, so the Rust spec reader
checks every value with its usual messages. Also a small TOML writer for spec dicts."""

import json
import math
from typing import Any, Dict, List


def toml_value(value: Any) -> str:
    """A Python value in TOML syntax."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if hasattr(value, "tolist"):
        return toml_value(value.tolist())
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"{value!r}: not a spec value (bool, number, string or list)")


def overrides(table: str, params: Dict[str, Any]) -> List[str]:
    """`KEY=VALUE` overrides of `table` (nested dicts become dotted keys)."""
    out = []
    for key, value in params.items():
        full = f"{table}.{key}" if table else key
        if isinstance(value, dict):
            out.extend(overrides(full, value))
        else:
            out.append(f"{full}={toml_value(value)}")
    return out


def to_toml(spec: Dict[str, Any]) -> str:
    """A spec dict as TOML text: top-level values first, then each table."""
    lines = []
    tables = []
    for key, value in spec.items():
        if isinstance(value, dict):
            tables.append((key, value))
        else:
            lines.append(f"{key} = {toml_value(value)}")

    def table(name: str, body: Dict[str, Any]) -> None:
        lines.append("")
        lines.append(f"[{name}]")
        nested = []
        for key, value in body.items():
            if isinstance(value, dict) and not (name == "sweep" and key == "target_halfwidth"):
                nested.append((f"{name}.{key}", value))
            else:
                lines.append(f"{key} = {toml_value(value)}")
        for sub, sub_body in nested:
            table(sub, sub_body)

    for name, body in tables:
        table(name, body)
    return "\n".join(lines) + "\n"
