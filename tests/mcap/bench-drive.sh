#!/usr/bin/env bash
# Whole-drive cost of recording (issue 5): a 10 km drive at 72 km/h, 1 kHz, without --mcap,
# with it at the default rates (signals 200 Hz), with every step (--record-rate-hz full) and at
# 100 Hz. Prints wall/CPU time, max RSS and file size.
# Not run by CI. Usage: tests/mcap/bench-drive.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-target}/release/ridesim"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
drive=(drive --class C --speed-kmh 72 --length-m 10000)
echo "cores: $(nproc)"
run() {
  local label=$1; shift
  /usr/bin/time -f "$label: %e s wall, %U s user, %M KB max RSS" "$bin" "${drive[@]}" "$@" >/dev/null
}
run "no --mcap"
run "--mcap (default rates)" --mcap "$out/default.mcap"
echo "  file: $(stat -c %s "$out/default.mcap") bytes, $("$bin" inspect "$out/default.mcap" | grep '^messages')"
run "--mcap --record-rate-hz full" --mcap "$out/full.mcap" --record-rate-hz full
echo "  file: $(stat -c %s "$out/full.mcap") bytes, $("$bin" inspect "$out/full.mcap" | grep '^messages')"
run "--mcap --record-rate-hz 100" --mcap "$out/dec.mcap" --record-rate-hz 100
echo "  file: $(stat -c %s "$out/dec.mcap") bytes"
