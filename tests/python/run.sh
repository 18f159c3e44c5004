#!/usr/bin/env bash
# The Python package (issue 14), called by .ci/run after the cargo tests: builds and installs
# it from the clone exactly as the README says (`pip install ./python`, maturin from PyPI, an
# abi3 wheel) into a temporary virtual environment, runs the README's one-liner and the pytest
# suites in python/tests against the release binary (test_ridesim.py: independent answers;
# test_hostile.py: hostile input, threads, Ctrl-C via SIGINT to a subprocess), and runs the
# example script.
set -euo pipefail
cd "$(dirname "$0")/../.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
echo "== python: install the package (maturin, PyO3 abi3) with pytest, pandas"
python3 -m venv "$work/venv"
py="$work/venv/bin/python"
"$py" -m pip install --quiet --disable-pip-version-check "pytest==8.3.4" "pandas==2.2.3"
"$py" -m pip install --quiet --disable-pip-version-check ./python
cargo build --release --locked --quiet
export RIDESIM_BIN="$PWD/${CARGO_TARGET_DIR:-target}/release/ridesim"
echo "== python: the README's one-liner"
(cd "$work" && "$py" -c "import ridesim; print(ridesim.drive(road_class='C', speed_kmh=80)['wheels']['fl']['dlc'])")
echo "== python: pytest"
(cd "$work" && "$py" -m pytest -q -p no:cacheprovider "$OLDPWD/python/tests")
echo "== python: the example script"
(cd "$work" && "$py" "$OLDPWD/python/examples/tour.py" "$work/tour")
