#!/usr/bin/env bash
# `srl-sweep run --jobs N` against `--jobs 1` on this machine, beside what the machine gives
# work that shares nothing, so that what srl loses can be told from what the machine loses:
#
#   - N copies: N copies of the sweep, each its own process at `--jobs 1` in a directory of
#     its own, all started at once: srl's own code with nothing shared between the cores (no
#     lock, no ledger, no fold), each core doing what `--jobs 1` does alone. (Not the sweep's
#     N shards: their work differs by 10% and more, since the runs' lengths do.)
#   - two loops of examples/parallel_reference.rs sized to take as long as the sweep at one
#     job: `latency` (one dependent chain) and `throughput` (eight independent multiplies).
#
# Alternating rounds, medians; the sweep's time is manifest.json's wall_seconds (the runs,
# without the process's start and the output files). The copies' line pairs them with
# `--jobs N` in each round: above 1, srl in one process is the faster. On a virtual machine the
# same sweep at one job can take 0.7 s or 1.4 s from one second to the next (seen here: the
# host's other guests), so a sitting's ratio moves with the host; the copies move with it.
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
cargo build --profile dist --quiet --bin srl-sweep --example parallel_reference
bin=target/dist/srl-sweep
reference=target/dist/examples/parallel_reference
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
seconds() { python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["wall_seconds"])' "$1"; }
sweep() { rm -rf "$work/s"; "$bin" run "$spec" --out "$work/s" --jobs "$1" --quiet --no-report; seconds "$work/s/manifest.json"; }
# N copies at once, each in its own directory: their N times.
copies() {
    local k
    for k in $(seq "$jobs"); do
        rm -rf "$work/c$k"
        "$bin" run "$spec" --out "$work/c$k" --jobs 1 --quiet --no-report &
    done
    wait
    for k in $(seq "$jobs"); do seconds "$work/c$k/manifest.json"; done | tr '\n' ' '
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
# A round: --jobs 1, --jobs N, the N copies, the two loops at 1 and N.
for r in $(seq "$rounds"); do
    echo "$(sweep 1) $(sweep "$jobs") $(copies)" \
        "$(loop 1 "$latency" latency) $(loop "$jobs" "$latency" latency)" \
        "$(loop 1 "$throughput" throughput) $(loop "$jobs" "$throughput" throughput)"
done > "$work/rounds"
if [ -n "${KEEP:-}" ]; then cp "$work/rounds" "$KEEP"; fi
python3 - "$work/rounds" "$spec" "$jobs" <<'PY'
import statistics, sys
spec, n = sys.argv[2], int(sys.argv[3])
rounds = []
for line in open(sys.argv[1]):
    v = list(map(float, line.split()))
    rounds.append({"one": v[0], "many": v[1], "copies": v[2:2 + n],
                   "loops": v[2 + n:]})
med = statistics.median
def spread(xs):
    xs = sorted(xs)
    return f"{med(xs):.3f} (rounds {xs[0]:.2f}-{xs[-1]:.2f})"
print(f"{len(rounds)} alternating rounds, 1 against {n} (medians; a ratio is the median of the rounds' ratios)")
print(f"  srl-sweep {spec}: --jobs 1 {med(r['one'] for r in rounds):.3f} s,"
      f" --jobs {n} {med(r['many'] for r in rounds):.3f} s, ratio {spread([r['one'] / r['many'] for r in rounds])}")
print(f"  {n} copies at once, one job each: slowest {med(max(r['copies']) for r in rounds):.3f} s,"
      f" ratio {spread([n * r['one'] / max(r['copies']) for r in rounds])}")
paired = [max(r["copies"]) / n / r["many"] for r in rounds]
print(f"  the copies' slowest / {n} over --jobs {n}, same round: {spread(paired)}")
for k, name in ((0, "latency-bound"), (2, "throughput-bound")):
    ratios = [r["loops"][k] / r["loops"][k + 1] for r in rounds]
    print(f"  reference loop, {name}: {med(r['loops'][k] for r in rounds):.3f} s /"
          f" {med(r['loops'][k + 1] for r in rounds):.3f} s, ratio {spread(ratios)}")
PY
