#!/usr/bin/env bash
# The demo room under every --adapt mode, seed by seed: for each seed in
# SEEDS, `posecompass demo --seed S --compare-image false`, then the demo's run
# again with `--adapt head`, `--adapt frames` and `--adapt map` (only the
# fine-tune and eval stages rerun; the default mode's run skips everything).
# With PER_POSE="0 3" each mode also runs with a pool of 3 candidates per
# training pose (`--per-pose 3`, the paper's Chess ratio; 0 is the demo's
# pool rule). Each run's eval.json and results.json are kept under
# OUT/seed-S/<mode>[-per-pose<M>]/, so an interrupted sweep resumes where it
# stopped. With POSE=supported the runs report the more supported of the
# head's and RANSAC-PnP's poses (`--pose supported`; folders
# <mode>[-per-pose<M>]-supported). Prints every arm's median translation error
# (cm) per seed and mode.
#
#   SEEDS="1 2" OUT=/tmp/adapt bash scripts/bench_adapt.sh
#   MODES="head map" SEEDS="3 4" PER_POSE="0 3" bash scripts/bench_adapt.sh
#   DEMO_ARGS="--test-walk near" ...                       # extra demo flags
#   POSE=supported MODES=head SEEDS="0 1 2" ...             # the reported pose
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${BIN:-$PWD/build/posecompass}
[[ -x $bin ]] || { echo "bench_adapt: build first (bash scripts/build.sh)"; exit 1; }
out=${OUT:-$PWD/bench_adapt_out}
seeds=${SEEDS:-"0 1 2"}
modes=${MODES:-"head frames map"}
pose=${POSE:-head}
export POSECOMPASS_NO_PROGRESS=1
mkdir -p "$out"
echo "bench_adapt: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"

keep() {  # keep <seed folder> <mode>: the run's evaluation under <seed folder>/<mode>
  local dir=$1 mode=$2
  mkdir -p "$dir/$mode.partial"
  cp "$dir/demo/work/eval.json" "$dir/demo/work/results.json" "$dir/$mode.partial/"
  rm -rf "${dir:?}/$mode" && mv "$dir/$mode.partial" "$dir/$mode"
}

for seed in $seeds; do
  dir=$out/seed-$seed
  mkdir -p "$dir"
  if [[ ! -f $dir/demo/run.json ]]; then
    start=$(date +%s)
    # shellcheck disable=SC2086
    "$bin" --log-level warn demo --seed "$seed" --compare-image false ${DEMO_ARGS:-} \
      --out "$dir/demo" >"$dir/demo.log" 2>&1 || { echo "bench_adapt: demo seed $seed failed, see $dir/demo.log"; exit 1; }
    echo "bench_adapt: seed $seed demo took $(($(date +%s) - start)) s"
  fi
  for per_pose in ${PER_POSE:-0}; do
    for mode in $modes; do
      name=$mode
      ((per_pose > 0)) && name=$mode-per-pose$per_pose
      [[ $pose != head ]] && name=$name-$pose
      [[ -f $dir/$name/eval.json ]] && continue
      start=$(date +%s)
      "$bin" --log-level warn run "$dir/demo/run.json" --adapt "$mode" --per-pose "$per_pose" \
        --pose "$pose" \
        >"$dir/run-$name.log" 2>&1 ||
        { echo "bench_adapt: run $name seed $seed failed, see $dir/run-$name.log"; exit 1; }
      echo "bench_adapt: seed $seed $name took $(($(date +%s) - start)) s"
      keep "$dir" "$name"
    done
  done
done

/usr/bin/python3 - "$out" $seeds <<'EOF'
import json, pathlib, statistics, sys
out = pathlib.Path(sys.argv[1]); seeds = sys.argv[2:]
modes = sorted({p.name for s in seeds for p in (out / f"seed-{s}").iterdir()
                if (p / "eval.json").is_file()})
for mode in modes:
    evals = {s: json.loads((out / f"seed-{s}" / mode / "eval.json").read_text())
             for s in seeds if (out / f"seed-{s}" / mode / "eval.json").is_file()}
    arms = sorted({a for e in evals.values() for a in e})
    print(f"\nmode {mode}: median translation error (cm) per seed, then the median over seeds")
    print(f"{'arm':28s}" + "".join(f"{'seed ' + s:>10s}" for s in evals) + f"{'median':>10s}")
    for arm in arms:
        vals = [evals[s][arm]["median_translation_cm"] if arm in evals[s] else None for s in evals]
        got = [v for v in vals if v is not None]
        cells = "".join(f"{v:10.2f}" if v is not None else f"{'-':>10s}" for v in vals)
        print(f"{arm:28s}{cells}{statistics.median(got):10.2f}")
EOF
