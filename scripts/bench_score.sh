#!/usr/bin/env bash
# The full observability run of the README: 10,000 candidates of the guitar
# orbit scored on guitar_full.ply (90,854 Gaussians) at 160x120, through the
# CLI, on 1 and 2 threads. Prints the wall time of each run.
set -euo pipefail
cd "$(dirname "$0")/.."
data=../shared/data/splats
[[ -d $data ]] || { echo "bench_score: $data absent"; exit 0; }
bin=build/posecompass
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
$bin candidates --train $data/guitar_orbit.csv --pool-size 10000 --out "$out/candidates.csv"
for threads in ${THREADS:-2 1}; do
  start=$(date +%s%N)
  $bin score --train $data/guitar_orbit.csv --candidates "$out/candidates.csv" \
    --splat $data/guitar_full.ply --camera $data/guitar_camera.json --threads "$threads" \
    --out "$out/scores_$threads.csv"
  end=$(date +%s%N)
  echo "bench_score: $threads threads: $(((end - start) / 1000000)) ms for 10,000 candidates"
done
cmp "$out/scores_2.csv" "$out/scores_1.csv" 2>/dev/null && echo "bench_score: 1- and 2-thread scores identical"
