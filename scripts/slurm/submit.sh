#!/usr/bin/env bash
# Submits score_array.sbatch as an array of N tasks and merge.sbatch after it
# (afterok), then prints both job ids (docs/cluster.md).
#
# Usage: scripts/slurm/submit.sh --shards N --out DIR [--bin PATH] [--scores FILE]
#            [--sbatch OPTION]... -- SCORE_FLAGS...
#   --sbatch OPTION  passed to both sbatch calls (repeatable), e.g.
#                    --sbatch --partition=cpu --sbatch --account=lab
# Prints "score array: JOBID" and "merge: JOBID"; exits 2 on bad usage, 1 when
# sbatch fails.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)

fail() {
  echo "submit.sh: error: $*" >&2
  exit 2
}

shards="" out="" scores="" bin=${POSECOMPASS:-posecompass}
sbatch_options=()
while (($# > 0)); do
  case $1 in
    --shards) (($# >= 2)) || fail "--shards needs a value"; shards=$2; shift 2 ;;
    --out) (($# >= 2)) || fail "--out needs a value"; out=$2; shift 2 ;;
    --bin) (($# >= 2)) || fail "--bin needs a value"; bin=$2; shift 2 ;;
    --scores) (($# >= 2)) || fail "--scores needs a value"; scores=$2; shift 2 ;;
    --sbatch) (($# >= 2)) || fail "--sbatch needs a value"; sbatch_options+=("$2"); shift 2 ;;
    --) shift; break ;;
    *) fail "unknown argument '$1' (score's own flags go after --)" ;;
  esac
done
score_flags=("$@")
[[ $shards =~ ^[1-9][0-9]*$ ]] || fail "--shards N (a positive integer) is required, got '$shards'"
[[ -n "$out" ]] || fail "--out DIR is required"
command -v sbatch >/dev/null || fail "sbatch not found: run this on a Slurm login node"
command -v "$bin" >/dev/null || fail "posecompass binary '$bin' not found (set --bin or \$POSECOMPASS)"
((${#score_flags[@]} > 0)) || fail "no score flags after -- (at least --train and --candidates)"
# Check the input files now rather than in N failed tasks.
for ((i = 0; i < ${#score_flags[@]}; ++i)); do
  case ${score_flags[i]} in
    --train | --candidates | --predictions | --splat | --camera | --splat-from-world)
      value=${score_flags[i + 1]:-}
      [[ -e "$value" ]] || fail "${score_flags[i]} '$value' does not exist"
      ;;
  esac
done
merge_flags=(--shards "$shards" --out "$out" --bin "$bin")
[[ -z "$scores" ]] || merge_flags+=(--scores "$scores")

array_id=$(sbatch --parsable "${sbatch_options[@]}" --array="1-$shards" "$here/score_array.sbatch" \
  --shards "$shards" --out "$out" --bin "$bin" -- "${score_flags[@]}") || exit 1
array_id=${array_id%%;*}  # --parsable prints "id;cluster" on multi-cluster setups
merge_id=$(sbatch --parsable "${sbatch_options[@]}" --dependency="afterok:$array_id" \
  "$here/merge.sbatch" "${merge_flags[@]}") || exit 1
merge_id=${merge_id%%;*}
echo "score array: $array_id"
echo "merge: $merge_id"
