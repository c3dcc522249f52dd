#!/usr/bin/env bash
# Installs every Debian 12 package dynid builds, tests and benchmarks with.
# Idempotent: packages already present are skipped; apt-get runs only when something is missing.
set -euo pipefail

# Build and library dependencies (found by CMake with find_package / pkg-config).
BUILD_PKGS=(
  build-essential cmake ninja-build pkg-config ccache git
  libeigen3-dev libceres-dev libnlopt-dev libnlopt-cxx-dev libsuitesparse-dev
  libhdf5-dev libcli11-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  liburdfdom-dev liburdfdom-headers-dev
  libtomlplusplus-dev nlohmann-json3-dev
  libmujoco-dev
  clang-format clang-tidy
)
# The libFuzzer targets (fuzz/, scripts/fuzz.sh, the third stage of scripts/test.sh): clang
# and its runtime libraries (libFuzzer, ASan, UBSan).
FUZZ_PKGS=(clang-14 libclang-rt-14-dev)
# Reference tools for tests and the peer benchmark (Debian's python, not a pyenv one);
# matplotlib draws the report figures (share/dynid_plot.py).
TOOL_PKGS=(python3 python3-numpy python3-scipy python3-h5py python3-matplotlib)
# The Slurm backend of dynid sweep, and the one-node cluster its tests start
# (scripts/slurm-local.sh).
CLUSTER_PKGS=(slurm-wlm munge)
PEER_PKGS=(python3-torch libopenblas0-pthread)

want=("${BUILD_PKGS[@]}" "${FUZZ_PKGS[@]}" "${TOOL_PKGS[@]}" "${CLUSTER_PKGS[@]}")
if [[ "${DYNID_WITH_PEER:-0}" == "1" ]]; then want+=("${PEER_PKGS[@]}"); fi

missing=()
for p in "${want[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#want[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
