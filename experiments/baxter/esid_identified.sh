#!/usr/bin/env bash
# ESID leave-one-trajectory-out with a rigid-body model identified without the test file: for
# each of the N recordings, identify the arm (experiments/baxter/identify.toml: base inertial
# parameters, friction, offsets, the s1 spring) on the other N-1, compute τ_RBD of all N files
# with those parameters (`dynid rbd --params`, q̈ from 10 Hz-filtered velocities as in the
# identification), then run loto.sh's fold for that test file on these files with
# model.configuration = "esid". Nothing of the test file enters the identification or the
# training.
#
#   experiments/baxter/esid_identified.sh [OUT_DIR] [--set key=value ...]
# Environment: DYNID, DYNID_BAXTER_DIR, DYNID_SHARED_DIR (folder with robots/baxter/baxter.urdf,
# default ../shared), LOTO_FILES as for loto.sh.
# Writes OUT_DIR/folds/<file>/ (params.json, identify.json, the N files with tau_rbd_* columns)
# and loto.sh's outputs in OUT_DIR.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${1:-$root/runs/esid_identified}
shift $(( $# >= 1 ? 1 : 0 )) || true
dynid=${DYNID:-$root/build/release/bin/dynid}
data=${DYNID_BAXTER_DIR:-$root/../shared/datasets/baxter/train}
export DYNID_SHARED_DIR=${DYNID_SHARED_DIR:-$root/../shared}
urdf="$DYNID_SHARED_DIR/robots/baxter/baxter.urdf"
mapfile -t files < <(cd "$data" && ls -1 *_ang_vel_torq.csv | sort)
count=${LOTO_FILES:-${#files[@]}}
mkdir -p "$out/folds"
for (( i = 0; i < count; i++ )); do
  test_file=${files[i]}
  fold="$out/folds/$test_file"
  [[ -f "$fold/done" ]] && continue  # rerunning resumes
  rm -rf "$fold" && mkdir -p "$fold"
  "$dynid" identify --config "$here/identify.toml" --json --set data.dir="$data" \
    --set "data.exclude=[\"$test_file\"]" --set output.params="$fold/params.json" \
    --set output.urdf="$fold/identified.urdf" > "$fold/identify.json" 2> "$fold/identify.log" ||
    { echo "esid_identified.sh: identification without $test_file failed; see $fold/identify.log" >&2; exit 1; }
  "$dynid" rbd --urdf "$urdf" --params "$fold/params.json" --data "$data" --out "$fold" \
    --filter-hz 10 --on-bad-row skip > "$fold/rbd.log" 2>&1 ||
    { echo "esid_identified.sh: dynid rbd for the fold of $test_file failed; see $fold/rbd.log" >&2; exit 1; }
  touch "$fold/done"
done
LOTO_FOLD_DATA="$out/folds" exec "$here/loto.sh" "$here/nid.toml" "$out" \
  --set 'model.configuration="esid"' "$@"
