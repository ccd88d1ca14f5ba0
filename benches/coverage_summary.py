"""The summary table of docs/coverage.md from the full output of `cargo bench --bench coverage`:
one row per interval, one column per regime and n, each cell the coverage (and the share the
report flagged, when any).

    cargo bench --bench coverage > coverage.md
    python3 benches/coverage_summary.py coverage.md
"""

import re
import sys
from collections import OrderedDict


def main(path: str) -> None:
    regime = n = None
    cells = OrderedDict()  # interval -> {column: text}
    columns = []
    for line in open(path, encoding="utf-8"):
        line = line.rstrip("\n")
        m = re.match(r"^## (.+?) — budget", line)
        if m:
            regime = m.group(1)
            continue
        m = re.match(r"^### n = (\d+) runs per cell", line)
        if m:
            n = m.group(1)
            continue
        if not line.startswith("| ") or line.startswith("| interval") or line.startswith("| ---"):
            continue
        parts = [p.strip() for p in line.strip("|").split("|")]
        if len(parts) < 4 or regime is None:
            continue
        interval, coverage, flagged = parts[0], parts[1].split(" ")[0], parts[3]
        column = f"{regime} n={n}"
        if column not in columns:
            columns.append(column)
        text = coverage if flagged in ("0.0%", "") else f"{coverage} ({flagged} flagged)"
        cells.setdefault(interval, {})[column] = text
    print("| interval | " + " | ".join(columns) + " |")
    print("|---|" + "---|" * len(columns))
    for interval, row in cells.items():
        print(f"| {interval} | " + " | ".join(row.get(c, "—") for c in columns) + " |")


if __name__ == "__main__":
    main(sys.argv[1])
