#!/usr/bin/env bash
# Merges the shards of a sweep once every array task has succeeded (submitted by `submit-sweep`
# with --dependency=afterok on the array): OUT/shard-*/ into OUT/merged/results.csv. `merge`
# refuses shards of another sweep file or ecoswarm version, and missing runs.
#SBATCH --job-name=ecoswarm-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${ECOSWARM:?}" "${OUT:?}" "${SHARDS:?}"
shards=()
for ((i = 0; i < SHARDS; i++)); do shards+=("$OUT/shard-$i"); done
exec "$ECOSWARM" merge "$OUT/merged" "${shards[@]}"
