#!/usr/bin/env bash
# The main job from a fresh clone: installs what is missing, builds the release configuration
# and runs dynid's built-in default job. Extra arguments are passed to that job.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
export CCACHE_BASEDIR="$PWD" CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
export DYNID_SHARED_DIR="${DYNID_SHARED_DIR:-$(cd .. && pwd)/shared}"
cmake --preset release -DDYNID_SHARED_DIR="${DYNID_SHARED_DIR}" -DDYNID_BUILD_TESTS=OFF > /dev/null
cmake --build --preset release -j "$(nproc)" --target dynid_cli
build/release/bin/dynid --version
build/release/bin/dynid --help
