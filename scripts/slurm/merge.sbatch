#!/usr/bin/env bash
# Joins the parts of score_array.sbatch into one scores.csv (docs/cluster.md):
#
#   sbatch --dependency=afterok:$jid scripts/slurm/merge.sbatch \
#       --shards N --out DIR [--scores FILE] [--bin PATH]
#
# Runs `posecompass merge-scores DIR/part1.csv ... DIR/partN.csv --out FILE`.
#   --shards N     the number of shards the array scored
#   --out DIR      the folder holding part1.csv .. partN.csv
#   --scores FILE  the merged table (default: DIR/scores.csv)
#   --bin PATH     the posecompass binary (default: $POSECOMPASS, else posecompass on PATH)
# With --kill-on-invalid-dep, Slurm cancels this job when a shard fails
# instead of leaving it pending forever (DependencyNeverSatisfied).
#SBATCH --job-name=pc-merge
#SBATCH --time=00:30:00
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --kill-on-invalid-dep=yes
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail

fail() {
  echo "merge.sbatch: error: $*" >&2
  exit 2
}

shards="" out="" scores="" bin=${POSECOMPASS:-posecompass}
while (($# > 0)); do
  case $1 in
    --shards) (($# >= 2)) || fail "--shards needs a value"; shards=$2; shift 2 ;;
    --out) (($# >= 2)) || fail "--out needs a value"; out=$2; shift 2 ;;
    --scores) (($# >= 2)) || fail "--scores needs a value"; scores=$2; shift 2 ;;
    --bin) (($# >= 2)) || fail "--bin needs a value"; bin=$2; shift 2 ;;
    *) fail "unknown argument '$1'" ;;
  esac
done
[[ $shards =~ ^[1-9][0-9]*$ ]] || fail "--shards N (a positive integer) is required, got '$shards'"
[[ -n "$out" ]] || fail "--out DIR is required"
[[ -d "$out" ]] || fail "output folder '$out' does not exist (did the score array run?)"
command -v "$bin" >/dev/null || fail "posecompass binary '$bin' not found (set --bin or \$POSECOMPASS)"
scores=${scores:-$out/scores.csv}

parts=() missing=()
for ((i = 1; i <= shards; ++i)); do
  parts+=("$out/part$i.csv")
  [[ -s "$out/part$i.csv" ]] || missing+=("part$i.csv")
done
((${#missing[@]} == 0)) ||
  fail "missing in '$out': ${missing[*]} (see the score tasks' slurm-pc-score-*_<i>.out)"

echo "merge.sbatch: merging $shards parts of '$out' -> $scores"
exec "$bin" merge-scores "${parts[@]}" --out "$scores"
