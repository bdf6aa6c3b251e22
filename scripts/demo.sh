#!/usr/bin/env bash
# Set-up (packages + build), then the main job on the built-in default product: a 3-finger grasp on
# the bottle closure, with its JSON and figures, and the paper's Table I.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${BUILD_DIR:-$here/build}
out=${OUT_DIR:-$here/out}
"$here/scripts/setup.sh" "$build"
mkdir -p "$out"
sg="$build/pipeline/stablegrasp"
"$sg" plan --product closure --fingers 3 --seed 1 --out "$out/grasp.json" --figure "$out/top.png" \
  --wrench-figure "$out/wrench.png"
echo
"$sg" table1
