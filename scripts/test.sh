#!/usr/bin/env bash
# The whole test suite from a fresh clone: installs what is missing, builds the release
# configuration (native code, warnings as errors) and runs every test, then runs clang-tidy
# over that build (scripts/tidy.sh; zero findings is the rule), then builds the address +
# undefined-behaviour sanitizer configuration (asan preset) and runs every test there too,
# then runs each libFuzzer target for a short fixed time (scripts/fuzz.sh,
# DYNID_CI_FUZZ_SECONDS, default 25 s each). --release-only skips clang-tidy, the sanitizer
# suite and the fuzzing (a quick local check; CI runs all four).
# Exits non-zero if anything fails.
# Usage: scripts/test.sh [--release-only]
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
case "${1:-}" in
  "") sanitizers=1 ;;
  --release-only) sanitizers=0 ;;
  *) echo "usage: scripts/test.sh [--release-only]" >&2; exit 2 ;;
esac
run_suite ci
if (( sanitizers )); then
  echo "== tidy: clang-tidy over the ci build"
  scripts/tidy.sh build/ci
  run_suite asan
  echo "== fuzz: each target ${DYNID_CI_FUZZ_SECONDS:-25} s"
  scripts/fuzz.sh "${DYNID_CI_FUZZ_SECONDS:-25}"
fi
echo "== all suites passed in $((SECONDS - start)) s"
