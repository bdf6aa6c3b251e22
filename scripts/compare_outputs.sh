#!/usr/bin/env bash
# Nothing changes for users: each of two stablegrasp binaries generates three datasets
# (separated, touching, 720p tilted), then runs `run` and `localize` (budget off) and `segment` on
# the first binary's copy; every output file is compared, timings aside
# (scripts/compare_outputs.py). Run it before merging a change that must keep the outputs.
# Usage: scripts/compare_outputs.sh OLD_BINARY NEW_BINARY [WORK_DIR]; exit 1 on a difference.
set -euo pipefail
old=$1 new=$2
work=${3:-$(mktemp -d)}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
sets=(separated touching tilted)
for tag in old new; do
  bin=$old; [[ $tag == new ]] && bin=$new
  d=$work/$tag
  rm -rf "$d" && mkdir -p "$d"
  "$bin" generate --out "$d/data/separated" --scenes 6 --seed 9101 >/dev/null 2>&1
  "$bin" generate --out "$d/data/touching" --scenes 6 --seed 9102 --clutter 1 >/dev/null 2>&1
  "$bin" generate --out "$d/data/tilted" --scenes 4 --seed 9103 --camera 1280x720 --tilt 30 \
    >/dev/null 2>&1
  for set in "${sets[@]}"; do
    data=$work/old/data/$set
    "$bin" run --dataset "$data" --out "$d/out/run-$set" --time-budget-ms 0 --no-figures \
      --jobs 2 >/dev/null 2>&1 || true
    "$bin" localize --dataset "$data" --out "$d/out/localize-$set" --time-budget-ms 0 \
      --jobs 2 >/dev/null 2>&1 || true
    "$bin" segment --dataset "$data" --out "$d/out/segment-$set" --jobs 2 >/dev/null 2>&1 || true
  done
  echo "compare_outputs: $tag done ($bin)"
done
python3 "$here/compare_outputs.py" "$work/old" "$work/new"
