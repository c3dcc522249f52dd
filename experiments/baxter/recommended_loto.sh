#!/usr/bin/env bash
# Leave-one-trajectory-out of the recommended route: for each recording (the test file), run
# recommended.sh on the other N-1 (identification and training see nothing of the test file),
# then `dynid eval` the model on the raw test file, which has only q, q̇ and τ columns.
#
#   experiments/baxter/recommended_loto.sh [OUT_DIR] [--set key=value ...]
# Environment: DYNID, DYNID_SHARED_DIR as for recommended.sh; DYNID_BAXTER_DIR (the
# recordings, default $DYNID_SHARED_DIR/datasets/baxter/train); LOTO_FILES (how many folds);
# ENSEMBLE (K > 1: recommended.sh --seeds K, and the K models evaluated together with
# --combine mean and --combine shrink as well); SHRINK_OUTSIDE=1 (also evaluate with
# --shrink-outside: the residual shrunk where the test file leaves the training inputs' range);
# SHRINK_FAR=1 (also evaluate with --shrink-far: the residual shrunk where the test rows are far
# from every training row).
# Writes OUT_DIR/<file>/ (recommended.sh's outputs, eval.json of the seed-1 model and, for an
# ensemble, eval_mean.json and eval_shrink.json; eval_outside.json, eval_far.json) and
# OUT_DIR/loto.csv (file,mae_mean,r2_global,mae_<joint>...; loto_mean.csv, loto_shrink.csv for
# an ensemble, loto_outside.csv with SHRINK_OUTSIDE=1, loto_far.csv with SHRINK_FAR=1);
# reruns skip finished folds.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${1:-$root/runs/recommended_loto}
shift $(( $# >= 1 ? 1 : 0 )) || true
dynid=${DYNID:-$root/build/release/bin/dynid}
export DYNID DYNID_SHARED_DIR=${DYNID_SHARED_DIR:-$root/../shared}
data=${DYNID_BAXTER_DIR:-$DYNID_SHARED_DIR/datasets/baxter/train}
[[ -d "$data" ]] || { echo "recommended_loto.sh: no folder $data" >&2; exit 1; }
data=$(cd "$data" && pwd)  # the fold folders link to it
mapfile -t files < <(cd "$data" && ls -1 *.csv 2>/dev/null | sort)
(( ${#files[@]} >= 3 )) || { echo "recommended_loto.sh: need at least 3 recordings in $data" >&2; exit 1; }
count=${LOTO_FILES:-${#files[@]}}
ensemble=${ENSEMBLE:-1}
outside=${SHRINK_OUTSIDE:-0}
far=${SHRINK_FAR:-0}
mkdir -p "$out"
# eval_shrunk FOLD TEST NAME FLAG: the fold's models (every seed) on the test file with FLAG,
# into FOLD/eval_NAME.json.
eval_shrunk() {
  local members=(--model "$1/model.h5")
  for (( k = 2; k <= ensemble; k++ )); do members+=(--model "$1/seed_$k/model.h5"); done
  "$dynid" eval --json --on-bad-row skip "${members[@]}" "$4" --data "$data/$2" \
    > "$1/eval_$3.json.tmp"
  mv "$1/eval_$3.json.tmp" "$1/eval_$3.json"
}
for (( i = 0; i < count; i++ )); do
  test_file=${files[i]}
  fold="$out/$test_file"
  # A fold is done when it has every evaluation this run asks for (a rerun with a larger
  # ENSEMBLE redoes folds made with another one).
  if [[ -f "$fold/eval.json" && ( $ensemble == 1 || ( -f "$fold/eval_shrink.json" &&
        -f "$fold/seed_$ensemble/model.h5" && ! -d "$fold/seed_$((ensemble + 1))" ) ) ]]; then
    # A finished fold: the evaluations it lacks only.
    if [[ $outside == 1 && ! -f "$fold/eval_outside.json" ]]; then
      eval_shrunk "$fold" "$test_file" outside --shrink-outside
    fi
    if [[ $far == 1 && ! -f "$fold/eval_far.json" ]]; then
      eval_shrunk "$fold" "$test_file" far --shrink-far
    fi
    continue
  fi
  rm -rf "$fold" && mkdir -p "$fold/train"
  for f in "${files[@]}"; do
    [[ "$f" == "$test_file" ]] || ln -s "$data/$f" "$fold/train/$f"
  done
  DYNID=$dynid "$here/recommended.sh" "$fold/train" "$fold" --seeds "$ensemble" --quiet "$@"
  if (( ensemble > 1 )); then
    members=(--model "$fold/model.h5")
    for (( k = 2; k <= ensemble; k++ )); do members+=(--model "$fold/seed_$k/model.h5"); done
    for combine in mean shrink; do
      "$dynid" eval --json --on-bad-row skip "${members[@]}" --combine $combine \
        --data "$data/$test_file" > "$fold/eval_$combine.json"
    done
  fi
  if [[ $outside == 1 ]]; then eval_shrunk "$fold" "$test_file" outside --shrink-outside; fi
  if [[ $far == 1 ]]; then eval_shrunk "$fold" "$test_file" far --shrink-far; fi
  "$dynid" eval --json --on-bad-row skip --model "$fold/model.h5" --data "$data/$test_file" \
    > "$fold/eval.json.tmp"
  mv "$fold/eval.json.tmp" "$fold/eval.json"  # last: marks the fold done
done
/usr/bin/env python3 - "$out" "$ensemble" "$outside" "$far" "${files[@]:0:$count}" <<'PY'
import json, sys, os
out, ensemble, outside, far = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1", sys.argv[4] == "1"
files = sys.argv[5:]
variants = [("", "eval.json")] + ([("_mean", "eval_mean.json"), ("_shrink", "eval_shrink.json")]
                                  if ensemble > 1 else [])
if outside:
    variants.append(("_outside", "eval_outside.json"))
if far:
    variants.append(("_far", "eval_far.json"))
for suffix, name in variants:
    rows = []
    for f in files:
        e = json.load(open(os.path.join(out, f, name)))
        joints = [o.replace("torq_", "") for o in e["outputs"]]
        rows.append([f, e["mae_mean"], e["r2_global"]] + e["mae"])  # null r2: nan below
    path = os.path.join(out, "loto%s.csv" % suffix)
    with open(path + ".tmp", "w") as c:
        c.write("file,mae_mean,r2_global," + ",".join("mae_" + j for j in joints) + "\n")
        for r in rows:
            c.write(",".join([r[0]] + ["nan" if v is None else "%.6g" % v for v in r[1:]]) + "\n")
    os.replace(path + ".tmp", path)
    print("%s:" % (name[:-5]))
    for r in rows:
        print("  %-50s %.4f" % (r[0], r[1]))
    print("  mean of %d folds: %.4f Nm" % (len(rows), sum(r[1] for r in rows) / len(rows)))
PY
