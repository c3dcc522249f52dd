#!/usr/bin/env bash
# The recommended route for new motions (recommended.toml): identify the arm with the physically
# consistent solver on the recordings in TRAIN_DIR, then train an ESID BRNN with that rigid-body
# model inside it ([physics]). Leaves OUT_DIR/model.h5, which runs on recordings that hold only
# the q, q̇ and τ columns:
#   dynid eval --model OUT_DIR/model.h5 --data FILES
#
#   experiments/baxter/recommended.sh TRAIN_DIR OUT_DIR [robot options] [training options]
# Robot options (defaults: Baxter's left arm, the released recordings' columns):
#   --urdf FILE       URDF of the robot ($DYNID_SHARED_DIR/robots/baxter/baxter.urdf)
#   --base LINK --tip LINK               the chain (left_arm_mount, left_hand)
#   --q PATTERN --qd PATTERN --tau PATTERN  columns, {joint} = URDF joint name
#                                        (ang_{joint}, vel_{joint}, torq_{joint})
#   --springs J1,J2   joints with a passive spring k·q (left_s1 with the default URDF; none
#                     with another)
#   --spring-choice yes|no  yes (default): the identification chooses between --springs and a
#                     spring at every joint, keeping the set whose least-squares fit predicts
#                     each TRAIN_DIR file best from the others (spring_joints_choices); no:
#                     --springs as given
#   --filter-hz LIST  q̈ low-pass cut-offs [Hz] (0 = none) to choose among on TRAIN_DIR: the
#                     identification keeps the one whose least-squares fit leaves the smallest
#                     residual (filter_hz_choices), and the model's [physics] uses it
#                     (default 0,2.5,5,7.5,10,15,20; one value fixes it; each below Nyquist)
#   --kinematics-delay LIST  how much later [s] the q, q̇ columns may be recorded than the
#                     torques: the identification keeps the delay whose least-squares fit (at
#                     the chosen cut-off) leaves the smallest residual (kinematics_delay_choices)
#                     and [physics] reads the kinematics that much later
#                     (default -0.01,-0.005,0,0.005,0.01,0.015,0.02; 0 = aligned)
#   --seeds N         train N models (training.seed 1..N; seed 1 in OUT_DIR, the others in
#                     OUT_DIR/seed_<k>) for an ensemble: dynid eval --model … --model …
#                     [--combine shrink] combines them and reports their spread
# Training options are passed to `dynid train` (e.g. --set training.epochs=10, --quiet).
# Environment: DYNID (the dynid program, default build/release/bin/dynid), DYNID_SHARED_DIR
# (default ../shared).
# Writes OUT_DIR/params.json, identify.json (with the filter_hz, kinematics_delay and springs used),
# identified.urdf (the identification) and the training run (model.h5, metrics.json, history.csv).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
usage() { sed -n '2,36p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
(( $# >= 2 )) || usage
[[ -d "$1" ]] || { echo "recommended.sh: TRAIN_DIR '$1' is not a folder" >&2; exit 2; }
train=$(cd "$1" && pwd)
mkdir -p "$2"
out=$(cd "$2" && pwd)
shift 2
dynid=${DYNID:-$root/build/release/bin/dynid}
export DYNID_SHARED_DIR=${DYNID_SHARED_DIR:-$root/../shared}
urdf="$DYNID_SHARED_DIR/robots/baxter/baxter.urdf"
base=left_arm_mount tip=left_hand q='ang_{joint}' qd='vel_{joint}' tau='torq_{joint}'
springs=default spring_choice=yes seeds=1 filters=0,2.5,5,7.5,10,15,20 delays=-0.01,-0.005,0,0.005,0.01,0.015,0.02
rest=()
while (( $# > 0 )); do
  case "$1" in
    --urdf|--base|--tip|--q|--qd|--tau|--springs|--spring-choice|--seeds|--filter-hz|--kinematics-delay)
      (( $# >= 2 )) || { echo "recommended.sh: $1 needs a value" >&2; exit 2; }
      case "$1" in
        --urdf)
          [[ -f "$2" ]] || { echo "recommended.sh: --urdf '$2' is not a file" >&2; exit 2; }
          urdf=$(cd "$(dirname "$2")" && pwd)/$(basename "$2") ;;
        --base) base=$2 ;; --tip) tip=$2 ;; --q) q=$2 ;; --qd) qd=$2 ;; --tau) tau=$2 ;;
        --springs) springs=$2 ;; --seeds) seeds=$2 ;; --filter-hz) filters=$2 ;;
        --kinematics-delay) delays=$2 ;; --spring-choice) spring_choice=$2 ;;
      esac
      shift 2 ;;
    -h|--help) usage ;;
    *) rest+=("$1"); shift ;;
  esac
done
[[ "$seeds" =~ ^[1-9][0-9]*$ ]] || { echo "recommended.sh: --seeds needs a positive integer" >&2; exit 2; }
if [[ "$springs" == default ]]; then
  # Baxter's s1 spring when the URDF is Baxter's (by robot name, whatever the path).
  grep -q '<robot[^>]*name="baxter"' "$urdf" && springs=left_s1 || springs=
fi
spring_list=""
IFS=',' read -ra spring_array <<< "$springs"
for s in "${spring_array[@]}"; do spring_list+="${spring_list:+, }\"$s\""; done
case "$spring_choice" in
  yes) given=${springs//,/ }
       spring_set="model.spring_joints_choices=[\"${given:-none}\", \"all\"]" ;;
  no) spring_set="model.spring_joints=[$spring_list]" ;;  # (set twice: harmless)
  *) echo "recommended.sh: --spring-choice needs yes or no" >&2; exit 2 ;;
esac
glob() { echo "${1//\{joint\}/*}"; }
[[ "$filters" =~ ^[0-9.]+(,[0-9.]+)*$ ]] ||
  { echo "recommended.sh: --filter-hz needs a comma-separated list of cut-offs in Hz" >&2; exit 2; }
if [[ "$filters" == *,* ]]; then
  filter_set="data.filter_hz_choices=[${filters//,/, }]"
else
  filter_set="data.filter_hz=$filters"
fi
[[ "$delays" =~ ^-?[0-9.]+(,-?[0-9.]+)*$ ]] ||
  { echo "recommended.sh: --kinematics-delay needs a comma-separated list of delays in s" >&2; exit 2; }
if [[ "$delays" == *,* ]]; then
  delay_set="data.kinematics_delay_choices=[${delays//,/, }]"
else
  delay_set="data.kinematics_delay=$delays"
fi

"$dynid" identify --config "$here/identify.toml" --json --set data.dir="$train" \
  --set 'data.files=["*"]' --set 'solver.method="consistent"' \
  --set model.urdf="$urdf" --set "model.base=\"$base\"" --set "model.tip=\"$tip\"" \
  --set "model.spring_joints=[$spring_list]" --set "$spring_set" \
  --set "data.q=\"$q\"" --set "data.qd=\"$qd\"" --set "data.tau=\"$tau\"" --set "$filter_set" --set "$delay_set" \
  --set output.params="$out/params.json" --set output.urdf="$out/identified.urdf" \
  > "$out/identify.json" 2> "$out/identify.log" ||
  { echo "recommended.sh: the identification failed; see $out/identify.log" >&2; exit 1; }
# The cut-off and delay the identification used (chosen or fixed): the model computes τ_RBD
# with them.
chosen() {
  /usr/bin/env python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])' \
    "$out/identify.json" "$1"
}
filter_hz=$(chosen filter_hz)
kinematics_delay=$(chosen kinematics_delay)
for (( k = 1; k <= seeds; k++ )); do
  run=$out
  (( k == 1 )) || run=$out/seed_$k
  "$dynid" train --config "$here/recommended.toml" --set data.dir="$train" \
    --set "data.inputs=[\"$(glob "$q")\", \"$(glob "$qd")\"]" --set "data.outputs=[\"$(glob "$tau")\"]" \
    --set physics.urdf="$urdf" --set "physics.base=\"$base\"" --set "physics.tip=\"$tip\"" \
    --set "physics.q=\"$q\"" --set "physics.qd=\"$qd\"" --set "physics.tau=\"$tau\"" \
    --set training.seed=$k --set physics.filter_hz="$filter_hz" \
    --set physics.kinematics_delay="$kinematics_delay" \
    --set physics.parameters="$out/params.json" --out "$run" --force "${rest[@]}"
done
