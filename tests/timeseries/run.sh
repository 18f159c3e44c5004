#!/usr/bin/env bash
# `ridesim drive --timeseries` read by pandas (issue 9), called by .ci/run after the cargo tests.
# Installs pandas from PyPI into a temporary virtual environment.
set -euo pipefail
cd "$(dirname "$0")/../.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
echo "== timeseries: install pandas"
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check "pandas==2.2.3"
cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-target}/release/ridesim"
"$bin" drive --class C --speed-kmh 80 --length-m 500 \
  --timeseries "$work/t.csv" --summary-json "$work/s.json" >/dev/null
"$work/venv/bin/python" tests/timeseries/check_pandas.py "$work/t.csv" "$work/s.json"
