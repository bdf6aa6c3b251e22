#!/usr/bin/env bash
# Submits a dataset command as a Slurm array of N shards and a merge job that runs once every
# shard has succeeded; prints both job ids.
#
#   scripts/slurm/submit.sh N COMMAND DATASET OUT [stablegrasp options]
#
# Shard folders: OUT.shards/part_<i>; the merged result: OUT. Watch with `squeue -u $USER`
# (or `sacct -j JOB` where accounting runs); a failed shard leaves the merge pending
# (DependencyNeverSatisfied): resubmit that shard alone with
#   sbatch --array=<i> --export=NONE scripts/slurm/array.sbatch COMMAND DATASET OUT.shards/part ...
# (array.sbatch resumes), then merge by hand: stablegrasp merge OUT.shards/part_* --out OUT.
# Extra sbatch options: SBATCH_OPTIONS (e.g. "--partition=cpu --time=02:00:00").
set -euo pipefail
n=${1:?usage: submit.sh N COMMAND DATASET OUT [options]}
cmd=${2:?command: localize, segment or run}
dataset=$(cd "${3:?dataset}" && pwd)
out=${4:?output folder}
shift 4
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
mkdir -p "$out.shards"
out=$(cd "$(dirname "$out")" && pwd)/$(basename "$out")
bin=${STABLEGRASP:-$(command -v stablegrasp || true)}
[[ -x $bin ]] || { echo "submit: set STABLEGRASP to the stablegrasp binary" >&2; exit 2; }
export STABLEGRASP=$bin
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_OPTIONS:-} --array=0-$((n - 1)) --chdir="$out.shards" \
  "$here/array.sbatch" "$cmd" "$dataset" "$out.shards/part" "$@")
shards=()
for ((i = 0; i < n; i++)); do shards+=("$out.shards/part_$i"); done
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTIONS:-} --dependency=afterok:"$array" --chdir="$out.shards" \
  --job-name=stablegrasp-merge --output="$out.shards/slurm-merge-%j.out" \
  --wrap="$bin merge ${shards[*]} --out $out")
echo "array $array ($n shards of $cmd), merge $merge -> $out"
