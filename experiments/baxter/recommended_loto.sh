#!/usr/bin/env bash
# Leave-one-trajectory-out of the recommended route: for each recording (the test file), run
# recommended.sh on the other N-1 (identification and training see nothing of the test file),
# then `dynid eval` the model on the raw test file, which has only q, q̇ and τ columns.
#
#   experiments/baxter/recommended_loto.sh [OUT_DIR] [--set key=value ...]
# Environment: DYNID, DYNID_SHARED_DIR as for recommended.sh; DYNID_BAXTER_DIR (the
# recordings, default $DYNID_SHARED_DIR/datasets/baxter/train); LOTO_FILES (how many folds).
# Writes OUT_DIR/<file>/ (recommended.sh's outputs and eval.json) and OUT_DIR/loto.csv
# (file,mae_mean,r2_global,mae_<joint>...); reruns skip finished folds.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${1:-$root/runs/recommended_loto}
shift $(( $# >= 1 ? 1 : 0 )) || true
dynid=${DYNID:-$root/build/release/bin/dynid}
export DYNID DYNID_SHARED_DIR=${DYNID_SHARED_DIR:-$root/../shared}
data=${DYNID_BAXTER_DIR:-$DYNID_SHARED_DIR/datasets/baxter/train}
mapfile -t files < <(cd "$data" && ls -1 *.csv | sort)
count=${LOTO_FILES:-${#files[@]}}
mkdir -p "$out"
for (( i = 0; i < count; i++ )); do
  test_file=${files[i]}
  fold="$out/$test_file"
  [[ -f "$fold/eval.json" ]] && continue
  rm -rf "$fold" && mkdir -p "$fold/train"
  for f in "${files[@]}"; do
    [[ "$f" == "$test_file" ]] || ln -s "$data/$f" "$fold/train/$f"
  done
  DYNID=$dynid "$here/recommended.sh" "$fold/train" "$fold" --quiet "$@"
  "$dynid" eval --json --on-bad-row skip --model "$fold/model.h5" --data "$data/$test_file" \
    > "$fold/eval.json.tmp"
  mv "$fold/eval.json.tmp" "$fold/eval.json"
done
/usr/bin/env python3 - "$out" "${files[@]:0:$count}" <<'PY'
import json, sys, os
out, files = sys.argv[1], sys.argv[2:]
rows, means = [], []
for f in files:
    e = json.load(open(os.path.join(out, f, "eval.json")))
    rows.append([f, e["mae_mean"], e["r2_global"]] + e["mae"])
    means.append(e["mae_mean"])
    joints = [o.replace("torq_", "") for o in e["outputs"]]
with open(os.path.join(out, "loto.csv.tmp"), "w") as c:
    c.write("file,mae_mean,r2_global," + ",".join("mae_" + j for j in joints) + "\n")
    for r in rows:
        c.write(",".join([r[0]] + ["%.6g" % v for v in r[1:]]) + "\n")
os.replace(os.path.join(out, "loto.csv.tmp"), os.path.join(out, "loto.csv"))
for r in rows:
    print("%-50s %.4f" % (r[0], r[1]))
print("mean of %d folds: %.4f Nm" % (len(means), sum(means) / len(means)))
PY
