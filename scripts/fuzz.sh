#!/usr/bin/env bash
# Runs the libFuzzer targets (fuzz/*_fuzzer.cc, built by the main build's
# target `fuzzers`) on the seed corpus that the CTest test fuzz_seeds writes,
# and prints per target the executions, the seconds and the findings.
#
#   scripts/fuzz.sh [--ci | --seconds S] [--bin DIR] [--seeds DIR] [--work DIR] [target...]
#
# --ci (the default): each target runs deterministically, -seed=1 -runs=N with
#   the N below (about 2 minutes for all of them on a 2-core machine), from its
#   seeds alone; what it finds is kept in WORK/<target>/. Determinism also
#   needs -reload=0 (no timed re-reads of the corpus folder) and no address
#   randomisation (setarch -R): libFuzzer's comparison tracing otherwise
#   picks up pointer values as mutation tokens.
# --seconds S: each target runs S seconds from WORK/<target>/corpus, which
#   keeps growing from one run to the next (not deterministic).
# --missing REASON: the targets could not be built: fail under CI=true, else
#   skip (exit 77).
# Exits 1 when any target has a finding (a crash, a sanitizer report, an
# exception other than InputError, a leak, a timeout or running out of memory).
set -euo pipefail
cd "$(dirname "$0")/.."

# Runs of each target in --ci mode: about 9 s each, measured on the 2-core
# development machine (see README "Fuzzing"). Every target must be listed.
declare -A ci_runs=(
  [camera_json]=70000
  [cambridge]=120000
  [colmap]=60000
  [colmap_binary]=60000
  [nerf]=40000
  [ply]=60000
  [pose_csv]=100000
  [run_config]=20000
  [score_table]=80000
  [seven_scenes]=80000
  [similarity]=120000
  [splat]=150000
  [spz]=80000
)

mode=ci
seconds=0
bin=build/fuzz/sanitized/bin
seeds=build/fuzz/seeds
work=""
only=()
while (($#)); do
  case "$1" in
    --ci) mode=ci ;;
    --seconds) mode=time; seconds="$2"; shift ;;
    --bin) bin="$2"; shift ;;
    --seeds) seeds="$2"; shift ;;
    --work) work="$2"; shift ;;
    --missing)
      echo "fuzz: the fuzz targets were not built: $2"
      if [[ "${CI:-}" == "true" ]]; then exit 1; fi
      echo "fuzz: skipped (under CI=true this fails)"
      exit 77 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    -*) echo "fuzz: unknown option $1" >&2; exit 2 ;;
    *) only+=("$1") ;;
  esac
  shift
done
work="${work:-build/fuzz/$mode}"

targets=()
for binary in "$bin"/*_fuzzer; do
  [[ -x "$binary" ]] || continue
  name=$(basename "$binary" _fuzzer)
  if [[ -z "${ci_runs[$name]:-}" ]]; then
    echo "fuzz: $name has no entry in ci_runs of $0" >&2
    exit 2
  fi
  if ((${#only[@]} == 0)) || [[ " ${only[*]} " == *" $name "* ]]; then targets+=("$name"); fi
done
if ((${#targets[@]} == 0)); then
  echo "fuzz: no fuzz targets in $bin (build them: cmake --build build --target fuzzers)" >&2
  exit 1
fi
if ((${#targets[@]} < ${#ci_runs[@]})) && ((${#only[@]} == 0)); then
  echo "fuzz: only ${#targets[@]} of the ${#ci_runs[@]} targets are in $bin" >&2
  exit 1
fi

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}"
runner=()
if [[ "$mode" == ci ]]; then
  if setarch "$(uname -m)" -R true 2> /dev/null; then
    runner=(setarch "$(uname -m)" -R)
  else
    echo "fuzz: setarch -R does not work here: runs may differ between invocations"
  fi
fi
summary=()
failed=0
now_ms() { local us=${EPOCHREALTIME/./}; echo $((us / 1000)); }
seconds_since() { local ms=$(($(now_ms) - $1)); printf '%d.%d' $((ms / 1000)) $((ms % 1000 / 100)); }
total_start=$(now_ms)
for name in "${targets[@]}"; do
  if [[ ! -d "$seeds/$name" ]]; then
    echo "fuzz: no seeds in $seeds/$name (run the test fuzz_seeds: ctest --test-dir build -R fuzz_seeds)" >&2
    exit 1
  fi
  out="$work/$name"
  mkdir -p "$out"
  rm -f "$out"/crash-* "$out"/leak-* "$out"/timeout-* "$out"/oom-* "$out"/slow-unit-*
  args=(-max_len=8192 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
        -artifact_prefix="$out/")
  if [[ -f "$seeds/$name.dict" ]]; then args+=(-dict="$seeds/$name.dict"); fi
  if [[ "$mode" == ci ]]; then
    # A fresh corpus folder each time: the run depends on the seeds alone.
    rm -rf "$out/corpus"
    mkdir -p "$out/corpus"
    args+=(-seed=1 -runs="${ci_runs[$name]}" -reload=0)
  else
    mkdir -p "$out/corpus"
    args+=(-max_total_time="$seconds")
  fi
  start=$(now_ms)
  rc=0
  "${runner[@]}" "$bin/${name}_fuzzer" "${args[@]}" "$out/corpus" "$seeds/$name" \
    > "$out/log.txt" 2>&1 || rc=$?
  elapsed=$(seconds_since "$start")
  runs=$(sed -n 's/^Done \([0-9]*\) runs in .*/\1/p' "$out/log.txt" | tail -1)
  if [[ -z "$runs" ]]; then  # stopped early: the last status line has the count
    runs=$(sed -n 's/^#\([0-9]*\).*/\1/p' "$out/log.txt" | tail -1)
  fi
  findings=$(find "$out" -maxdepth 1 \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
             -o -name 'oom-*' \) | wc -l)
  if ((rc != 0 && findings == 0)); then findings=1; fi
  if ((findings > 0)); then
    failed=1
    echo "fuzz: $name: finding (exit $rc); the end of $out/log.txt:"
    tail -n 40 "$out/log.txt"
    echo "fuzz: rerun one input with: $bin/${name}_fuzzer FILE (FILE: a crash-* etc. in $out)"
  fi
  summary+=("$(printf '%-14s %10s %8s %9s' "$name" "${runs:-?}" "$elapsed" "$findings")")
done
total=$(seconds_since "$total_start")

printf '%-14s %10s %8s %9s\n' target runs seconds findings
printf '%s\n' "${summary[@]}"
printf 'fuzz: %d targets in %s s (%s); logs and findings in %s\n' \
  "${#targets[@]}" "$total" "$mode" "$work"
exit "$failed"
