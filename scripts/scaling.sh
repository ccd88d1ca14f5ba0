#!/usr/bin/env bash
# `srl-sweep run --jobs 2` against `--jobs 1` on this machine, beside the same ratio for a loop
# that shares nothing between its threads (examples/parallel_reference.rs) sized to take as
# long: what the reference loses is the machine's, the rest is srl's. Alternating rounds
# (srl 1, srl 2, reference 1, reference 2), medians; the sweep's time is manifest.json's
# wall_seconds (the runs, without the process's start and the output files).
#
#   bash scripts/scaling.sh                                 # sweeps/epsilon.toml, 10 rounds
#   ROUNDS=20 SPEC=sweeps/waypoints.toml bash scripts/scaling.sh
#   JOBS=4 bash scripts/scaling.sh                          # 1 against 4 on a bigger machine
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${ROUNDS:-10}
spec=${SPEC:-sweeps/epsilon.toml}
jobs=${JOBS:-2}
cargo build --release --quiet --bin srl-sweep --example parallel_reference
bin=target/release/srl-sweep
reference=target/release/examples/parallel_reference
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
wall() { python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["wall_seconds"])' "$1/manifest.json"; }
sweep() { rm -rf "$work/s"; "$bin" run "$spec" --out "$work/s" --jobs "$1" --quiet --no-report; wall "$work/s"; }
# Size the reference to the sweep's single-job time.
one=$(sweep 1)
"$reference" 1 100000000 >/dev/null 2>&1
probe=$("$reference" 1 100000000 2>/dev/null)
iterations=$(python3 -c "print(int(100000000 * $one / $probe))")
for r in $(seq "$rounds"); do
    echo "$(sweep 1) $(sweep "$jobs") $("$reference" 1 "$iterations" 2>/dev/null) $("$reference" "$jobs" "$iterations" 2>/dev/null)"
done > "$work/rounds"
python3 - "$work/rounds" "$spec" "$jobs" <<'PY'
import statistics, sys
rounds = [list(map(float, line.split())) for line in open(sys.argv[1])]
spec, jobs = sys.argv[2], sys.argv[3]
print(f"{len(rounds)} alternating rounds, 1 against {jobs} jobs (medians; the ratio is the median of each round's ratio)")
for k, name in ((0, f"srl-sweep {spec}"), (2, "reference loop (shares nothing)")):
    one = [r[k] for r in rounds]
    many = [r[k + 1] for r in rounds]
    ratios = sorted(a / b for a, b in zip(one, many))
    print(f"  {name}: {statistics.median(one):.3f} s / {statistics.median(many):.3f} s,"
          f" ratio {statistics.median(ratios):.3f} (rounds {ratios[0]:.2f}-{ratios[-1]:.2f})")
PY
