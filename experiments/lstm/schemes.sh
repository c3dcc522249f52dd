#!/usr/bin/env bash
# The LSTM study's comparison: six schemes (1-3 LSTM layers of 100 or 200 units in total),
# each with a fully connected layer of 25 and of 50 units, for each input set, trained with
# experiments/lstm/lstm.toml; tabulates validation RMSE (per joint mean, in the outputs' units)
# and training time.
#   experiments/lstm/schemes.sh [OUT_DIR] [--set key=value ...]
# Environment: DYNID (default build/release/bin/dynid); INPUT_SETS (default
# "ang_left_*,vel_left_*;ang_left_*": sets separated by ';', columns by ','; a q̈ set needs
# acceleration columns in the files).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${1:-$root/runs/lstm_schemes}
shift $(( $# >= 1 ? 1 : 0 )) || true
dynid=${DYNID:-$root/build/release/bin/dynid}
IFS=';' read -r -a input_sets <<< "${INPUT_SETS:-ang_left_*,vel_left_*;ang_left_*}"
schemes=("[100]" "[66, 34]" "[58, 28, 14]" "[200]" "[133, 67]" "[114, 57, 29]")
mkdir -p "$out"
echo "scheme,units,fc,inputs,val_rmse_mean,val_mae_mean,epochs,wall_seconds" > "$out/schemes.csv.tmp"
for (( s = 0; s < ${#schemes[@]}; s++ )); do
  for fc in 25 50; do
    for inputs in "${input_sets[@]}"; do
      list=$(sed 's/[^,][^,]*/"&"/g' <<< "$inputs")
      tag="s$((s + 1))_fc${fc}_$(tr -c 'a-z0-9' '_' <<< "$inputs" | sed 's/_*$//')"
      "$dynid" train --config "$here/lstm.toml" --quiet --out "$out/$tag" \
        --set "model.units=${schemes[s]}" --set "model.hidden=[$fc]" \
        --set "data.inputs=[$list]" "$@" > "$out/$tag.log" 2>&1 ||
        { echo "schemes.sh: $tag failed; see $out/$tag.log" >&2; exit 1; }
      python3 - "$out/$tag/metrics.json" "$((s + 1))" "${schemes[s]}" "$fc" "$inputs" \
        >> "$out/schemes.csv.tmp" <<'PY'
import json, statistics, sys
m = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]},\"{sys.argv[3]}\",{sys.argv[4]},\"{sys.argv[5]}\","
      f"{statistics.mean(m['val_rmse']):.6f},{m['val_mae_mean']:.6f},{m['epochs']},"
      f"{m['wall_seconds']:.1f}")
PY
    done
  done
done
mv "$out/schemes.csv.tmp" "$out/schemes.csv"
column -s, -t < "$out/schemes.csv"
