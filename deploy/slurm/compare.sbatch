#!/usr/bin/env bash
# One shard of a ridesim sweep, as a task of a Slurm job array. Submit it with
# deploy/slurm/submit.sh, which also submits deploy/slurm/merge.sbatch to run after every task
# has succeeded; docs/cluster.md explains sizing.
#
# Usage (what submit.sh runs):
#   sbatch --array=0-(N-1) compare.sbatch WORK_DIR [ridesim compare flags...]
# Task K writes WORK_DIR/shards/shard-K-of-N.json: its runs of the sweep, the sweep's settings
# and digests (`ridesim compare --shard auto` reads K and N from SLURM_ARRAY_TASK_ID and
# SLURM_ARRAY_TASK_COUNT). The binary is $RIDESIM if set, else `ridesim` on PATH.
#
# Resources of one shard: ridesim runs one drive per thread and a drive's memory is small
# (about 10 MB for a 2 km road, the report's rows about 8 kB per run), so a shard needs little
# memory. The defaults below suit the paper's sweep at 100x its size over 64 tasks (about
# 270000 runs: 4200 runs per task, about 10 min on 2 cores); change them on the sbatch command
# line (command-line options override these lines) or with SBATCH_* environment variables.
#SBATCH --job-name=ridesim-shard
#SBATCH --cpus-per-task=2
#SBATCH --mem-per-cpu=512M
#SBATCH --time=01:00:00
#SBATCH --output=%x-%A_%a.out
set -euo pipefail

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "compare.sbatch: not an array task (submit with --array=0-(N-1), or use submit.sh)" >&2
  exit 2
fi
if [ "$#" -lt 1 ]; then
  echo "compare.sbatch: missing WORK_DIR (the shared folder for shards and the report)" >&2
  exit 2
fi
work="$1"
shift
ridesim="${RIDESIM:-ridesim}"
mkdir -p "$work/shards"
# --force: a requeued task replaces its own earlier shard file (shard files are written
# atomically, so a killed task leaves either a whole file or none).
exec "$ridesim" compare "$@" \
  --shard auto \
  --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --quiet \
  --force \
  --out "$work/shards/shard-${SLURM_ARRAY_TASK_ID}-of-${SLURM_ARRAY_TASK_COUNT}.json"
