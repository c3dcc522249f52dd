# Sourced by benchmarks/compare_peers.sh and compare_runtime_peers.sh: from the source tree's
# root, sets bench to BUILD/benchmarks/NAME (BUILD: the script's first argument, default
# build/release) and stops when that benchmark is not built.
# Usage: source "$(dirname "$0")/peer_common.sh" NAME "$@"
cd "$(dirname "${BASH_SOURCE[0]}")/.."
build=${2:-build/release}
bench="$build/benchmarks/$1"
[[ -x "$bench" ]] || { echo "no $bench: build the benchmarks first" >&2; exit 1; }
