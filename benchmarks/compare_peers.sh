#!/usr/bin/env bash
# Runs dynid's BRNN training-step benchmark and its PyTorch peer one after the other on this
# machine and prints the throughput ratio (best thread count of each side).
# Usage: benchmarks/compare_peers.sh [build dir, default build/release]
# Needs DYNID_WITH_PEER=1 scripts/install-deps.sh (python3-torch, libopenblas0-pthread).
set -euo pipefail
source "$(dirname "$0")/peer_common.sh" dynid_train_benchmark "$@"
json=$(mktemp)
trap 'rm -f "$json"' EXIT
"$bench" --benchmark_filter='BM_BrnnTrainingStep|BM_BrnnInference' \
  --benchmark_out="$json" --benchmark_out_format=json
# PyTorch at its best on this machine: 1 and 2 intra-op threads, with OpenBLAS's own threads
# (its default) and with OPENBLAS_NUM_THREADS=1 (faster here: no oversubscription).
peer_default=$(/usr/bin/python3 benchmarks/brnn_train_peer_torch.py 1 2 | tee /dev/stderr |
  sed -n 's/^best windows\/s //p')
peer_single=$(OPENBLAS_NUM_THREADS=1 /usr/bin/python3 benchmarks/brnn_train_peer_torch.py 1 2 |
  tee /dev/stderr | sed -n 's/^best windows\/s //p')
peer=$(/usr/bin/python3 -c "print(max($peer_default, $peer_single))")
/usr/bin/python3 - "$json" "$peer" <<'PY'
import json, sys
runs = json.load(open(sys.argv[1]))["benchmarks"]
ours = max(r["items_per_second"] for r in runs if r["name"].startswith("BM_BrnnTrainingStep"))
peer = float(sys.argv[2])
print(f"dynid {ours:.0f} windows/s, PyTorch {peer:.0f} windows/s: {ours / peer:.1f}x")
PY
