#!/usr/bin/env bash
# Set-up (packages + build), then the main job on the built-in default dataset: `stablegrasp demo`
# generates three 640x480 conveyor scans (fixed seed, four products each), calibrates the camera
# from each scan's tag image, finds, identifies and poses the products, plans a verified,
# accessible 3-finger grasp on each and prints the summary table.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${BUILD_DIR:-$here/build}
out=${OUT_DIR:-$here/out}
"$here/scripts/setup.sh" "$build"
mkdir -p "$out"
"$build/pipeline/stablegrasp" demo --out "$out/demo"
