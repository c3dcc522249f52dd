#!/usr/bin/env bash
# The main job from a fresh clone: installs what is missing, builds the release configuration
# and trains the Baxter study's NID model (experiments/baxter/nid.toml: BRNN, 64 GRU units per
# direction, 200 epochs) on the recordings in ../shared/datasets/baxter/train, then evaluates it.
# Writes runs/nid/{model.h5,metrics.json,history.csv}. Extra arguments go to `dynid train`
# (e.g. --set training.epochs=20, --set data.dir=PATH; --force to replace an earlier runs/nid).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
export CCACHE_BASEDIR="$PWD" CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
shared="${DYNID_SHARED_DIR:-$(cd .. && pwd)/shared}"
cmake --preset release -DDYNID_SHARED_DIR="${shared}" -DDYNID_BUILD_TESTS=OFF -DDYNID_BUILD_BENCHMARKS=OFF > /dev/null
cmake --build --preset release -j "$(nproc)" --target dynid_cli
dynid=build/release/bin/dynid
"$dynid" --version
data="${shared}/datasets/baxter/train"
"$dynid" train --config experiments/baxter/nid.toml --set data.dir="${data}" --out runs/nid "$@"
"$dynid" eval --model runs/nid/model.h5 --data "${data}" --on-bad-row skip
