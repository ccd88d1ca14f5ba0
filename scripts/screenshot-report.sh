#!/usr/bin/env bash
# Renders a sweep's report.html in headless Chromium and saves a full-page screenshot, so that
# anyone can look at the page as a reader's browser shows it.
#
#   bash scripts/screenshot-report.sh reports/epsilon [OUT.png]
set -euo pipefail
dir=${1:?usage: screenshot-report.sh SWEEP_DIR [OUT.png]}
out=${2:-$dir/report.png}
page=$(cd "$dir" && pwd)/report.html
[[ -f $page ]] || { echo "no report.html in $dir" >&2; exit 2; }
command -v chromium > /dev/null || { echo "chromium is not installed (bash scripts/setup.sh)" >&2; exit 2; }
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1280,6000 \
    --screenshot="$out" "file://$page" 2> /dev/null
echo "$out"
