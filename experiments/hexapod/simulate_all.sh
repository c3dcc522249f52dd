#!/usr/bin/env bash
# All nine datasets of the hexapod study's Table 3, simulated: runs/leg/<preset>/.
# Usage: experiments/hexapod/simulate_all.sh [DYNID_BINARY]
set -euo pipefail
cd "$(dirname "$0")/../.."
dynid=${1:-build/ci/bin/dynid}
for preset in vanilla halved_t weight_t weight_f loosen_t rubber_t rubber_f rubber_ft collision; do
  "$dynid" simulate hexapod_leg --config experiments/hexapod/simulate.toml --set "preset=$preset" \
    --quiet --out "runs/leg/$preset"
done
