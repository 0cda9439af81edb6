#!/usr/bin/env bash
# The cluster path of docs/cluster.md, run on a real one-node Slurm on this machine:
#   1. installs Debian's slurm-wlm and munge when they are missing (apt, as root);
#   2. builds the release binary;
#   3. starts munged, slurmctld and slurmd under a temporary folder, as processes of this
#      script, and stops them by PID on exit, whatever happens;
#   4. submits scripts/slurm/sweep.sbatch as a job array of SHARDS slices and
#      scripts/slurm/merge.sbatch as a job that depends on it (afterok);
#   5. pre-empts one array task mid-run (`scontrol requeue`: SIGTERM, back in the queue, as
#      Slurm's PreemptMode=REQUEUE does), lets it resume, and checks from the records that
#      no finished run was run again;
#   6. compares the merged folder byte for byte with a single-process sweep of the same file.
#
# Usage: scripts/slurm_selftest.sh        (KEEP=1 keeps the temporary folder)
# Every wait is bounded; the script fails with the daemons' logs when one runs out.
set -euo pipefail

repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
t0=$(date +%s%N)
SHARDS="${SHARDS:-8}"
VICTIM="${VICTIM:-3}"
# A sweep of 2 fleet sizes x 12 seeds x 2 policies = 48 runs, 6 per slice; 20,000 customers
# make a run last about 0.4 s, so a slice is still running when it is pre-empted.
SWEEP_ARGS=(--set customers.generate.count=20000 --sweep fleet.size=50,200 --seeds 1..12
    --policies greedy,gpt_only)

say() { printf '[selftest %6.1f s] %s\n' "$(($(date +%s%N) - t0))e-9" "$*"; }
die() {
    say "FAIL: $*"
    exit 1
}

# wait_for SECONDS WHAT COMMAND...: runs COMMAND every 0.2 s until it succeeds.
wait_for() {
    local limit=$1 what=$2 deadline
    shift 2
    deadline=$(($(date +%s) + limit))
    until "$@"; do
        (($(date +%s) < deadline)) || die "timed out after ${limit} s waiting for ${what}"
        sleep 0.2
    done
}

# --- 1. packages --------------------------------------------------------------------------
need=()
command -v munged >/dev/null || need+=(munge)
for c in slurmctld slurmd sbatch; do
    command -v "$c" >/dev/null || { need+=(slurm-wlm) && break; }
done
if ((${#need[@]})); then
    [ "$(id -u)" -eq 0 ] || die "installing ${need[*]} needs root"
    say "installing ${need[*]} (apt)"
    export DEBIAN_FRONTEND=noninteractive DEBCONF_NOWARNINGS=yes
    timeout 300 apt-get update -qq
    timeout 600 apt-get install -y -qq --no-install-recommends munge slurm-wlm >/dev/null
fi
say "slurm-wlm $(dpkg-query -W -f='${Version}' slurm-wlm), munge $(dpkg-query -W -f='${Version}' munge)"

# --- 2. the binary and the job scripts ------------------------------------------------------
say "cargo build --release"
cargo build --release --quiet
bin="$(realpath "${CARGO_TARGET_DIR:-target}")/release/safegpt"
[ -x "$bin" ] || die "no binary at $bin"
docs="$(cat docs/cluster.md)"
for f in scripts/slurm/sweep.sbatch scripts/slurm/merge.sbatch; do
    [[ "$docs" == *"$(cat "$f")"* ]] || die "docs/cluster.md does not show $f as it is"
done
say "docs/cluster.md shows scripts/slurm/sweep.sbatch and merge.sbatch verbatim"

# --- 3. daemons -------------------------------------------------------------------------------
work="$(mktemp -d "${TMPDIR:-/tmp}/safegpt-slurm.XXXXXX")"
chmod 755 "$work"
pids=()
cleanup() {
    local rc=$? pid i
    set +e
    trap - EXIT INT TERM
    if ((${#pids[@]} > 1)); then
        timeout 10 scancel --quiet --user="$(id -un)" 2>/dev/null
        for i in $(seq 1 50); do
            [ -z "$(timeout 5 squeue -h 2>/dev/null)" ] && break
            sleep 0.2
        done
    fi
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        pid=${pids[i]}
        kill -TERM "$pid" 2>/dev/null
        for _ in $(seq 1 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.2
        done
        kill -KILL "$pid" 2>/dev/null
        wait "$pid" 2>/dev/null
    done
    ((${#pids[@]})) && say "stopped daemons ${pids[*]}"
    if ((rc != 0)); then
        for f in "$work"/log/*.log "$work"/logs/*; do
            [ -f "$f" ] && { echo "--- tail of $f"; tail -n 15 "$f"; }
        done
    fi
    if [ -n "${KEEP:-}" ]; then say "kept $work"; else rm -rf "$work"; fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

mkdir -p "$work"/{munge,state,spool,log,logs}
chmod 700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
sock="$work/munge/munge.socket"
munged --foreground --force --key-file="$work/munge/munge.key" --socket="$sock" \
    --pid-file="$work/munge/munged.pid" --seed-file="$work/munge/seed" \
    --log-file="$work/log/munged.log" >"$work/log/munged.log" 2>&1 &
pids+=($!)
wait_for 10 munged bash -c "munge -S '$sock' -n </dev/null | unmunge -S '$sock' >/dev/null 2>&1"

# Two free ports, derived from our PID so that two self-tests do not collide.
port_free() { ! (: </dev/tcp/127.0.0.1/"$1") 2>/dev/null; }
port=$((20000 + ($$ % 10000) * 2))
for _ in $(seq 1 50); do
    port_free "$port" && port_free $((port + 1)) && break
    port=$((port + 2))
done
host="$(hostname -s)"
export SLURM_CONF="$work/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=selftest
SlurmctldHost=${host}(127.0.0.1)
SlurmctldPort=${port}
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=${sock}
StateSaveLocation=${work}/state
SlurmdSpoolDir=${work}/spool
SlurmctldPidFile=${work}/slurmctld.pid
SlurmdPidFile=${work}/slurmd.pid
SlurmctldLogFile=${work}/log/slurmctld.log
SlurmdLogFile=${work}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MailProg=/bin/true
NodeName=${host} NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -c -f "$SLURM_CONF" >>"$work/log/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >>"$work/log/slurmd.log" 2>&1 &
pids+=($!)
node_idle() { [ "$(timeout 5 sinfo -h -N -o %t 2>/dev/null)" = idle ]; }
wait_for 60 "the node to be idle" node_idle
say "Slurm up: munged, slurmctld, slurmd = PIDs ${pids[*]}, ports ${port}/$((port + 1)), node ${host} idle"

# --- 4. the reference and the job array ------------------------------------------------------
scenario="$repo/scenarios/fleet_sweep.scn"
"$bin" sweep "$scenario" "${SWEEP_ARGS[@]}" --jobs 2 --quiet --out "$work/single" 2>"$work/log/single.err"
total=$(find "$work/single/runs" -name 'run-*.json' | wc -l)
say "single-process sweep: $(grep -o '^[0-9]* run(s) of [0-9]*' "$work/log/single.err") into single/"
victim_total=0
for ((i = VICTIM - 1; i < total; i += SHARDS)); do victim_total=$((victim_total + 1)); done

export SAFEGPT="$bin" SCENARIO="$scenario" OUT="$work/results"
# The node has 2 CPUs: one per task instead of the script's 8, and SHARDS tasks instead of 16.
array=$(sbatch --parsable --array="1-${SHARDS}" --cpus-per-task=1 --chdir="$work" \
    scripts/slurm/sweep.sbatch "${SWEEP_ARGS[@]}")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:${array}" --chdir="$work" scripts/slurm/merge.sbatch)
merge=${merge%%;*}
say "submitted: array job ${array} (tasks 1-${SHARDS}), merge job ${merge} (afterok:${array})"

# --- 5. pre-empt one task mid-run --------------------------------------------------------------
vdir="$work/results/shard-${VICTIM}/runs"
task="${array}_${VICTIM}"
state_of() { timeout 5 scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1; }
records_in() { find "$1" -maxdepth 1 -name 'run-*.json' 2>/dev/null | wc -l; }
started() { [ "$(state_of "$task")" = RUNNING ] && (($(records_in "$vdir") >= 1)); }
wait_for 120 "task ${task} to finish its first run" started
n=$(records_in "$vdir")
((n < victim_total)) || die "task ${task} finished all ${victim_total} runs before it could be pre-empted"
scontrol requeue "$task"
say "pre-empted task ${task} with scontrol requeue after ${n} of ${victim_total} runs"
pending() { [ "$(state_of "$task")" = PENDING ]; }
wait_for 30 "task ${task} to be back in the queue" pending
snapshot() { (cd "$vdir" && find . -maxdepth 1 -name 'run-*.json' -printf '%f %T@ ' -exec sha256sum {} \; | awk '{print $1, $2, $3}' | sort); }
settled() {
    snapshot >"$work/before.txt"
    sleep 0.5
    snapshot | cmp -s - "$work/before.txt"
}
wait_for 20 "the killed task's records to settle" settled
before=$(wc -l <"$work/before.txt")
say "task ${task}: state PENDING, ${before} of ${victim_total} run records on disk, restart count $(timeout 5 scontrol show job "$task" | sed -n 's/.*Restarts=\([0-9]*\).*/\1/p')"
# A requeued job waits cred_expire (120 s) before it may start again; let it start now.
scontrol update JobId="$task" StartTime=now

# --- 6. wait for the merge and compare ---------------------------------------------------------
finished() { case "$(state_of "$merge")" in COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY) true ;; *) false ;; esac; }
wait_for 300 "merge job ${merge}" finished
timeout 5 scontrol show job "$array" | sed -n 's/^JobId=\([0-9]*\) ArrayJobId=\([0-9]*\) ArrayTaskId=\([0-9]*\).*/\2_\3/p' >"$work/tasks.txt"
for t in $(cat "$work/tasks.txt"); do
    s=$(state_of "$t")
    [ "$s" = COMPLETED ] || die "array task $t ended $s"
done
[ "$(state_of "$merge")" = COMPLETED ] || die "merge job ${merge} ended $(state_of "$merge")"
say "array job ${array}: $(wc -l <"$work/tasks.txt") tasks COMPLETED; merge job ${merge} COMPLETED"
timeout 5 scontrol show job "$array" | sed -n 's/^JobId=\([0-9]*\) ArrayJobId=[0-9]* ArrayTaskId=\([0-9]*\).*/\2 \1/p' |
    sort -n | awk '{printf "task %s = job %s, ", $1, $2} END {print ""}' | sed 's/, $//; s/^/    /'

snapshot >"$work/after.txt"
after=$(wc -l <"$work/after.txt")
kept=$(comm -12 "$work/before.txt" "$work/after.txt" | wc -l)
redone=$((before - kept))
fresh=$((after - kept))
say "task ${task} resumed: ${before} records before, ${after} after: ${kept} kept untouched (same mtime and SHA-256), ${redone} redone, ${fresh} run after the requeue"
grep -h "run(s) of" "$work/logs/sweep-${VICTIM}.out" | sed 's/^/    log: /'
((redone == 0)) || die "${redone} finished run(s) were run again"
((after == victim_total && fresh == victim_total - before)) || die "the resumed task holds ${after} of ${victim_total} runs"

files=$(find "$work/single" -type f | wc -l)
if diff -r "$work/single" "$work/results/all" >"$work/diff.txt"; then
    say "byte comparison: results/all and single/ hold the same ${files} files, byte for byte (diff -r)"
else
    head -n 20 "$work/diff.txt"
    die "the merged folder differs from the single-process sweep"
fi
say "PASS"
