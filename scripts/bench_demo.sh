#!/usr/bin/env bash
# Times the demo as the README states it: `demo --quick`, the full `demo`,
# and (with SEEDS=3) `demo --seeds 3`, each into a fresh temporary folder.
# Prints the wall time of each and the demo's results table.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/posecompass
[[ -x $bin ]] || { echo "bench_demo: build first (bash scripts/build.sh)"; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "bench_demo: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
run() {
  local name=$1
  shift
  local start end
  start=$(date +%s%N)
  $bin --log-level warn demo --out "$out/$name" "$@" | sed -n '/^model/,/^$/p'
  end=$(date +%s%N)
  echo "bench_demo: demo $* took $(((end - start) / 1000000)) ms"
}
run quick --quick
[[ ${FULL:-1} == 1 ]] && run full
[[ -n ${SEEDS:-} ]] && run seeds --seeds "$SEEDS"
exit 0
