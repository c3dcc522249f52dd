#!/usr/bin/env bash
# The whole test suite from a fresh clone: installs what is missing, builds the release
# configuration (native code, warnings as errors) and runs every test. With --asan it also
# builds the address + undefined-behaviour sanitizer configuration and runs every test there
# (about 4x the build time on 2 cores). Exits non-zero if anything fails.
# Usage: scripts/test.sh [--asan]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh

jobs=$(nproc)
export CCACHE_BASEDIR="$PWD" CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
# Tests read ../shared (datasets, robot models, reference data) unless told otherwise.
export DYNID_SHARED_DIR="${DYNID_SHARED_DIR:-$(cd .. && pwd)/shared}"

run_suite() {
  local preset=$1
  echo "== ${preset}: configure and build"
  cmake --preset "${preset}" -DDYNID_SHARED_DIR="${DYNID_SHARED_DIR}" > /dev/null
  cmake --build --preset "${preset}" -j "${jobs}"
  echo "== ${preset}: tests"
  ctest --preset "${preset}" -j "${jobs}" --timeout 900
}

start=$SECONDS
run_suite ci
if [[ "${1:-}" == "--asan" ]]; then
  run_suite asan
fi
echo "== all suites passed in $((SECONDS - start)) s"
