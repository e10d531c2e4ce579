#!/bin/bash
# A helisim batch as a Slurm array job: task I of N runs `helisim batch PLAN --shard I/N` into one directory on
# storage every node sees; `helisim batch merge DIR` afterwards builds the one manifest (docs/datasets.md).
#
#   sbatch --array=0-3 deploy/slurm/batch_array.sh PLAN.toml /shared/batches/study
#   sbatch --dependency=afterany:JOBID --wrap "helisim batch merge /shared/batches/study"
#
# Each task runs HELISIM_JOBS runs at a time (default: the CPUs Slurm gave it). HELISIM points at the helisim command
# (default: helisim on PATH). A task that is requeued or run again resumes: complete runs are skipped.
#SBATCH --job-name=helisim-batch
#SBATCH --cpus-per-task=2
#SBATCH --output=helisim-batch-%A_%a.out
set -euo pipefail
plan=${1:?usage: batch_array.sh PLAN.toml DIR}
dir=${2:?usage: batch_array.sh PLAN.toml DIR}
: "${SLURM_ARRAY_TASK_ID:?not in a Slurm array job (sbatch --array=0-N)}"
tasks=${SLURM_ARRAY_TASK_COUNT:-$((SLURM_ARRAY_TASK_MAX - SLURM_ARRAY_TASK_MIN + 1))}
shard=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
jobs=${HELISIM_JOBS:-${SLURM_CPUS_PER_TASK:-1}}
exec "${HELISIM:-helisim}" batch "$plan" --out "$dir" --shard "$shard/$tasks" --jobs "$jobs" --resume --no-progress
