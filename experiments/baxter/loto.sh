#!/usr/bin/env bash
# Leave-one-trajectory-out evaluation of a training configuration on the Baxter files: for each
# training file, train on the other eleven (validation = the held-out file, so early stopping
# sees a trajectory the model has not trained on) and report the held-out file's mean-joint MAE.
# Windows of one trajectory overlap their neighbours, so this is the honest figure; the
# shuffle-split validation of nid.toml flatters.
#
#   experiments/baxter/loto.sh [CONFIG] [OUT_DIR] [--set key=value ...]
# Writes OUT_DIR/<file>/ (model, metrics, history) and OUT_DIR/loto.csv
# (file,mae_mean,r2_global,epochs) and prints the mean over files.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
config=${1:-$here/nid.toml}
out=${2:-$root/runs/loto}
shift $(( $# >= 2 ? 2 : $# )) || true
dynid=${DYNID:-$root/build/release/bin/dynid}
data=${DYNID_BAXTER_DIR:-$root/../shared/datasets/baxter/train}
mkdir -p "$out"
echo "file,mae_mean,r2_global,epochs" > "$out/loto.csv.tmp"
for f in "$data"/*_ang_vel_torq.csv; do
  name=$(basename "$f")
  "$dynid" train --config "$config" --quiet --out "$out/$name" \
    --set data.dir="$data" --set split.kind=trajectory \
    --set "split.validation_files=[\"$name\"]" "$@" > "$out/$name.log"
  python3 - "$out/$name/metrics.json" "$name" >> "$out/loto.csv.tmp" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]},{m['val_mae_mean']:.6f},{m['val_r2_global']:.6f},{m['epochs']}")
PY
done
mv "$out/loto.csv.tmp" "$out/loto.csv"
python3 - "$out/loto.csv" <<'PY'
import csv, sys, statistics
rows = list(csv.DictReader(open(sys.argv[1])))
for r in rows:
    print(f"{r['file']:<50} MAE {float(r['mae_mean']):.4f} Nm  r2 {float(r['r2_global']):.4f}")
m = [float(r["mae_mean"]) for r in rows]
print(f"leave-one-trajectory-out mean-joint MAE: {statistics.mean(m):.4f} Nm "
      f"(min {min(m):.4f}, max {max(m):.4f}, {len(m)} files)")
PY
