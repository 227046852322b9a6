#!/usr/bin/env bash
# Renders a rivermetry HTML report in headless Chromium and writes a full-page PNG screenshot.
# Usage: screenshot_report.sh REPORT.html OUT.png [WIDTH]   (needs: install_deps.sh --with-browser)
set -euo pipefail
report=$(realpath "$1"); out=$2; width=${3:-1200}
browser=$(command -v chromium || command -v chromium-browser || true)
[ -n "$browser" ] || { echo "screenshot_report: chromium not installed (bash scripts/install_deps.sh --with-browser)"; exit 1; }
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
  --disable-component-update --disable-sync --user-data-dir="$profile" --hide-scrollbars \
  --window-size="${width},6000" --screenshot="$out" "file://$report" >/dev/null 2>&1
[ -s "$out" ] || { echo "screenshot_report: no screenshot written"; exit 2; }
echo "screenshot_report: wrote $out"
