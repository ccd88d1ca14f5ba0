#!/usr/bin/env bash
# The reference grid experiment (paper map, 1 000 + 1 000 trainings of 150 episodes, the greedy
# evaluation after every episode) in srl and in numba, side by side on this machine: A B A B A B,
# medians of the whole-process wall times. The numba side (benches/numba_grid.py) is written
# from docs/method.md alone. numba and numpy are installed into target/numba-venv from PyPI on first use.
#
#   bash scripts/bench-numba.sh            # 3 rounds
#   ROUNDS=5 bash scripts/bench-numba.sh
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${ROUNDS:-3}
venv=target/numba-venv
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import numba' 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet numba numpy
fi
cargo build --profile dist --quiet --bin srl-sweep
bin=target/dist/srl-sweep
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
now() { date +%s.%N; }
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
"$venv/bin/python" benches/numba_grid.py 20 2 > /dev/null   # compile and cache outside the timing
: > "$work/srl_train" ; : > "$work/srl_full" ; : > "$work/numba"
for r in $(seq "$rounds"); do
    t0=$(now); "$bin" run sweeps/paper-grid.toml --out "$work/a$r" --quiet --no-report; t1=$(now)
    awk "BEGIN {print $t1 - $t0}" >> "$work/srl_train"
    t0=$(now); "$venv/bin/python" benches/numba_grid.py 1000 2 > "$work/numba_out"; t1=$(now)
    awk "BEGIN {print $t1 - $t0}" >> "$work/numba"
    t0=$(now); "$bin" run sweeps/paper-grid.toml --out "$work/b$r" --quiet; t1=$(now)
    awk "BEGIN {print $t1 - $t0}" >> "$work/srl_full"
done
srl_train=$(median < "$work/srl_train")
srl_full=$(median < "$work/srl_full")
numba=$(median < "$work/numba")
cat "$work/numba_out"
printf 'median wall over %d rounds (whole process):\n' "$rounds"
printf '  srl, trainings and CSV (--no-report): %.3f s\n' "$srl_train"
printf '  srl, with the report:                 %.3f s\n' "$srl_full"
printf '  numba, 2 processes:                   %.3f s\n' "$numba"
awk "BEGIN {printf \"  numba / srl: %.1fx (trainings), %.1fx (with the report)\\n\", $numba / $srl_train, $numba / $srl_full}"
