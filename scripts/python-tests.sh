#!/usr/bin/env bash
# The Python package's tests: builds the wheel with maturin, installs it into a fresh virtual
# environment and runs python/tests with pytest, against the `repose` command line of the same
# source (built here in the dev profile, which `cargo test` builds anyway).
#
#   scripts/python-tests.sh              # everything
#   scripts/python-tests.sh -k stepping  # pytest's arguments after the script's name
#
# REPOSE_PY_VENV: where the virtual environment goes [default: target/python-venv], made anew;
# REPOSE_PY_TOOLS: a virtual environment with maturin, reused between calls
# [default: target/python-tools];
# REPOSE_PY_PROFILE: the cargo profile of the wheel [default: dev, whose dependencies, repose's
# crates among them, are built with opt-level 2: the tests' cases are tiny, and the release
# profile's link-time optimisation would take most of CI's time];
# REPOSE_BIN: the `repose` command to compare with [default: built here];
# REPOSE_PY_EXTRAS: 1 [default] installs pandas and GrainLearning 2.0.5 into the environment too,
# so that the tests of the DataFrames and of GrainLearning's own run run (they are skipped, and
# pytest's summary says so, where the registry does not answer); 0 leaves them out.
# CARGO_TARGET_DIR [default: target/]: shared with the workspace's own builds, whose
# dependencies the extension reuses.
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

if [ -z "${REPOSE_BIN:-}" ]; then
  echo "== python: the repose command line to compare with"
  cargo build -p repose --bin repose --locked
  export REPOSE_BIN="$CARGO_TARGET_DIR/debug/repose"
fi
profile="${REPOSE_PY_PROFILE:-dev}"

echo "== python: maturin build --profile $profile"
if [ ! -x "$tools/bin/maturin" ]; then
  "$python" -m venv "$tools"
  "$tools/bin/pip" install --quiet "maturin>=1.16,<1.17"
fi
rm -rf "$CARGO_TARGET_DIR/wheels"
started=$(date +%s)
"$tools/bin/maturin" build --manifest-path python/Cargo.toml --profile "$profile" --locked \
  --interpreter "$python" --out "$CARGO_TARGET_DIR/wheels"
echo "wheel built in $(( $(date +%s) - started )) s"

echo "== python: a fresh virtual environment with the wheel"
rm -rf "$venv"
"$python" -m venv "$venv"
"$venv/bin/pip" install --quiet "$CARGO_TARGET_DIR"/wheels/repose-*.whl pytest
if [ "${REPOSE_PY_EXTRAS:-1}" = 1 ]; then
  echo "== python: the optional packages the tests use (pandas, GrainLearning 2.0.5)"
  "$venv/bin/pip" install --quiet pandas "grainlearning==2.0.5" \
    || echo "pandas or GrainLearning could not be installed: their tests will be skipped"
fi

echo "== python: pytest python/tests"
cd python/tests
"$venv/bin/python" -m pytest -q -rs -p no:cacheprovider "$@"
