#!/usr/bin/env bash
# clang-tidy (the checks of .clang-tidy) over the library, the program and their headers.
# Zero findings is the rule: scripts/test.sh runs this after the release suite and fails on any.
#
# It reads the compile database of an already configured build (default build/ci, which
# scripts/test.sh builds first) and runs one clang-tidy per unity batch: a batch parses Eigen,
# Ceres and the rest once for its four sources, which makes the whole tree about four times
# cheaper than one run per source (the tidy preset, for editors and single files). Sources left
# out of the batches (src/ident/excitation.cpp) are checked on their own. Findings in included
# sources and headers are reported by HeaderFilterRegex, each once.
#
# Usage: scripts/tidy.sh [BUILD_DIR]     (DYNID_TIDY_JOBS: parallel runs, default nproc;
#        DYNID_TIDY_ONLY: a regex on the unit paths, e.g. 'dynid_(ad|nn)\.dir|src/ident/', to
#        check some modules only while working on them)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/ci}
db="${build}/compile_commands.json"
if [[ ! -f "${db}" ]]; then
  echo "tidy: ${db} not found: configure ${build} first (cmake --preset ci)" >&2
  exit 2
fi
tidy=$(command -v clang-tidy || true)
if [[ -z "${tidy}" ]]; then
  echo "tidy: clang-tidy not found (scripts/install-deps.sh installs it)" >&2
  exit 2
fi

# The translation units of the module libraries and of the program: unity batches, and the
# sources compiled alone. Tests and benchmarks are not checked (GoogleTest's macros).
mapfile -t units < <(python3 - "${db}" "${PWD}" <<'EOF'
import json, os, sys
db, root = sys.argv[1], sys.argv[2]
seen = set()
for entry in json.load(open(db)):
    f = os.path.normpath(os.path.join(entry["directory"], entry["file"]))
    rel = os.path.relpath(f, root)
    out = entry.get("output", "")
    library = "/CMakeFiles/dynid_" in f and "/Unity/" in f and "_tests.dir" not in f \
        and "_benchmark.dir" not in f
    alone = (rel.startswith("src/") or rel.startswith("apps/")) and rel.endswith(".cpp")
    if (library or alone) and f not in seen:
        seen.add(f)
        print(f)
EOF
)
if [[ -n "${DYNID_TIDY_ONLY:-}" ]]; then
  mapfile -t units < <(printf '%s\n' "${units[@]}" | grep -E "${DYNID_TIDY_ONLY}" || true)
fi
if (( ${#units[@]} == 0 )); then
  echo "tidy: no library sources in ${db}" >&2
  exit 2
fi
jobs=${DYNID_TIDY_JOBS:-$(nproc)}
log=$(mktemp -d)
trap 'rm -rf "${log}"' EXIT
echo "== tidy: ${#units[@]} translation units, ${jobs} at a time"
start=$SECONDS
# GCC-only warning flags in the database mean nothing to clang: not a finding. A unity batch
# #includes its sources: bugprone-suspicious-include would flag every batch.
# A run that fails without a finding (a crash, a source clang cannot parse) fails the check.
printf '%s\n' "${units[@]}" | xargs -P "${jobs}" -I{} sh -c \
  'out="$4/$(echo "$3" | md5sum | cut -c1-16)"
   "$1" -p "$2" --quiet --extra-arg=-Wno-unknown-warning-option --checks=-bugprone-suspicious-include \
     "$3" > "${out}.txt" 2> "${out}.err"
   rc=$?
   if [ "${rc}" -ne 0 ] && ! grep -qE "^[^ ]+:[0-9]+:[0-9]+: (warning|error):" "${out}.txt"; then
     echo "tidy: clang-tidy exited with ${rc} on $3:"; tail -5 "${out}.err"; echo x > "${out}.failed"
   fi
   exit 0' \
  _ "${tidy}" "${build}" {} "${log}"
if compgen -G "${log}/*.failed" > /dev/null; then
  echo "== tidy: clang-tidy failed (above)" >&2
  exit 1
fi
# One line per finding (a header seen by several batches reports it in each).
findings=$(cat "${log}"/*.txt | grep -E '^[^ ]+:[0-9]+:[0-9]+: (warning|error):' | sort -u || true)
count=$(printf '%s' "${findings}" | grep -c . || true)
if (( count > 0 )); then
  printf '%s\n' "${findings}"
  echo "== tidy: ${count} findings in $((SECONDS - start)) s (zero is the rule; see .clang-tidy)" >&2
  printf '%s\n' "${findings}" | sed -E 's/.*\[([^]]+)\]$/\1/' | sort | uniq -c | sort -rn >&2
  exit 1
fi
echo "== tidy: no findings in $((SECONDS - start)) s"
