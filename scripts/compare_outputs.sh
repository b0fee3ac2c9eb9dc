#!/usr/bin/env bash
# Runs a fixed set of commands with two posecompass binaries and compares every
# file they write, byte for byte, plus their exit codes. Timing fields (JSON
# keys that hold seconds, the stage-time cells of report.html, "in N s" in
# logs) are masked first; nothing else is.
#
# Usage: scripts/compare_outputs.sh OLD_BINARY NEW_BINARY [WORK_FOLDER]
# COMPARE_REUSE_OLD=1 keeps WORK_FOLDER/old from an earlier run with the same
# old binary (only the new side runs); COMPARE_ONLY=1 runs nothing and
# compares what WORK_FOLDER holds.
# Needs ../shared/data beside the project. Exits 0 when every output matches,
# 1 when something differs (the differing files are listed), 2 on bad usage.
set -uo pipefail
cd "$(dirname "$0")/.."
if (($# < 2)); then
  echo "usage: scripts/compare_outputs.sh OLD_BINARY NEW_BINARY [WORK_FOLDER]" >&2
  exit 2
fi
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
data=$(realpath ../shared/data 2>/dev/null || true)
if [[ ! -x "$old" || ! -x "$new" ]]; then
  echo "compare_outputs: $1 and $2 must be executables" >&2
  exit 2
fi
if [[ -z "$data" || ! -d "$data/splats" ]]; then
  echo "compare_outputs: ../shared/data is missing" >&2
  exit 2
fi
export POSECOMPASS_NO_PROGRESS=1

# The command set; each line runs in the side's folder with $pc the binary.
run_side() {
  local pc=$1 dir=$2
  mkdir -p "$dir"
  cd "$dir" || exit 2
  local heads="$data/7scenes/heads" shop="$data/cambridge/ShopFacade" splats="$data/splats"
  local status=status.txt
  : >"$status"
  pwd >side.txt  # where this side ran: masked when compared (the folder may move)
  step() {
    local name=$1
    shift
    "$@" >"$name.stdout" 2>"$name.stderr"
    echo "$name $?" >>"$status"
  }
  # Zero-shot "predictions" for the guitar orbit: every centre shifted a little
  # (an input only; the same text on both sides).
  awk -F, 'NR == 1 { print; next } { $2 += 0.01 * (NR % 7); $3 -= 0.005 * (NR % 5); print }' OFS=, \
    "$splats/guitar_orbit.csv" >orbit_predictions.csv
  step candidates_heads "$pc" candidates --train "$heads" --pool-size 10000 --seed 0 --out cand_heads.csv
  step candidates_shop "$pc" candidates --train "$shop" --preset outdoor --seed 3 --out cand_shop.csv
  step candidates_orbit "$pc" candidates --train "$splats/guitar_orbit.csv" --per-pose 8 \
    --max-translation 0.1 --seed 1 --out cand_orbit.csv
  step score_heads "$pc" score --train "$heads" --candidates cand_heads.csv --out scores_heads.csv
  step score_orbit "$pc" score --train "$splats/guitar_orbit.csv" --candidates cand_orbit.csv \
    --predictions orbit_predictions.csv --splat "$splats/guitar_full.ply" \
    --camera "$splats/guitar_camera.json" --threads 2 --out scores_orbit.csv
  step score_orbit_shard1 "$pc" score --train "$splats/guitar_orbit.csv" --candidates cand_orbit.csv \
    --predictions orbit_predictions.csv --shard 1/2 --out part1.csv
  step score_orbit_shard2 "$pc" score --train "$splats/guitar_orbit.csv" --candidates cand_orbit.csv \
    --predictions orbit_predictions.csv --shard 2/2 --out part2.csv
  step merge "$pc" merge-scores part1.csv part2.csv --out merged.csv
  step select_top "$pc" select --scores scores_orbit.csv --k 20 --out selected.csv
  step select_nogs "$pc" select --scores scores_orbit.csv --k 20 --no-gs --alpha 1 --out nogs.csv
  step select_random "$pc" select --scores scores_orbit.csv --k 20 --random --seed 1 --out random.csv
  step select_capped "$pc" select --scores scores_orbit.csv --k 20 --max-per-source 1 --out capped.csv
  step select_heads "$pc" select --scores scores_heads.csv --k 500 --out selected_heads.csv
  step render "$pc" render --splat "$splats/guitar_full.ply" --poses selected.csv \
    --camera "$splats/guitar_camera.json" --width 160 --height 120 --npy --threads 2 --out renders
  step eval "$pc" eval --gt "$shop" --predictions "$shop/predictions_test_transposenet.csv" \
    --json eval.json
  # Bad input: exit codes and messages.
  step bad_missing_file "$pc" score --train "$heads" --candidates missing.csv --out bad.csv
  step bad_flag "$pc" select --scores scores_orbit.csv --k -3 --out bad.csv
  step demo_quick "$pc" demo --quick --threads 2 --out demo
}

# Prints a file with its timing fields masked: JSON keys that hold seconds or
# rates, a manifest's hashes of the side's own files and folders (those are
# compared one by one, and some hold a timing field), the report's "... s"
# columns and its time-per-stage chart, and clock times, durations and rates
# in logs. The side's own folder is written as <side>.
normalise() {
  /usr/bin/python3 - "$1" "$2" <<'EOF'
import json, re, sys
path, side = sys.argv[1], sys.argv[2]
data = open(path, 'rb').read()
if path.endswith(('.png', '.npy', '.ply', '.pt', '.spz', '.splat')):
    sys.stdout.buffer.write(data)
    sys.exit(0)
text = data.decode('utf-8', 'replace')
try:
    ran_in = open(side + '/side.txt').read().strip()
except OSError:
    ran_in = side
text = text.replace(ran_in, '<side>').replace(side, '<side>')
timing = re.compile(r'(seconds|_s$|^time|elapsed|per_second)')
def mask(node):
    if isinstance(node, dict):
        out = {}
        for k, v in node.items():
            if timing.search(k) and isinstance(v, (int, float)):
                out[k] = '<time>'
            elif isinstance(v, str) and k.startswith('<side>') and \
                    re.fullmatch(r'[0-9a-f]{16}', v):
                out[k] = '<hash>'
            else:
                out[k] = mask(v)
        return out
    if isinstance(node, list):
        return [mask(v) for v in node]
    return node
if path.endswith('.json'):
    try:
        sys.stdout.write(json.dumps(mask(json.loads(text)), indent=1, sort_keys=True))
        sys.exit(0)
    except ValueError:
        pass
if path.endswith('.html'):
    text = re.sub(r'<h2>Time per stage</h2>.*?</svg>', '<stage times>', text, flags=re.S)
    def table(match):
        header = re.findall(r'<th>(.*?)</th>', match.group(0))
        timed = {i for i, h in enumerate(header) if h.endswith(' s')}
        def row(r):
            cells = re.findall(r'<td>(.*?)</td>', r.group(0))
            if not cells:
                return r.group(0)
            return '<tr>' + ''.join('<td>%s</td>' % ('<time>' if i in timed else c)
                                    for i, c in enumerate(cells)) + '</tr>'
        return re.sub(r'<tr>.*?</tr>', row, match.group(0))
    text = re.sub(r'<table>.*?</table>', table, text, flags=re.S)
text = re.sub(r'^\[\d\d:\d\d:\d\d\]', '[<clock>]', text, flags=re.M)
text = re.sub(r'[0-9.]+(e[-+]?\d+)? ?[a-z]+/s\b', '<rate>', text)
text = re.sub(r'renders \d+% and maps \d+%', 'renders <share> and maps <share>', text)
text = re.sub(r'\d+(\.\d+)?(e[-+]?\d+)? ?(s|ms|min)\b', '<time>', text)
sys.stdout.write(text)
EOF
}

echo "compare_outputs: old $old, new $new, work $work"
if [[ "${COMPARE_ONLY:-0}" == 1 ]]; then
  echo "compare_outputs: comparing the outputs already in $work"
else
  if [[ "${COMPARE_REUSE_OLD:-0}" == 1 && -f "$work/old/status.txt" ]]; then
    echo "compare_outputs: reusing the old side's outputs in $work/old"
  else
    rm -rf "$work/old"
    (run_side "$old" "$work/old")
  fi
  rm -rf "$work/new"
  (run_side "$new" "$work/new")
fi

differ=0
count=0
while IFS= read -r -d '' file; do
  rel=${file#"$work/old/"}
  count=$((count + 1))
  if [[ ! -f "$work/new/$rel" ]]; then
    echo "only in old: $rel"
    differ=1
    continue
  fi
  if ! cmp -s "$file" "$work/new/$rel"; then
    if ! cmp -s <(normalise "$file" "$work/old") <(normalise "$work/new/$rel" "$work/new"); then
      echo "differs: $rel"
      differ=1
    fi
  fi
done < <(find "$work/old" -type f -print0 | sort -z)
while IFS= read -r -d '' file; do
  rel=${file#"$work/new/"}
  [[ -f "$work/old/$rel" ]] || { echo "only in new: $rel"; differ=1; }
done < <(find "$work/new" -type f -print0 | sort -z)

if ((differ)); then
  echo "compare_outputs: outputs differ (of $count files; see above)"
  exit 1
fi
echo "compare_outputs: all $count files equal (timing fields masked)"
