#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang + -fsanitize=fuzzer,address,undefined) and runs
# each for SECONDS (default 600), one after the other under nice, from the seed corpus
# (written by dynid_fuzz_seeds from ../shared and small dynid-written files) plus the corpus
# kept from earlier runs in build/fuzz/corpus/. A crash, a leak, a hang (> 10 s on one input)
# or more than 2 GB of memory fails the run; the input is saved in build/fuzz/artifacts/.
# Prints, per target: executions, coverage (cov, ft) and corpus size.
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]   (targets: text_reader config model_file hdf5_data)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
targets=("$@")
if ((${#targets[@]} == 0)); then targets=(text_reader config model_file hdf5_data); fi
export DYNID_SHARED_DIR="${DYNID_SHARED_DIR:-$(cd .. && pwd)/shared}"
build=build/fuzz

cmake -S . -B "${build}" -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DDYNID_FUZZ=ON \
  -DDYNID_NATIVE=OFF > /dev/null
cmake --build "${build}" -j "$(nproc)"
rm -rf "${build}/seeds"
"${build}/fuzz/dynid_fuzz_seeds" "${build}/seeds" "${DYNID_SHARED_DIR}" "${PWD}"

# HDF5's own leak on a failed metadata checksum is suppressed (cmake/lsan.supp), nothing else.
export LSAN_OPTIONS="suppressions=${PWD}/cmake/lsan.supp:print_suppressions=0${LSAN_OPTIONS:+:${LSAN_OPTIONS}}"
failed=0
for t in "${targets[@]}"; do
  mkdir -p "${build}/corpus/${t}" "${build}/artifacts/${t}"
  log="${build}/${t}.log"
  echo "== fuzz ${t}: ${seconds} s"
  # The seeds come second: new inputs go to the first folder only.
  if nice -n 10 "${build}/fuzz/${t}_fuzz" -max_total_time="${seconds}" -timeout=10 \
      -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
      -artifact_prefix="${build}/artifacts/${t}/" \
      "${build}/corpus/${t}" "${build}/seeds/${t}" > "${log}" 2>&1; then
    done_line=$(grep -E '^#[0-9]+[[:space:]]+DONE' "${log}" | tail -1)
    files=$(find "${build}/corpus/${t}" -type f | wc -l)
    bytes=$(du -sb "${build}/corpus/${t}" | cut -f1)
    echo "${t}: ${done_line}; corpus ${files} files, ${bytes} bytes"
  else
    failed=1
    echo "${t}: FAILED (log ${log}; input in ${build}/artifacts/${t}/)"
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "${log}" | head -5 || true
  fi
done
exit "${failed}"
