#!/usr/bin/env bash
# Runs the paper-reproduction sweeps (sweeps/paper-*.toml) into reports/paper/<name>/ and
# records each one's wall time in reports/paper/timings.txt.
#
#   scripts/paper.sh            # run every paper sweep that has no results yet
#   scripts/paper.sh grid       # run (or continue) one: sweeps/paper-grid.toml
#   scripts/paper.sh --report   # rebuild every committed report from its runs.csv / curves.csv
#
# The cart-pole sweeps take from minutes to about an hour each on a 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${SRL_SWEEP:-target/dist/srl-sweep}
[[ -x $bin ]] || cargo build --profile dist --bin srl-sweep
mkdir -p reports/paper

if [[ ${1:-} == --report ]]; then
    for dir in reports/paper/*/; do
        [[ -f $dir/runs.csv ]] && "$bin" report "$dir"
    done
    exit 0
fi

names=("$@")
if [[ ${#names[@]} == 0 ]]; then
    for spec in sweeps/paper-*.toml; do
        names+=("$(basename "$spec" .toml | sed 's/^paper-//')")
    done
fi
for name in "${names[@]}"; do
    spec=sweeps/paper-$name.toml
    out=reports/paper/$name
    if [[ -f $out/report.md && $# == 0 ]]; then
        echo "paper: $out is done"
        continue
    fi
    start=$(date +%s)
    "$bin" run "$spec" --out "$out" --resume --quiet
    end=$(date +%s)
    printf '%s\t%s s wall\t%s cores\t%s\n' "$name" "$((end - start))" "$(nproc)" "$(date -u +%Y-%m-%dT%H:%M:%SZ)" \
        >> reports/paper/timings.txt
done
