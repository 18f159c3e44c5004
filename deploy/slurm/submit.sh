#!/usr/bin/env bash
# Submits a ridesim sweep to Slurm: a job array of N shards (compare.sbatch) and a merge job
# (merge.sbatch) that starts once every shard has succeeded and is cancelled if one fails.
#
#   deploy/slurm/submit.sh --shards N --work DIR [--wait] [-- SBATCH_OPTION...] -- COMPARE_FLAG...
#
#   --shards N   number of array tasks (shards of the sweep), 1..=100000 (docs/cluster.md: sizing)
#   --work DIR   a folder on the cluster's shared file system: DIR/shards/ gets the shard files,
#                DIR/report/ the merged report, DIR/logs/ the jobs' output; made if missing
#   --wait       return when the merge job has ended, with its exit status (sbatch --wait)
#   --sbatch OPT extra option for both sbatch calls (repeatable), e.g. --sbatch --partition=short
#   -- FLAGS     the sweep, exactly as for `ridesim compare` (without --out and --shard)
#
# The binary is $RIDESIM if set, else `ridesim` on PATH of the compute nodes. Prints the two
# job ids. Example (the paper's default sweep, 16 shards):
#   deploy/slurm/submit.sh --shards 16 --work /scratch/$USER/paper -- --seeds 1,2,3
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
shards=""
work=""
wait_flag=()
extra=()
while [ "$#" -gt 0 ]; do
  case "$1" in
    --shards) shards="${2:-}"; shift 2 ;;
    --work) work="${2:-}"; shift 2 ;;
    --wait) wait_flag=(--wait); shift ;;
    --sbatch) extra+=("${2:-}"); shift 2 ;;
    --) shift; break ;;
    *) echo "submit.sh: unknown option '$1' (see the header of $0)" >&2; exit 2 ;;
  esac
done
case "$shards" in
  '' | *[!0-9]* | 0*) echo "submit.sh: --shards must be a whole number >= 1, got '$shards'" >&2; exit 2 ;;
esac
if [ "$shards" -gt 100000 ]; then
  echo "submit.sh: --shards at most 100000, got $shards" >&2
  exit 2
fi
if [ -z "$work" ]; then
  echo "submit.sh: --work DIR is required (a folder on the shared file system)" >&2
  exit 2
fi
for a in "$@"; do
  case "$a" in
    --out | --out=* | --shard | --shard=*)
      echo "submit.sh: '$a' is set by the scripts; give only the sweep's flags after --" >&2
      exit 2 ;;
  esac
done
mkdir -p "$work/shards" "$work/logs"
work="$(cd "$work" && pwd)"
if [ -e "$work/report" ]; then
  echo "submit.sh: $work/report already exists; choose a new --work folder or remove it" >&2
  exit 2
fi
array_id=$(sbatch --parsable "${extra[@]}" --array="0-$((shards - 1))" \
  --output="$work/logs/shard-%a.out" "$here/compare.sbatch" "$work" "$@")
array_id="${array_id%%;*}"
echo "ridesim: shard array job $array_id ($shards tasks)" >&2
merge_id=$(sbatch --parsable "${extra[@]}" "${wait_flag[@]}" \
  --dependency="afterok:$array_id" --kill-on-invalid-dep=yes \
  --output="$work/logs/merge.out" "$here/merge.sbatch" "$work")
merge_id="${merge_id%%;*}"
echo "ridesim: merge job $merge_id; report in $work/report" >&2
echo "$array_id $merge_id"
