#!/usr/bin/env bash
# The Python package's tests: builds the wheel with maturin (profile `wheel`: the release
# profile's code with a faster link), installs it into a fresh virtual environment and runs
# python/tests with pytest, against the `repose` command line of the same source (built here in
# the dev profile, which `cargo test` builds anyway).
#
#   scripts/python-tests.sh              # everything
#   scripts/python-tests.sh -k stepping  # pytest's arguments after the script's name
#
# REPOSE_PY_VENV: where the virtual environment goes [default: target/python-venv], made anew;
# REPOSE_PY_TOOLS: a virtual environment with maturin, reused between calls
# [default: target/python-tools].
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
venv="${REPOSE_PY_VENV:-$CARGO_TARGET_DIR/python-venv}"
tools="${REPOSE_PY_TOOLS:-$CARGO_TARGET_DIR/python-tools}"
python="${PYTHON:-python3}"

echo "== python: formatting and lints of the extension crate"
cargo fmt --manifest-path python/Cargo.toml -- --check
cargo clippy --manifest-path python/Cargo.toml --all-targets --locked -- -D warnings

echo "== python: the repose command line to compare with"
cargo build -p repose --bin repose --locked
export REPOSE_BIN="$CARGO_TARGET_DIR/debug/repose"

echo "== python: maturin build --profile wheel"
if [ ! -x "$tools/bin/maturin" ]; then
  "$python" -m venv "$tools"
  "$tools/bin/pip" install --quiet "maturin>=1.16,<1.17"
fi
rm -rf "$CARGO_TARGET_DIR/wheels"
started=$(date +%s)
"$tools/bin/maturin" build --manifest-path python/Cargo.toml --profile wheel --locked \
  --interpreter "$python" --out "$CARGO_TARGET_DIR/wheels"
echo "wheel built in $(( $(date +%s) - started )) s"

echo "== python: a fresh virtual environment with the wheel"
rm -rf "$venv"
"$python" -m venv "$venv"
"$venv/bin/pip" install --quiet "$CARGO_TARGET_DIR"/wheels/repose-*.whl pytest

echo "== python: pytest python/tests"
cd python/tests
"$venv/bin/python" -m pytest -q -p no:cacheprovider "$@"
