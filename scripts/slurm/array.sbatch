#!/usr/bin/env bash
# One task of a stablegrasp array job: shard SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT of a
# dataset command (localize, segment or run), into OUT_PREFIX_<task>. Tasks resume: a task that is
# resubmitted keeps the images it finished. See scripts/slurm/submit.sh and the README's "Slurm".
#
#   sbatch --array=0-3 scripts/slurm/array.sbatch COMMAND DATASET OUT_PREFIX [stablegrasp options]
#
# STABLEGRASP: the binary (default: stablegrasp on PATH).
#SBATCH --job-name=stablegrasp
#SBATCH --cpus-per-task=2
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail
cmd=${1:?usage: array.sbatch COMMAND DATASET OUT_PREFIX [options]}
dataset=${2:?dataset folder}
prefix=${3:?output prefix}
shift 3
: "${SLURM_ARRAY_TASK_ID:?run me as an array job: sbatch --array=0-(N-1) ...}"
# The shard comes from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (stablegrasp reads them).
exec "${STABLEGRASP:-stablegrasp}" "$cmd" --dataset "$dataset" \
  --out "${prefix}_${SLURM_ARRAY_TASK_ID}" --jobs "${SLURM_CPUS_PER_TASK:-1}" --resume "$@"
