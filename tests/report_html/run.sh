#!/usr/bin/env bash
# report.html rendered by headless Chromium (issue 14 item 3), called by .ci/run after the cargo
# tests: every figure of the page is drawn with a non-zero size and nothing comes from the
# network. Installs Debian's chromium if /usr/bin/chromium is missing (CI runs as root).
set -euo pipefail
cd "$(dirname "$0")/../.."
if [ ! -x /usr/bin/chromium ]; then
  echo "== report_html: install chromium"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-target}/release/ridesim"
"$bin" compare --models paper,realistic --classes B,C --speeds-kmh 80 --seeds 1,2 \
  --length-m 300 --out "$work/report" 2>/dev/null
browse() {
  timeout 120 /usr/bin/chromium --headless --no-sandbox --disable-gpu --disable-quic \
    --no-first-run --disable-background-networking --disable-component-update --disable-sync \
    --user-data-dir="$(mktemp -d -p "$work")" --virtual-time-budget=5000 "$@" 2>/dev/null
}
browse --dump-dom "file://$work/report/report.html" >"$work/dom.html"
browse --window-size=1200,2400 --screenshot="$work/page.png" "file://$work/report/report.html" >/dev/null
python3 tests/report_html/check_dom.py "$work/report/report.html" "$work/dom.html" "$work/page.png"
if [ -n "${REPORT_HTML_KEEP:-}" ]; then
  cp "$work/page.png" "$REPORT_HTML_KEEP"
  echo "== report_html: screenshot in $REPORT_HTML_KEEP"
fi
