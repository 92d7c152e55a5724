#!/usr/bin/env bash
# The shipped Slurm recipe on a real Slurm (issue 10): Debian's slurmctld, slurmd and munge,
# installed if missing, started here as a one-node cluster in a temporary directory, and
# stopped by PID at the end.
#
# 1. studies/quick.json as a 4-task array (studies/slurm/korayem2013-array.sbatch) plus the
#    merge job (studies/slurm/merge.sbatch, afterok): the report must equal a single-machine
#    run's, apart from `run` and `provenance`, and the analysis must compute nothing.
# 2. quick.json at N = 128 (so a shard runs long enough to be caught midway) as a 2-task
#    array; shard 0's flexsa is killed (SIGKILL) midway, the task fails, is resubmitted
#    alone (FLEXSA_SHARDS=2) and resumes its store; merged, the report again equals a
#    single-machine run's.
# 3. A non-contiguous array (--array=0,2) is refused by --shard slurm.
#
# It leaves the machine as it found it: daemons stopped by PID, the temporary directory
# removed, /usr/sbin/policy-rc.d restored, and the packages (and the users their scripts
# made) it installed purged again, unless FLEXSA_SLURM_KEEP_PACKAGES=1.
# Settings: FLEXSA_BIN [target/release/flexsa, built if missing], FLEXSA_SLURM_TIMEOUT
# (seconds to wait for each phase's jobs) [300].
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
bin=${FLEXSA_BIN:-$root/target/release/flexsa}
timeout=${FLEXSA_SLURM_TIMEOUT:-300}
started=$(date +%s)
log() { echo "slurm.sh [$(($(date +%s) - started)) s]: $*"; }
fail() {
    echo "slurm.sh: FAILED: $*" >&2
    exit 1
}

if [ ! -x "$bin" ]; then
    (cd "$root" && cargo build --release)
fi
command -v python3 >/dev/null || fail "python3 is needed to compare the JSON reports"

work=$(mktemp -d /tmp/flexsa-slurm.XXXXXX)
pids=()
policy_backup=
installed=()
users_before=$(cut -d: -f1 /etc/passwd | sort)
groups_before=$(cut -d: -f1 /etc/group | sort)

cleanup() {
    local rc=$?
    set +e
    if [ -n "${SLURM_CONF:-}" ] && [ -f "$SLURM_CONF" ] && command -v scancel >/dev/null; then
        scancel --quiet --full $(squeue -h -o %A 2>/dev/null) 2>/dev/null
    fi
    # Daemons in reverse order of start: slurmd, slurmctld, munged; TERM, then KILL.
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        local pid=${pids[i]}
        kill -TERM "$pid" 2>/dev/null
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
        kill -KILL "$pid" 2>/dev/null
        wait "$pid" 2>/dev/null
    done
    if [ ${#installed[@]} -gt 0 ] && [ "${FLEXSA_SLURM_KEEP_PACKAGES:-0}" != 1 ]; then
        log "purging the packages this test installed: ${installed[*]}"
        DEBIAN_FRONTEND=noninteractive apt-get purge -y -qq "${installed[@]}" >"$work/purge.log" 2>&1 \
            || cat "$work/purge.log" >&2
        # Only the accounts these packages' scripts make (another install may run meanwhile).
        for u in $(comm -13 <(echo "$users_before") <(cut -d: -f1 /etc/passwd | sort) | grep -xE 'munge|slurm'); do
            userdel "$u" 2>/dev/null
        done
        for g in $(comm -13 <(echo "$groups_before") <(cut -d: -f1 /etc/group | sort) | grep -xE 'munge|slurm'); do
            groupdel "$g" 2>/dev/null
        done
    fi
    if [ -n "$policy_backup" ]; then
        if [ "$policy_backup" = none ]; then
            rm -f /usr/sbin/policy-rc.d
        else
            cp -p "$policy_backup" /usr/sbin/policy-rc.d
        fi
    fi
    if [ $rc -ne 0 ]; then
        for f in "$work"/*.log "$work"/run*/*.out; do
            [ -f "$f" ] && { echo "--- $f (last lines)"; tail -n 15 "$f"; } >&2
        done
    fi
    rm -rf "$work"
    log "done, exit $rc"
    exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# --- install what is missing, no service started by the packages' scripts
missing=()
for p in munge slurmctld slurmd slurm-client; do
    dpkg-query -W -f '${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    log "installing ${missing[*]}"
    if [ -e /usr/sbin/policy-rc.d ]; then
        policy_backup=$work/policy-rc.d.saved
        cp -p /usr/sbin/policy-rc.d "$policy_backup"
    else
        policy_backup=none
    fi
    printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d
    chmod 755 /usr/sbin/policy-rc.d
    before=$(dpkg-query -W -f '${Package}\n' | sort)
    apt-get update -qq >"$work/apt.log" 2>&1 || { cat "$work/apt.log" >&2; fail "apt-get update"; }
    planned=$(apt-get install -s --no-install-recommends "${missing[@]}" 2>/dev/null \
        | awk '/^Inst /{print $2}' | sort)
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" \
        >>"$work/apt.log" 2>&1 || { cat "$work/apt.log" >&2; fail "apt-get install"; }
    # Purged at the end: new since the install and in apt's plan for it (not what another
    # install on this machine brought meanwhile).
    mapfile -t installed < <(comm -12 <(echo "$planned") \
        <(comm -13 <(echo "$before") <(dpkg-query -W -f '${Package}\n' | sort)))
fi

# --- munge, with its own key, socket, pid and log here
if command -v mungekey >/dev/null; then
    mungekey --create --keyfile="$work/munge.key" >/dev/null
else
    dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none
fi
chmod 600 "$work/munge.key"
/usr/sbin/munged --foreground --force --key-file="$work/munge.key" \
    --socket="$work/munge.socket" --pid-file="$work/munged.pid" \
    --log-file="$work/munged.log" --seed-file="$work/munged.seed" >"$work/munged.out.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$work/munge.socket" ] && break; sleep 0.1; done
[ -S "$work/munge.socket" ] || fail "munged did not start"

# --- a one-node cluster on this machine
host=$(hostname -s)
cpus=$(nproc)
port=$((20000 + $$ % 20000))
mkdir -p "$work/state" "$work/spool"
export SLURM_CONF=$work/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=flexsatest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge.socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
MailProg=/bin/true
MinJobAge=3600
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=flexsa Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
/usr/sbin/slurmctld -D -c -f "$SLURM_CONF" >"$work/slurmctld.out.log" 2>&1 &
pids+=($!)
/usr/sbin/slurmd -D -N "$host" -f "$SLURM_CONF" >"$work/slurmd.out.log" 2>&1 &
pids+=($!)
for _ in $(seq 300); do
    state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 0.2
done
[ "$state" = idle ] || fail "the node did not come up (state: ${state:-none})"
log "slurmctld, slurmd and munged are up ($cpus CPUs, port $port)"

job_state() { scontrol -o show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2 | sort -u | tr '\n' ' '; }

# Waits until job $1 (every task of an array) has ended; fails after $timeout s.
wait_job() {
    local deadline=$(($(date +%s) + timeout))
    while [ -n "$(squeue -h -j "$1" -o %i 2>/dev/null)" ]; do
        [ "$(date +%s)" -lt "$deadline" ] || fail "job $1 still not finished after $timeout s: $(job_state "$1")"
        sleep 0.5
    done
}

# Fails unless reports $1 and $2 are identical apart from run and provenance.
same_report() {
    python3 - "$1" "$2" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for r in (a, b):
    r.pop("run"); r.pop("provenance")
if a != b:
    diff = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    sys.exit(f"the reports differ in: {', '.join(diff)}")
PY
}

export FLEXSA=$bin
array=$root/studies/slurm/korayem2013-array.sbatch
merge=$root/studies/slurm/merge.sbatch

# --- 1: a 4-task array and the merge
run1=$work/run1
mkdir -p "$run1"
export FLEXSA_STUDY=$root/studies/quick.json FLEXSA_DIR=$run1/shards FLEXSA_REPORT=$run1/quick.report.json
t0=$(date +%s.%N)
jid=$(sbatch --parsable --array=0-3 --cpus-per-task=1 --chdir="$run1" \
    --output="$run1/shard-%a.out" "$array")
mid=$(sbatch --parsable --dependency=afterok:"$jid" --cpus-per-task="$cpus" --chdir="$run1" \
    --output="$run1/merge.out" "$merge")
log "phase 1: array job $jid (4 tasks), merge job $mid"
wait_job "$jid"
wait_job "$mid"
t1=$(date +%s.%N)
[ "$(job_state "$jid")" = "COMPLETED " ] || fail "array job $jid: $(job_state "$jid")"
[ "$(job_state "$mid")" = "COMPLETED " ] || fail "merge job $mid: $(job_state "$mid")"
grep -q "0 computed, 896 reused from the store" "$run1/merge.out" \
    || fail "the analysis of the merged store computed evaluations: $(tail -n 3 "$run1/merge.out")"
"$bin" run "$FLEXSA_STUDY" --no-store -o "$run1/single.report.json" --threads "$cpus" --quiet 2>/dev/null
same_report "$run1/quick.report.json" "$run1/single.report.json" \
    || fail "phase 1: the cluster's report is not the single-machine report"
log "phase 1 passed: 4 shards merged, report identical to the single-machine run apart from run and provenance (array and merge $(python3 -c "print(f'{$t1 - $t0:.1f}')") s)"

# --- 2: a shard killed midway, resubmitted, resumed
run2=$work/run2
mkdir -p "$run2"
sed 's/"base_samples": 64/"base_samples": 128/' "$root/studies/quick.json" >"$run2/quick128.json"
export FLEXSA_STUDY=$run2/quick128.json FLEXSA_DIR=$run2/shards FLEXSA_REPORT=$run2/quick128.report.json
store0=$FLEXSA_DIR/quick.shard-0-of-2.flexsa.sqlite
jid=$(sbatch --parsable --array=0-1 --cpus-per-task=1 --chdir="$run2" \
    --output="$run2/shard-%a.out" "$array")
log "phase 2: array job $jid (2 tasks of 896 designs); killing shard 0 midway"
deadline=$(($(date +%s) + timeout))
done_rows=0
while :; do
    [ "$(date +%s)" -lt "$deadline" ] || fail "shard 0 stored nothing in $timeout s"
    if [ -f "$store0" ]; then
        done_rows=$("$bin" status "$store0" 2>/dev/null | sed -n 's/^\([0-9]*\) of [0-9]* designs finished.*/\1/p' || true)
        [ "${done_rows:-0}" -gt 0 ] && break
    fi
    sleep 0.1
done
pid=$(cat "$FLEXSA_DIR/.quick.shard-0-of-2.flexsa.sqlite.lock")
kill -KILL "$pid"
log "killed flexsa (pid $pid) of shard 0 with $done_rows of 896 designs stored"
wait_job "$jid"
[ "$(job_state "${jid}_0")" = "FAILED " ] || fail "the killed task is $(job_state "${jid}_0"), not FAILED"
[ "$(job_state "${jid}_1")" = "COMPLETED " ] || fail "task 1: $(job_state "${jid}_1")"
stored=$("$bin" status "$store0" | sed -n 's/^\([0-9]*\) of [0-9]* designs finished.*/\1/p')
[ "$stored" -gt 0 ] && [ "$stored" -lt 896 ] || fail "shard 0 holds $stored designs after the kill"
rid=$(sbatch --parsable --array=0 --export=ALL,FLEXSA_SHARDS=2 --cpus-per-task=1 --chdir="$run2" \
    --output="$run2/rerun-%a.out" "$array")
mid=$(sbatch --parsable --dependency=afterok:"$rid" --cpus-per-task="$cpus" --chdir="$run2" \
    --output="$run2/merge.out" "$merge")
wait_job "$rid"
wait_job "$mid"
[ "$(job_state "$mid")" = "COMPLETED " ] || fail "merge job $mid: $(job_state "$mid")"
resumed=$(grep -o "[0-9]* computed, [0-9]* reused" "$run2/rerun-0.out" || true)
[ "$resumed" = "$((896 - stored)) computed, $stored reused" ] \
    || fail "the resubmitted shard did not resume its store: ${resumed:-$(tail -n 2 "$run2/rerun-0.out")}"
"$bin" run "$FLEXSA_STUDY" --no-store -o "$run2/single.report.json" --threads "$cpus" --quiet 2>/dev/null
same_report "$run2/quick128.report.json" "$run2/single.report.json" \
    || fail "phase 2: the report after the resubmission is not the single-machine report"
log "phase 2 passed: the resubmitted shard resumed its store ($resumed), report identical to the single-machine run"

# --- 3: a non-contiguous array is refused
run3=$work/run3
mkdir -p "$run3"
export FLEXSA_STUDY=$root/studies/quick.json FLEXSA_DIR=$run3/shards
jid=$(sbatch --parsable --array=0,2 --cpus-per-task=1 --chdir="$run3" --output="$run3/shard-%a.out" "$array")
wait_job "$jid"
[ "$(job_state "$jid")" = "FAILED " ] || fail "the non-contiguous array ended $(job_state "$jid")"
grep -q "the array is not contiguous" "$run3/shard-0.out" || fail "no contiguity error: $(cat "$run3/shard-0.out")"
log "phase 3 passed: --array=0,2 refused ($(grep -o 'not contiguous[^;]*' "$run3/shard-0.out"))"
log "all passed in $(($(date +%s) - started)) s"
