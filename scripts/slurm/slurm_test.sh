#!/usr/bin/env bash
# Runs score_array.sbatch and merge.sbatch (and submit.sh) on a one-node Slurm
# cluster started for the test, and checks that the merged scores equal an
# unsharded `posecompass score` byte for byte (docs/cluster.md).
#
# Usage: scripts/slurm/slurm_test.sh POSECOMPASS_BINARY
#
# Everything (munge key and socket, slurm.conf, state, spool, logs, the pose
# problem, the job outputs) lives in one mktemp -d folder that is removed at the
# end (kept with POSECOMPASS_SLURM_TEST_KEEP=1). munged, slurmctld and slurmd run in the
# foreground as background children of this script, as the current user, and
# are stopped by their pids on every exit. When munge or Slurm is not installed
# or will not start, the test prints one line and exits 77 (CTest's skip),
# or 1 when CI=true. Other failures print the job outputs and daemon log tails.
set -euo pipefail

if (($# != 1)); then
  echo "usage: scripts/slurm/slurm_test.sh POSECOMPASS_BINARY" >&2
  exit 2
fi
bin=$(realpath "$1")
[[ -x "$bin" ]] || { echo "slurm_test: '$1' is not an executable" >&2; exit 2; }
scripts=$(cd "$(dirname "$0")" && pwd)
# The longest wait for the cluster or a job; four waits stay under CTest's 300 s.
wait_s=${POSECOMPASS_SLURM_TEST_WAIT_S:-60}

skip() {
  if [[ "${CI:-}" == true ]]; then
    echo "slurm_test: FAILED (a skip is a failure with CI=true): $*"
    exit 1
  fi
  echo "slurm_test: skipped: $*"
  exit 77
}
fail() {
  echo "slurm_test: FAILED: $*"
  exit 1
}

for tool in munged slurmctld slurmd sbatch squeue sinfo scontrol scancel; do
  command -v "$tool" >/dev/null ||
    skip "'$tool' is not installed (apt-get install slurm-wlm munge; scripts/setup.sh)"
done
# A Slurm job's environment (when the test itself runs on a cluster) would
# steer sbatch; the test's cluster is named by SLURM_CONF alone.
while read -r name; do unset "$name"; done < <(compgen -e | grep -E '^(SLURM|SBATCH|SQUEUE|SINFO|SCONTROL)_' || true)

daemon_pids=() daemon_names=() job_ids=()
print_logs() {  # the job outputs, then each daemon's log (or its stderr when it has none)
  local file
  for file in "$work"/slurm-*.out "$work"/{munge/munged,slurm/log/slurmctld,slurm/log/slurmd}.log; do
    [[ -s "$file" || $file != *.log ]] || file=${file%.log}.stderr
    [[ -s "$file" ]] || continue
    echo "----- tail of ${file#"$work"/}"
    tail -n 25 "$file"
  done
}
cleanup() {
  local status=$?
  set +e
  # Cancelled jobs are killed by slurmd (slurmstepd ignores SIGTERM), so let it
  # finish before the daemons stop.
  if ((${#job_ids[@]} > 0)); then
    timeout 10 scancel "${job_ids[@]}" 2>/dev/null
    for _ in $(seq 40); do
      [[ -z "$(timeout 5 squeue -h 2>/dev/null)" ]] && break
      sleep 0.25
    done
  fi
  local index pid
  for ((index = ${#daemon_pids[@]} - 1; index >= 0; --index)); do
    kill "${daemon_pids[index]}" 2>/dev/null
  done
  for pid in "${daemon_pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  if [[ -z "$work" ]]; then
    exit "$status"
  fi
  if ((status != 0)); then print_logs; fi
  if [[ "${POSECOMPASS_SLURM_TEST_KEEP:-}" == 1 ]]; then
    echo "slurm_test: kept $work"
  else
    rm -rf "$work"
  fi
  exit "$status"
}
work=""
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

work=$(mktemp -d)
# munged insists that every folder above its socket be searchable by all.
chmod 0755 "$work"
mkdir -m 0755 "$work/munge"
mkdir -p "$work/slurm/state" "$work/slurm/spool" "$work/slurm/log" "$work/problem"
socket="$work/munge/munge.socket"
((${#socket} < 100)) || skip "munge socket path '$socket' is too long for a Unix socket"

# --- munge: its own key, socket, pid, seed and log files.
key="$work/munge/munge.key"
if command -v mungekey >/dev/null; then
  mungekey --create --keyfile="$key" --bits=1024 >/dev/null 2>&1 || skip "mungekey could not create a key"
else
  dd if=/dev/urandom of="$key" bs=128 count=1 status=none
fi
chmod 0400 "$key"
munged --foreground --socket="$socket" --key-file="$key" --pid-file="$work/munge/munged.pid" \
  --log-file="$work/munge/munged.log" --seed-file="$work/munge/munged.seed" \
  >"$work/munge/munged.stderr" 2>&1 &
daemon_pids+=($!) daemon_names+=(munged)
for _ in $(seq 100); do
  [[ -S "$socket" ]] && break
  kill -0 "${daemon_pids[0]}" 2>/dev/null || skip "munged exited: $(tail -n 1 "$work/munge/munged.stderr")"
  sleep 0.1
done
[[ -S "$socket" ]] || skip "munged did not create its socket in 10 s"

# --- Slurm: one node (this host, all its CPUs), one partition, free ports.
free_port() {
  local port
  for _ in $(seq 50); do
    port=$((20000 + RANDOM % 40000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
      echo "$port"
      return
    fi
  done
  return 1
}
node=$(hostname -s)
user=$(id -un)
ctld_port=$(free_port) || skip "no free TCP port found"
slurmd_port=$(free_port) || skip "no free TCP port found"
while [[ $slurmd_port == "$ctld_port" ]]; do slurmd_port=$(free_port) || skip "no free TCP port found"; done
: >"$work/slurm/plugstack.conf"
cat >"$work/slurm/slurm.conf" <<EOF
ClusterName=posecompass-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
MailProg=/bin/true
PlugStackConfig=$work/slurm/plugstack.conf
StateSaveLocation=$work/slurm/state
SlurmdSpoolDir=$work/slurm/spool
SlurmctldPidFile=$work/slurm/slurmctld.pid
SlurmdPidFile=$work/slurm/slurmd.pid
SlurmctldLogFile=$work/slurm/log/slurmctld.log
SlurmdLogFile=$work/slurm/log/slurmd.log
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=256 State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm/slurm.conf"
slurmctld -D >"$work/slurm/log/slurmctld.stderr" 2>&1 &
daemon_pids+=($!) daemon_names+=(slurmctld)
slurmd -D -N "$node" >"$work/slurm/log/slurmd.stderr" 2>&1 &
daemon_pids+=($!) daemon_names+=(slurmd)
state=""
for _ in $(seq $((wait_s * 4))); do
  for index in "${!daemon_pids[@]}"; do
    kill -0 "${daemon_pids[index]}" 2>/dev/null ||
      skip "${daemon_names[index]} exited while starting (its log follows)"
  done
  state=$(timeout 10 sinfo -h -n "$node" -o %T 2>/dev/null || true)
  [[ $state == idle ]] && break
  sleep 0.25
done
[[ $state == idle ]] || skip "node $node not idle after $wait_s s (state '${state:-none}')"
echo "slurm_test: cluster up (node $node, ports $ctld_port/$slurmd_port, after ${SECONDS} s)"

# --- The pose problem: 180 training poses on a rising circle, their
# predictions off by a few centimetres and degrees, 3 candidates per pose.
cd "$work"
awk 'BEGIN {
  print "name,tx,ty,tz,qw,qx,qy,qz" > "problem/train.csv"
  print "name,tx,ty,tz,qw,qx,qy,qz" > "problem/pred.csv"
  for (i = 0; i < 180; ++i) {
    a = 2 * 3.14159265358979 * i / 180
    x = 2 * cos(a); y = 2 * sin(a); z = 1.5 + 0.002 * i; yaw = a + 1.5707963
    printf "f%04d.png,%.9f,%.9f,%.9f,%.9f,0,0,%.9f\n", i, x, y, z, cos(yaw / 2), sin(yaw / 2) > "problem/train.csv"
    dx = 0.05 * sin(1.3 * i); dyaw = 0.03 * cos(0.7 * i)
    printf "f%04d.png,%.9f,%.9f,%.9f,%.9f,0,0,%.9f\n", i, x + dx, y - dx, z, cos((yaw + dyaw) / 2), sin((yaw + dyaw) / 2) > "problem/pred.csv"
  }
}'
"$bin" --log-level warn candidates --train problem/train.csv --per-pose 3 --seed 1 \
  --out problem/candidates.csv
score_flags=(--train problem/train.csv --candidates problem/candidates.csv
  --predictions problem/pred.csv)
"$bin" --log-level warn score "${score_flags[@]}" --out problem/unsharded.csv

# Small requests that fit the test node; a real cluster keeps the scripts' defaults.
test_requests=(--cpus-per-task=1 --mem=64M --time=5)
job_states() {  # JOBID...: the distinct states of the jobs and their array tasks
  local id
  for id in "$@"; do
    timeout 10 scontrol -o show job "$id" | grep -o 'JobState=[A-Z_]*' || echo "JobState=UNKNOWN"
  done | sort -u | tr '\n' ' '
}
wait_for_jobs() {  # JOBID...: waits until every job (and array task) has ended
  local deadline=$((SECONDS + wait_s)) states
  while ((SECONDS < deadline)); do
    states=$(job_states "$@")
    grep -qE 'PENDING|RUNNING|CONFIGURING|COMPLETING|SUSPENDED|REQUEUE' <<<"$states" || return 0
    sleep 0.25
  done
  fail "jobs $* not done after $wait_s s: $states"
}
expect_state() {  # STATE JOBID...: every job and array task ended in STATE
  local expected=$1 states
  shift
  states=$(job_states "$@")
  [[ $states == "JobState=$expected " ]] || fail "jobs $* ended as '$states', expected $expected"
}

# --- 1. The documented commands: an array of 3 shards, the merge after it.
array_id=$(sbatch --parsable "${test_requests[@]}" --array=1-3 "$scripts/score_array.sbatch" \
  --shards 3 --out shards3 --bin "$bin" -- "${score_flags[@]}")
job_ids+=("$array_id")
merge_id=$(sbatch --parsable "${test_requests[@]}" --dependency="afterok:$array_id" \
  "$scripts/merge.sbatch" --shards 3 --out shards3 --bin "$bin")
job_ids+=("$merge_id")
wait_for_jobs "$array_id" "$merge_id"
expect_state COMPLETED "$array_id" "$merge_id"
cmp problem/unsharded.csv shards3/scores.csv || fail "merged 3-shard scores differ from the unsharded ones"
echo "slurm_test: 3 shards + merge (jobs $array_id, $merge_id) equal the unsharded scores (${SECONDS} s)"

# --- 2. submit.sh with 2 shards and a named output.
submitted=$("$scripts/submit.sh" --shards 2 --out shards2 --scores shards2/merged.csv --bin "$bin" \
  --sbatch --cpus-per-task=1 --sbatch --mem=64M --sbatch --time=5 -- "${score_flags[@]}")
array_id=$(sed -n 's/^score array: //p' <<<"$submitted")
merge_id=$(sed -n 's/^merge: //p' <<<"$submitted")
[[ -n $array_id && -n $merge_id ]] || fail "submit.sh printed no job ids: $submitted"
job_ids+=("$array_id" "$merge_id")
wait_for_jobs "$array_id" "$merge_id"
expect_state COMPLETED "$array_id" "$merge_id"
cmp problem/unsharded.csv shards2/merged.csv || fail "merged 2-shard scores differ from the unsharded ones"
echo "slurm_test: submit.sh, 2 shards (jobs $array_id, $merge_id) equal the unsharded scores (${SECONDS} s)"

# --- 3. A failing shard (a candidates file that is not one): the merge is
# cancelled, not left pending.
echo "not a pose table" >problem/broken.csv
array_id=$(sbatch --parsable "${test_requests[@]}" --array=1-2 "$scripts/score_array.sbatch" \
  --shards 2 --out broken --bin "$bin" -- --train problem/train.csv --candidates problem/broken.csv)
job_ids+=("$array_id")
merge_id=$(sbatch --parsable "${test_requests[@]}" --dependency="afterok:$array_id" \
  "$scripts/merge.sbatch" --shards 2 --out broken --bin "$bin")
job_ids+=("$merge_id")
wait_for_jobs "$array_id" "$merge_id"
expect_state FAILED "$array_id"
expect_state CANCELLED "$merge_id"
grep -q "broken.csv" "slurm-pc-score-${array_id}_1.out" ||
  fail "the failed shard's output does not name the bad file"
echo "slurm_test: a failed shard cancels the merge (jobs $array_id, $merge_id; ${SECONDS} s)"
echo "slurm_test: passed in ${SECONDS} s"
