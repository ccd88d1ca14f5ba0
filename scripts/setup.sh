#!/usr/bin/env bash
# Everything a new machine needs for the whole test suite beyond the Rust toolchain, from the
# package registries: SLURM and munge (the cluster test, tests/slurm.rs), Chromium (the
# report.html test, tests/report_html.rs) and Python's venv (python/test.sh).
#
# Where a package cannot be installed (no root, no registry) the reason is left in
# target/setup-skipped/<part>, and the test that needs it says so and skips; without such a
# note a missing part is a test failure, never a silent pass.
set -u
cd "$(dirname "$0")/.."
mkdir -p target/setup-skipped
rm -f target/setup-skipped/*

apt_install() { # PART PACKAGE...
    local part=$1
    shift
    if [[ $(id -u) != 0 ]]; then
        echo "not root: cannot install $*" > "target/setup-skipped/$part"
        return
    fi
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@"; } \
        > "target/setup-skipped/$part.log" 2>&1; then
        echo "apt-get install $* failed: $(tail -n 3 "target/setup-skipped/$part.log" | tr '\n' ' ')" \
            > "target/setup-skipped/$part"
    fi
    rm -f "target/setup-skipped/$part.log"
}

if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null; then
    apt_install slurm slurmd slurmctld slurm-client munge
fi
if ! python3 -c 'import ensurepip, venv' 2> /dev/null; then
    apt_install python-venv python3-venv # the Python package's tests (python/test.sh)
fi
if ! command -v chromium > /dev/null; then
    apt_install chromium chromium
fi
ls target/setup-skipped/* 2> /dev/null | sed 's/^/setup: skipped, see /' || true
