#!/usr/bin/env bash
# The Python package's tests: a fresh virtual environment, `pip install ./python[test]` from the
# package registries (maturin builds the Rust extension), then pytest.
#
#   bash python/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/python-venv
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --upgrade pip
"$venv/bin/pip" install --quiet "./python[test]"
# Run from outside the source tree, so the installed package is the one tested.
cd target
"$PWD/python-venv/bin/python" -m pytest -q ../python/tests
