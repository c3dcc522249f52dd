#!/usr/bin/env bash
# Downloads the public Baxter inverse-dynamics recordings (left arm, 7 joints) of
#   EduardoRosLab/Baxter_Dynamic_Model (GitHub), folder Dataset/
# into DEST:
#   DEST/train/  the 12 training trajectories  (Dataset/Training/*.csv)
#   DEST/test/   the held-out test trajectories (Dataset/Test/*.csv)
#   DEST/readme.txt  the repository's own description of the files
# The files are not part of dynid (no licence is stated for them): fetch them yourself.
#
# Usage: datasets/fetch_baxter.sh DEST [REF]
#   REF: branch, tag or commit of the repository (default: HEAD, the default branch).
# Needs git (preferred: sparse checkout of Dataset/ only) or curl + tar (whole archive).
set -euo pipefail

REPO="EduardoRosLab/Baxter_Dynamic_Model"
if [[ $# -lt 1 || "$1" == "-h" || "$1" == "--help" ]]; then
  sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'
  exit $(( $# < 1 ? 2 : 0 ))
fi
DEST="$1"
REF="${2:-HEAD}"

mkdir -p "$DEST"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

if command -v git > /dev/null; then
  echo "fetching ${REPO} Dataset/ (git sparse checkout, ref ${REF})"
  git clone --quiet --filter=blob:none --no-checkout "https://github.com/${REPO}.git" "$WORK/repo"
  git -C "$WORK/repo" sparse-checkout set --no-cone /Dataset/
  git -C "$WORK/repo" checkout --quiet "$REF"
  SRC="$WORK/repo/Dataset"
elif command -v curl > /dev/null && command -v tar > /dev/null; then
  echo "fetching ${REPO} archive (curl, ref ${REF})"
  curl -fsSL "https://github.com/${REPO}/archive/${REF}.tar.gz" -o "$WORK/repo.tar.gz"
  mkdir -p "$WORK/x"
  tar -xzf "$WORK/repo.tar.gz" -C "$WORK/x"
  SRC="$(find "$WORK/x" -mindepth 2 -maxdepth 2 -type d -name Dataset | head -n 1)"
else
  echo "error: needs git, or curl and tar" >&2
  exit 1
fi

if [[ ! -d "$SRC/Training" ]]; then
  echo "error: ${REPO} has no Dataset/Training folder at ref ${REF}" >&2
  exit 1
fi
mkdir -p "$DEST/train" "$DEST/test"
cp "$SRC"/Training/*.csv "$DEST/train/"
if [[ -d "$SRC/Test" ]]; then cp "$SRC"/Test/*.csv "$DEST/test/"; fi
if [[ -f "$SRC/readme.txt" ]]; then cp "$SRC/readme.txt" "$DEST/"; fi

# Git LFS pointers instead of data would be ~130-byte text files starting with "version".
if grep -l '^version https://git-lfs' "$DEST"/train/*.csv > /dev/null 2>&1; then
  echo "warning: some files are Git LFS pointers; run 'git lfs pull' in a full clone" >&2
fi
echo "train: $(ls "$DEST/train" | wc -l) files, test: $(ls "$DEST/test" | wc -l) files in $DEST"
echo "check: dynid data info --on-bad-row=skip $DEST/train"
