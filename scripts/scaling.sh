#!/usr/bin/env bash
# `srl-sweep run --jobs N` against `--jobs 1` on this machine, beside what the machine gives
# work that shares nothing, so that what srl loses can be told from what the machine loses:
#
#   - N processes: N copies of the sweep, each its own process at `--jobs 1` in a directory of
#     its own, all started at once: srl's own code with nothing shared between the cores (no
#     lock, no ledger, no fold), each core doing what `--jobs 1` does alone. Their time is the
#     slowest copy's divided by N. (Not the sweep's N shards: their work differs by 10% and
#     more, since the runs' lengths do.)
#   - two loops of examples/parallel_reference.rs sized to take as long as the sweep at one
#     job: `latency` (one dependent chain) and `throughput` (eight independent multiplies). A
#     hypervisor that puts another guest on the same physical core takes its cycles from the
#     second kind far more than from the first; srl's training loop lies in between.
#
# Alternating rounds, medians; the sweep's time is manifest.json's wall_seconds (the runs,
# without the process's start and the output files). The last line pairs `--jobs N` with the
# N processes of the same round: above 1, srl in one process is the faster.
#
#   bash scripts/scaling.sh                                 # sweeps/epsilon.toml, 10 rounds
#   ROUNDS=20 SPEC=sweeps/waypoints.toml bash scripts/scaling.sh
#   JOBS=4 bash scripts/scaling.sh                          # 1 against 4 on a bigger machine
#   KEEP=rounds.txt bash scripts/scaling.sh                 # also keep each round's times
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
seconds() { python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["wall_seconds"])' "$1"; }
sweep() { rm -rf "$work/s"; "$bin" run "$spec" --out "$work/s" --jobs "$1" --quiet --no-report; seconds "$work/s/manifest.json"; }
# N copies at once, each in its own directory; prints the slowest one's time over N.
processes() {
    local k
    for k in $(seq "$jobs"); do
        rm -rf "$work/p$k"
        "$bin" run "$spec" --out "$work/p$k" --jobs 1 --quiet --no-report &
    done
    wait
    for k in $(seq "$jobs"); do seconds "$work/p$k/manifest.json"; done |
        sort -g | tail -n 1 | python3 -c "import sys; print(float(sys.stdin.read()) / $jobs)"
}
# Size each reference loop to the sweep's single-job time.
one=$(sweep 1)
size() {
    "$reference" 1 100000000 65536 "$1" >/dev/null 2>&1
    local probe
    probe=$("$reference" 1 100000000 65536 "$1" 2>/dev/null)
    python3 -c "print(int(100000000 * $one / $probe))"
}
latency=$(size latency)
throughput=$(size throughput)
loop() { "$reference" "$1" "$2" 65536 "$3" 2>/dev/null; }
for r in $(seq "$rounds"); do
    echo "$(sweep 1) $(sweep "$jobs") $(processes)" \
        "$(loop 1 "$latency" latency) $(loop "$jobs" "$latency" latency)" \
        "$(loop 1 "$throughput" throughput) $(loop "$jobs" "$throughput" throughput)"
done > "$work/rounds"
if [ -n "${KEEP:-}" ]; then cp "$work/rounds" "$KEEP"; fi
python3 - "$work/rounds" "$spec" "$jobs" <<'PY'
import statistics, sys
rounds = [list(map(float, line.split())) for line in open(sys.argv[1])]
spec, jobs = sys.argv[2], sys.argv[3]
print(f"{len(rounds)} alternating rounds, 1 against {jobs} (medians; a ratio is the median of each round's ratio)")
def show(name, one, many):
    ratios = sorted(a / b for a, b in zip(one, many))
    print(f"  {name}: {statistics.median(one):.3f} s / {statistics.median(many):.3f} s,"
          f" ratio {statistics.median(ratios):.3f} (rounds {ratios[0]:.2f}-{ratios[-1]:.2f})")
col = lambda k: [r[k] for r in rounds]
show(f"srl-sweep {spec}, --jobs {jobs}", col(0), col(1))
show(f"{jobs} copies of it at once, one process and job each (time / {jobs})", col(0), col(2))
show("reference loop, latency-bound", col(3), col(4))
show("reference loop, throughput-bound", col(5), col(6))
paired = sorted(p / j for p, j in zip(col(2), col(1)))
print(f"  {jobs} processes / --jobs {jobs}, same round: {statistics.median(paired):.3f}"
      f" (rounds {paired[0]:.2f}-{paired[-1]:.2f})")
PY
