#!/usr/bin/env bash
# Render a report HTML file in headless Chromium and save screenshots (a manual check, not run in CI).
#
#   tests/report/render_report.sh REPORT.html [OUT_DIR] [HEIGHT]
#
# Writes OUT_DIR/report.png (1400 px wide, HEIGHT px tall, default 5000) and, for long pages,
# OUT_DIR/report_full.png (the whole page, 1400 x 30000). Needs Debian's chromium
# (apt-get install -y chromium); exits 0 with a note when it is absent. A fresh profile folder
# and no network features: the page must render from the file alone.
set -euo pipefail
report=${1:?usage: render_report.sh REPORT.html [OUT_DIR] [HEIGHT]}
out=${2:-$(dirname "$report")}
height=${3:-5000}
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "render_report.sh: chromium not found (apt-get install -y chromium); skipped" >&2
  exit 0
fi
mkdir -p "$out"
url="file://$(realpath "$report")"
shoot() {  # $1 = PNG path, $2 = window height
  profile=$(mktemp -d)
  "$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
    --disable-component-update --disable-sync --user-data-dir="$profile" --hide-scrollbars \
    --screenshot="$1" --window-size=1400,"$2" "$url" >/dev/null 2>&1
  rm -rf "$profile"
  echo "wrote $1"
}
shoot "$out/report.png" "$height"
shoot "$out/report_full.png" 30000
