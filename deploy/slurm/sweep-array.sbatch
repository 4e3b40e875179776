#!/usr/bin/env bash
# One task of a sharded ecoswarm sweep: array task I of N flies shard I/N (shards are numbered
# from 0, like Slurm's array indices), on as many threads as the task has CPUs.
#
# Submitted by `submit-sweep`, which sets, in the environment:
#   ECOSWARM  the ecoswarm binary     SWEEP  the sweep file     OUT  the sweep's output folder
# Each task writes OUT/shard-I/ (its results.csv and sweep.json); rerunning a task resumes it.
#SBATCH --job-name=ecoswarm-sweep
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${ECOSWARM:?}" "${SWEEP:?}" "${OUT:?}" "${SLURM_ARRAY_TASK_ID:?not an array task}" "${SLURM_ARRAY_TASK_COUNT:?}"
shard="${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}"
exec "$ECOSWARM" sweep "$SWEEP" --shard "$shard" --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "$OUT/shard-${SLURM_ARRAY_TASK_ID}" --quiet
