#!/usr/bin/env bash
# Independent checks of the MCAP files ridesim writes (issue 5), called by .ci/run after the cargo
# tests. Installs its readers from the registries: PyPI `mcap` + `jsonschema`, npm `@mcap/core`
# (the reader Foxglove uses), `@mcap/nodejs`, `@mcap/support` and `@foxglove/schemas` (the
# official JSON Schemas, export `jsonschema`), into a temporary folder.
set -euo pipefail
cd "$(dirname "$0")/../.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

echo "== mcap: install readers (pip mcap, jsonschema; npm @mcap/core, @foxglove/schemas)"
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check "mcap==1.6.0" "jsonschema==4.26.0"
cp tests/mcap/validate.mjs "$work/"
(cd "$work" && npm init -y >/dev/null && npm install --silent --no-audit --no-fund \
  "@mcap/core@2.2.2" "@mcap/nodejs@1.0.2" "@mcap/support@1.1.0" "@foxglove/schemas@2.1.0")
(cd "$work" && node validate.mjs --export-schemas "$work/schemas")

echo "== mcap: record drives with the real binary"
cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-target}/release/ridesim"
"$bin" drive --class C --speed-kmh 72 --length-m 500 --mcap "$work/drive.mcap" >/dev/null
"$bin" drive --class C --speed-kmh 72 --length-m 500 --mcap "$work/drive2.mcap" >/dev/null
cmp "$work/drive.mcap" "$work/drive2.mcap"
echo "deterministic: two runs are byte-identical ($(stat -c %s "$work/drive.mcap") bytes)"
"$bin" drive --class D --speed-kmh 50 --length-m 300 --record-rate-hz 200 --scene-rate-hz 30 \
  --mcap "$work/decimated.mcap" >/dev/null

echo "== mcap: ridesim inspect"
"$bin" inspect "$work/drive.mcap" | tail -n 1
"$bin" inspect "$work/decimated.mcap" | tail -n 1

echo "== mcap: Python mcap reader (validate_crcs) + jsonschema against @foxglove/schemas"
"$work/venv/bin/python" tests/mcap/validate.py --foxglove-schemas "$work/schemas" \
  "$work/drive.mcap" "$work/decimated.mcap"

echo "== mcap: @mcap/core McapIndexedReader (as Foxglove opens files)"
(cd "$work" && node validate.mjs "$work/drive.mcap" "$work/decimated.mcap")

echo "mcap: 2 passed, 0 failed"
