#!/usr/bin/env bash
# Independent checks of the MCAP files ridesim writes (issue 5), called by .ci/run after the cargo
# tests. Installs its readers from the registries: PyPI `mcap` + `jsonschema` + `mcap-ros2-support`
# (a CDR decoder driven by the schema text), npm `@mcap/core` (the reader Foxglove uses),
# `@mcap/nodejs`, `@mcap/support`, `@foxglove/schemas` (the official JSON Schemas, export
# `jsonschema`), `@foxglove/rosmsg` + `@foxglove/rosmsg2-serialization` (Foxglove's own ROS 2
# decoders), into a temporary folder.
set -euo pipefail
cd "$(dirname "$0")/../.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

echo "== mcap: install readers (pip mcap, jsonschema, mcap-ros2-support; npm @mcap/core, @foxglove/schemas, @foxglove/rosmsg2-serialization)"
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check "mcap==1.6.0" "jsonschema==4.26.0" \
  "mcap-ros2-support==0.6.0"
cp tests/mcap/validate.mjs "$work/"
(cd "$work" && npm init -y >/dev/null && npm install --silent --no-audit --no-fund \
  "@mcap/core@2.2.2" "@mcap/nodejs@1.0.2" "@mcap/support@1.1.0" "@foxglove/schemas@2.1.0" \
  "@foxglove/rosmsg@5.0.5" "@foxglove/rosmsg2-serialization@3.1.0")
(cd "$work" && node validate.mjs --export-schemas "$work/schemas")

echo "== mcap: record drives with the real binary"
cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-target}/release/ridesim"
"$bin" drive --class C --speed-kmh 72 --length-m 500 --mcap "$work/drive.mcap" >/dev/null
"$bin" drive --class C --speed-kmh 72 --length-m 500 --mcap "$work/drive2.mcap" >/dev/null
cmp "$work/drive.mcap" "$work/drive2.mcap"
echo "deterministic: two runs are byte-identical ($(stat -c %s "$work/drive.mcap") bytes)"
# The same drive with its signals in JSON; a decimated drive in JSON; a vehicle with nonlinear
# suspension elements (its wheels in ridesim_msgs/msg/WheelWithElements).
"$bin" drive --class C --speed-kmh 72 --length-m 500 --mcap-encoding json \
  --mcap "$work/drive-json.mcap" >/dev/null
"$bin" drive --class D --speed-kmh 50 --length-m 300 --record-rate-hz 200 --scene-rate-hz 30 \
  --mcap-encoding json --mcap "$work/decimated.mcap" >/dev/null
"$bin" drive --vehicle sedan-nonlinear --class D --speed-kmh 50 --length-m 300 \
  --mcap "$work/nonlinear.mcap" >/dev/null
all=("$work/drive.mcap" "$work/drive-json.mcap" "$work/decimated.mcap" "$work/nonlinear.mcap")

echo "== mcap: ridesim inspect"
for f in "${all[@]}"; do "$bin" inspect "$f" | tail -n 1; done

echo "== mcap: Python mcap reader (validate_crcs), mcap-ros2-support, jsonschema against @foxglove/schemas and ridesim's"
"$work/venv/bin/python" tests/mcap/validate.py --foxglove-schemas "$work/schemas" \
  --ridesim-schemas crates/record/schemas "${all[@]}"

echo "== mcap: default rates from first principles (Python mcap reader)"
# 500 m at 72 km/h = 25 s: signal topics at 200 Hz (25 * 200 + 1), /tf at 50 Hz (25 * 50 + 1);
# 300 m at 50 km/h = 21.6 s at --record-rate-hz 200 --scene-rate-hz 30 (21.6 * 30 + 1).
"$work/venv/bin/python" - "$work/drive.mcap" "$work/decimated.mcap" <<'PY'
import sys
from collections import Counter
from mcap.reader import make_reader
def counts(path):
    with open(path, "rb") as f:
        return Counter(ch.topic for _, ch, _ in make_reader(f).iter_messages())
c = counts(sys.argv[1])
want = {"/tf": 25 * 50 + 1, "/body": 25 * 200 + 1, **{f"/wheel/{w}": 25 * 200 + 1 for w in ("fl", "fr", "rl", "rr")}}
assert all(c[t] == n for t, n in want.items()), (dict(c), want)
d = counts(sys.argv[2])
assert d["/body"] == round(21.6 * 200) + 1 and d["/tf"] == round(21.6 * 30) + 1, dict(d)
print(f"default rates: OK ({c['/body']} /body, {c['/tf']} /tf in 25 s)")
PY

echo "== mcap: @mcap/core McapIndexedReader (as Foxglove opens files)"
(cd "$work" && node validate.mjs "${all[@]}")
(cd "$work" && node validate.mjs --same "$work/drive.mcap" "$work/drive-json.mcap")

echo "mcap: 4 files passed, CDR = JSON, 0 failed"
