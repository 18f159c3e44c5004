#!/usr/bin/env bash
# The merge of a sharded ridesim sweep: after every task of the compare.sbatch array has
# succeeded (submit.sh submits it with --dependency=afterok:<array job>), checks that the shard
# files make one whole sweep and writes WORK_DIR/report, the same report a single
# `ridesim compare` of the whole sweep writes (docs/cluster.md).
#
# Usage (what submit.sh runs):
#   sbatch --dependency=afterok:JOB --kill-on-invalid-dep=yes merge.sbatch WORK_DIR
# The merge runs no simulation: one core for a few seconds per 10^4 runs, and memory for every
# run (about 11 kB each: 4 GB holds about 350 000 runs; raise --mem for larger sweeps).
#SBATCH --job-name=ridesim-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --output=%x-%j.out
set -euo pipefail

if [ "$#" -ne 1 ]; then
  echo "merge.sbatch: usage: merge.sbatch WORK_DIR" >&2
  exit 2
fi
work="$1"
ridesim="${RIDESIM:-ridesim}"
shopt -s nullglob
shards=("$work"/shards/shard-*.json)
if [ "${#shards[@]}" -eq 0 ]; then
  echo "merge.sbatch: no shard files in $work/shards" >&2
  exit 2
fi
exec "$ridesim" compare merge "${shards[@]}" --quiet --out "$work/report"
