#!/usr/bin/env bash
# The Python package's tests: a fresh virtual environment, `pip install ./python[test]` from the
# package registries (maturin builds the Rust extension), then pytest.
#
#   bash python/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/python-venv
if ! python3 -c 'import ensurepip, venv' 2> /dev/null; then
    if [[ -f target/setup-skipped/python-venv ]]; then
        echo "SKIPPED: Python's venv could not be installed: $(cat target/setup-skipped/python-venv)"
        exit 0
    fi
    echo "python3 has no venv module: run scripts/setup.sh first (README, Setup)" >&2
    exit 1
fi
# A world outside srl's sources (examples/chain_walk.rs), whose outputs srl.load must read too.
cargo build --release --quiet --example chain_walk
export SRL_CHAIN_WALK="$PWD/target/release/examples/chain_walk"
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --upgrade pip
"$venv/bin/pip" install --quiet "./python[test]"
# Run from outside the source tree, so the installed package is the one tested.
cd target
"$PWD/python-venv/bin/python" -m pytest -q ../python/tests
