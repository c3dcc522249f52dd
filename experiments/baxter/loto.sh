#!/usr/bin/env bash
# Leave-one-trajectory-out evaluation of a training configuration on the Baxter files. For each
# of the N files (the test file): train on the other N-1, of which one whole trajectory (the
# next file in name order) is the validation set that early stopping and restore_best look at,
# then evaluate the model on the test file, which training never saw in any form. Windows of one
# trajectory overlap their neighbours, so this is the honest figure; the shuffle-split
# validation of nid.toml flatters.
#
#   experiments/baxter/loto.sh [CONFIG] [OUT_DIR] [--set key=value ...]
# Environment: DYNID (the dynid program, default build/release/bin/dynid), DYNID_BAXTER_DIR
# (the recordings, default ../shared/datasets/baxter/train), LOTO_FILES (how many test files,
# default all), LOTO_FOLD_DATA (optional: a folder with one subfolder per test file holding
# that fold's copies of all the recordings, e.g. with τ_RBD from parameters identified without
# the test file; see esid_identified.sh).
# Writes OUT_DIR/<file>/ (model, metrics, history, eval.json) and OUT_DIR/loto.csv
# (file,mae_mean,r2_global,epochs,best_epoch,mae_<joint>...), and prints the table and the
# mean over files.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
config=${1:-$here/nid.toml}
out=${2:-$root/runs/loto}
shift $(( $# >= 2 ? 2 : $# )) || true
dynid=${DYNID:-$root/build/release/bin/dynid}
data=${DYNID_BAXTER_DIR:-$root/../shared/datasets/baxter/train}
mapfile -t files < <(cd "$data" && ls -1 *_ang_vel_torq.csv | sort)
n=${#files[@]}
(( n >= 3 )) || { echo "loto.sh: need at least 3 recordings in $data, found $n" >&2; exit 1; }
count=${LOTO_FILES:-$n}
mkdir -p "$out"
for (( i = 0; i < count; i++ )); do
  test_file=${files[i]}
  val_file=${files[(i + 1) % n]}
  list=""
  for f in "${files[@]}"; do
    [[ "$f" == "$test_file" ]] && continue
    list+="${list:+, }\"$f\""
  done
  dir="$out/$test_file"
  fold_data=$data
  if [[ -n "${LOTO_FOLD_DATA:-}" ]]; then
    fold_data="$LOTO_FOLD_DATA/$test_file"
    [[ -d "$fold_data" ]] || { echo "loto.sh: no fold data folder $fold_data" >&2; exit 1; }
  fi
  if [[ ! -f "$dir/eval.json" ]]; then  # finished folds are kept: rerunning resumes the sweep
    "$dynid" train --config "$config" --quiet --out "$dir" \
      --set data.dir="$fold_data" --set "data.files=[$list]" --set split.kind=trajectory \
      --set "split.validation_files=[\"$val_file\"]" "$@" > "$dir.log" 2>&1 ||
      { echo "loto.sh: training without $test_file failed; see $dir.log" >&2; exit 1; }
    "$dynid" eval --model "$dir/model.h5" --data "$fold_data/$test_file" --on-bad-row skip \
      --json > "$dir/eval.json.tmp"
    mv "$dir/eval.json.tmp" "$dir/eval.json"
  fi
done
python3 - "$out" "${files[@]:0:count}" <<'PY'
import json, os, statistics, sys
out, files = sys.argv[1], sys.argv[2:]
rows = []
for f in files:
    e = json.load(open(os.path.join(out, f, "eval.json")))
    m = json.load(open(os.path.join(out, f, "metrics.json")))
    rows.append((f, e, m))
joints = [o.replace("torq_", "") for o in rows[0][1]["outputs"]]
with open(os.path.join(out, "loto.csv.tmp"), "w") as csv:
    csv.write("file,mae_mean,r2_global,epochs,best_epoch," + ",".join("mae_" + j for j in joints) + "\n")
    for f, e, m in rows:
        csv.write(f"{f},{e['mae_mean']:.6f},{e['r2_global']:.6f},{m['epochs']},{m['best_epoch']},"
                  + ",".join(f"{v:.6f}" for v in e["mae"]) + "\n")
os.replace(os.path.join(out, "loto.csv.tmp"), os.path.join(out, "loto.csv"))
for f, e, m in rows:
    print(f"{f:<48} MAE {e['mae_mean']:.4f} Nm  r2 {e['r2_global']:.4f}  epochs {m['epochs']}")
mae = [e["mae_mean"] for _, e, _ in rows]
per_joint = [statistics.mean(e["mae"][j] for _, e, _ in rows) for j in range(len(joints))]
print("per joint (mean over test files): " + ", ".join(f"{j} {v:.3f}" for j, v in zip(joints, per_joint)))
print(f"leave-one-trajectory-out mean-joint MAE: {statistics.mean(mae):.4f} Nm "
      f"(min {min(mae):.4f}, max {max(mae):.4f}, {len(mae)} test files)")
PY
