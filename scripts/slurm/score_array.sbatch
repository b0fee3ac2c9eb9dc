#!/usr/bin/env bash
# One shard of `posecompass score` per task of a Slurm job array; merge.sbatch
# joins them once every task has succeeded (docs/cluster.md).
#
#   jid=$(sbatch --parsable --array=1-N scripts/slurm/score_array.sbatch \
#           --shards N --out DIR [--bin PATH] -- SCORE_FLAGS...)
#   sbatch --dependency=afterok:$jid scripts/slurm/merge.sbatch --shards N --out DIR
#
# Task i runs `posecompass score SCORE_FLAGS... --shard i/N --out DIR/parti.csv`.
#   --shards N   the number of shards (the array must be a subset of 1-N)
#   --out DIR    the output folder (created; shared by every node)
#   --bin PATH   the posecompass binary (default: $POSECOMPASS, else posecompass on PATH)
# SCORE_FLAGS are score's own flags without --shard and --out (e.g. --train
# train.csv --candidates candidates.csv --predictions pred.csv). Without a
# --threads among them, the task renders on --threads $SLURM_CPUS_PER_TASK.
# Relative paths are taken from the folder sbatch was run in.
#
# The defaults below suit a 10,000-candidate pool with a splat; edit them (or
# override any on the sbatch command line) for your cluster.
#SBATCH --job-name=pc-score
#SBATCH --time=02:00:00
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail

fail() {
  echo "score_array.sbatch: error: $*" >&2
  exit 2
}

shards="" out="" bin=${POSECOMPASS:-posecompass}
while (($# > 0)); do
  case $1 in
    --shards) (($# >= 2)) || fail "--shards needs a value"; shards=$2; shift 2 ;;
    --out) (($# >= 2)) || fail "--out needs a value"; out=$2; shift 2 ;;
    --bin) (($# >= 2)) || fail "--bin needs a value"; bin=$2; shift 2 ;;
    --) shift; break ;;
    *) fail "unknown argument '$1' (score's own flags go after --)" ;;
  esac
done
score_flags=("$@")

[[ -n "${SLURM_ARRAY_TASK_ID:-}" ]] ||
  fail "SLURM_ARRAY_TASK_ID is unset: submit with sbatch --array=1-N"
[[ $shards =~ ^[1-9][0-9]*$ ]] || fail "--shards N (a positive integer) is required, got '$shards'"
[[ -n "$out" ]] || fail "--out DIR is required"
((SLURM_ARRAY_TASK_ID >= 1 && SLURM_ARRAY_TASK_ID <= shards)) ||
  fail "array task $SLURM_ARRAY_TASK_ID is outside 1-$shards (--array must match --shards)"
command -v "$bin" >/dev/null || fail "posecompass binary '$bin' not found (set --bin or \$POSECOMPASS)"
((${#score_flags[@]} > 0)) || fail "no score flags after -- (at least --train and --candidates)"
has_threads=0
for flag in "${score_flags[@]}"; do
  case $flag in
    --shard | --shard=* | --out | --out=*) fail "'$flag' is set by this script; leave it out" ;;
    --threads | --threads=*) has_threads=1 ;;
  esac
done
if ((has_threads == 0)); then
  score_flags+=(--threads "${SLURM_CPUS_PER_TASK:-1}")
fi
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-${SLURM_CPUS_PER_TASK:-1}}

mkdir -p "$out"
part="$out/part${SLURM_ARRAY_TASK_ID}.csv"
echo "score_array.sbatch: shard ${SLURM_ARRAY_TASK_ID}/$shards on $(hostname) -> $part"
# score writes to a temporary file and renames it: a killed task leaves no part.
exec "$bin" score "${score_flags[@]}" --shard "${SLURM_ARRAY_TASK_ID}/$shards" --out "$part"
