#!/usr/bin/env bash
# The render-farm recipes on a real Slurm: a one-node cluster on this machine (Debian's
# slurmctld, slurmd and munge, as root, proctrack/linuxproc and task/none), private to this
# run (its own munge key and socket, config, ports, state and logs in a temporary folder).
# It submits
#   (a) deploy/slurm/render-array.sbatch over 8 frames of an animated scene;
#   (b) deploy/slurm/submit-tiles.sh: 4 tiles of a still and a merge job (afterok);
#   (c) one frame made long (--repeat), scancel-ed while it renders, then the array again;
# and checks that every frame is pixel-identical to a local render of that frame, that the
# merged still is the local full render, that the killed task left no file (not even a
# partial or temporary one), and that the resubmitted array (--skip-existing) rendered that
# frame and left the others alone. Every wait has a deadline; the daemons it started are
# stopped on exit, whatever happens.
#
#   .ci/slurm_test.sh [path/to/specula]     # default target/release/specula; needs root
#
# SLURM_TEST_KEEP=1 keeps the temporary folder (logs, images) for a look afterwards.
# SLURM_TEST_BENCH=1 then also measures frames per minute of a 120-frame 1920x1080
# animation (examples/turntable.toml made 120 frames long): the array job on this one-node
# cluster (one task per CPU, one thread each; one frame a task, and 10-frame chunks with
# FRAMES_PER_TASK=10) against a plain shell loop over --frame (one process at a time, a
# thread per CPU). For BENCHMARKS.md; not part of CI.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
root=$(pwd)

specula=$(realpath "${1:-target/release/specula}")
[[ -x $specula ]] || { echo "slurm_test: no specula binary at $specula (cargo build --release)" >&2; exit 1; }
if [[ $(id -u) -ne 0 ]]; then
    echo "slurm_test: skipped: a private Slurm cluster needs root (run as root to test the farm recipes)"
    exit 0
fi

say() { echo "slurm_test: $*"; }
fail() { echo "slurm_test: FAILED: $*" >&2; exit 1; }

# Slurm and munge from Debian, if missing.
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
    ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurmctld, slurmd, slurm-client, munge"
    export DEBIAN_FRONTEND=noninteractive
    pkgs=(slurmctld slurmd slurm-client munge)
    timeout 600 apt-get install -y --no-install-recommends "${pkgs[@]}" >/dev/null ||
        { timeout 300 apt-get update >/dev/null && timeout 600 apt-get install -y --no-install-recommends "${pkgs[@]}" >/dev/null; } ||
        fail "cannot install ${pkgs[*]}"
fi

work=$(mktemp -d /tmp/specula-slurm.XXXXXX)
chmod 755 "$work"
cleanup() {
    local rc=$?
    # Jobs still queued (after a failure) are cancelled before their daemons stop.
    if [[ -s $work/jobs ]]; then
        timeout 20 scancel $(cat "$work/jobs") 2>/dev/null || true
    fi
    # Only the daemons this run started, by their pid files.
    for d in slurmd slurmctld munged; do
        if [[ -s $work/$d.pid ]]; then
            local pid
            pid=$(cat "$work/$d.pid")
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
        fi
    done
    if [[ $rc -ne 0 ]]; then
        for log in slurmctld slurmd munged; do
            [[ -f $work/$log.log ]] && { echo "--- $log.log (last lines)"; tail -n 15 "$work/$log.log"; }
        done
        for log in "$work"/logs/*.log; do
            [[ -f $log ]] && { echo "--- $log"; tail -n 5 "$log"; }
        done
    fi
    if [[ ${SLURM_TEST_KEEP:-0} == 1 ]]; then
        say "kept $work"
    else
        rm -rf "$work"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# Waits up to $1 seconds for the command after it to succeed.
wait_for() {
    local limit=$1
    shift
    local deadline=$((SECONDS + limit))
    until "$@"; do
        ((SECONDS < deadline)) || return 1
        sleep 0.5
    done
}

# munge: a fresh key and a private socket.
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none
chmod 600 "$work/munge.key"
munged --force --key-file="$work/munge.key" --socket="$work/munge.sock" \
    --pid-file="$work/munged.pid" --log-file="$work/munged.log" --seed-file="$work/munged.seed"
wait_for 20 test -S "$work/munge.sock" || fail "munged did not start"

host=$(hostname -s)
# Two free ports next to each other (for slurmctld and slurmd), so that a run never meets
# another cluster on this machine.
port=${SLURM_TEST_PORT:-$(python3 -c '
import socket
for p in range(16817, 17817, 2):
    try:
        for q in (p, p + 1):
            socket.socket().bind(("", q))
    except OSError:
        continue
    print(p)
    break
')}
[[ -n $port ]] || fail "no two free ports in 16817-17817"
mkdir -p "$work/state" "$work/spool" "$work/logs"
cat >"$work/slurm.conf" <<EOF
ClusterName=specula-ci
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge.sock
SlurmUser=root
SlurmdUser=root
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
MailProg=/bin/true
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
KillWait=2
MinJobAge=600
NodeName=$host CPUs=2 RealMemory=1000 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$work/slurm.conf
slurmctld -i
slurmd -N "$host"
node_idle() { [[ $(sinfo -h -n "$host" -o %T 2>/dev/null) == idle ]]; }
wait_for 60 node_idle || fail "node $host is not idle after 60 s: $(sinfo -h -o '%T %E' 2>&1)"
say "one-node cluster up on $host: $(sinfo -h -o '%P %D %c CPUs %T')"

export SPECULA=$specula
# The job's state (COMPLETED, RUNNING, ...), from the controller.
job_state() { scontrol show job -o "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -n 1 | cut -d= -f2; }
# True when no task of the job is pending or running.
job_done() { ! squeue -h -j "$1" 2>/dev/null | grep -q .; }
# Waits for a job (every task of an array) to leave the queue, then demands COMPLETED.
wait_job() {
    local job=$1 limit=$2
    wait_for "$limit" job_done "$job" || fail "job $job still queued after $limit s: $(squeue -j "$job" 2>&1)"
    local states
    states=$(scontrol show job -o "$job" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c | tr '\n' ' ')
    [[ $states =~ ^\ *[0-9]+\ JobState=COMPLETED\ $ ]] || fail "job $job: $states"
}
submit() {
    local id
    id=$(sbatch --parsable "$@") || fail "sbatch $*"
    id=${id%%;*}
    echo "$id" >>"$work/jobs"
    echo "$id"
}
same_pixels() { python3 "$root/.ci/same_pixels.py" "$@" || fail "pixels differ: $*"; }

scene=$root/examples/orbit.toml
size=(--width 320 --height 240)

# (a) 8 frames, one per array task.
mkdir -p "$work/frames" "$work/local"
job=$(submit --array=0-7 --output="$work/logs/frames-%a.log" "$root/deploy/slurm/render-array.sbatch" \
    "$scene" "$work/frames/frame_####.png" "${size[@]}")
wait_job "$job" 300
"$specula" render "$scene" --frame 0..7 -o "$work/local/frame_####.png" "${size[@]}" --quiet
for f in $(seq 0 7); do
    n=$(printf %04d "$f")
    same_pixels "$work/frames/frame_$n.png" "$work/local/frame_$n.png"
done
say "(a) array job $job: 8 frames, each pixel-identical to a local render"

# (b) 4 tiles of a still whose tile borders do not line up with 128-pixel tiles, and a merge
# job that runs after them.
still=$root/examples/default.toml
ids=$("$root/deploy/slurm/submit-tiles.sh" "$still" 333 251 2 2 "$work/still.png") ||
    fail "deploy/slurm/submit-tiles.sh"
read -r tiles_job merge_job <<<"$ids"
echo "$tiles_job $merge_job" >>"$work/jobs"
wait_job "$tiles_job" 300
wait_job "$merge_job" 120
"$specula" render "$still" --width 333 --height 251 -o "$work/still_local.png" --quiet
same_pixels "$work/still.png" "$work/still_local.png"
[[ $(find "$work/still.tiles" -name 'tile_*.png' | wc -l) -eq 4 ]] || fail "expected 4 tiles in $work/still.tiles"
say "(b) tiles job $tiles_job + merge job $merge_job (afterok): the merged still is the local render"

# (c) A task killed mid-frame, then the array resubmitted.
mkdir -p "$work/resume"
for f in 0 1 2 3 4 6 7; do
    cp -p "$work/frames/frame_000$f.png" "$work/resume/"
done
touch -d '2001-01-01' "$work"/resume/*.png
job=$(submit --array=5 --output="$work/logs/kill-%a.log" "$root/deploy/slurm/render-array.sbatch" \
    "$scene" "$work/resume/frame_####.png" "${size[@]}" --repeat 100000)
running() { [[ $(job_state "${job}_5") == RUNNING ]]; }
wait_for 60 running || fail "task ${job}_5 did not start: $(squeue -j "$job" 2>&1)"
sleep 3
[[ $(job_state "${job}_5") == RUNNING ]] || fail "task ${job}_5 ended before it was cancelled"
scancel "${job}_5"
wait_for 60 job_done "$job" || fail "task ${job}_5 still queued after scancel"
[[ $(job_state "${job}_5") == CANCELLED ]] || fail "task ${job}_5: $(job_state "${job}_5"), expected CANCELLED"
left=$(ls -A "$work/resume")
expected=$(printf 'frame_%04d.png\n' 0 1 2 3 4 6 7)
[[ $left == "$expected" ]] || fail "after scancel, $work/resume holds: $left"
job=$(submit --array=0-7 --output="$work/logs/resume-%a.log" "$root/deploy/slurm/render-array.sbatch" \
    "$scene" "$work/resume/frame_####.png" "${size[@]}")
wait_job "$job" 300
same_pixels "$work/resume/frame_0005.png" "$work/local/frame_0005.png"
for f in 0 1 2 3 4 6 7; do
    [[ $(stat -c %Y "$work/resume/frame_000$f.png") == $(date -d 2001-01-01 +%s) ]] ||
        fail "the resubmitted array rewrote frame $f (--skip-existing)"
done
say "(c) scancel mid-frame left no file; the resubmitted array $job rendered only frame 5"
say "passed"

if [[ ${SLURM_TEST_BENCH:-0} == 1 ]]; then
    sed 's/^frames = 72$/frames = 120/' "$root/examples/turntable.toml" >"$work/turntable120.toml"
    grep -q '^frames = 120$' "$work/turntable120.toml" || fail "bench: cannot make turntable.toml 120 frames"
    hd=(--width 1920 --height 1080)
    mkdir -p "$work/bench_slurm" "$work/bench_loop"
    start=$EPOCHREALTIME
    job=$(submit --array=0-119 --output="$work/logs/bench-%a.log" "$root/deploy/slurm/render-array.sbatch" \
        "$work/turntable120.toml" "$work/bench_slurm/frame_####.png" "${hd[@]}")
    wait_job "$job" 1800
    slurm_s=$(python3 -c "print(round($EPOCHREALTIME - $start, 1))")
    mkdir -p "$work/bench_chunks"
    start=$EPOCHREALTIME
    job=$(FRAMES_PER_TASK=10 submit --array=0-11 --output="$work/logs/chunks-%a.log" \
        "$root/deploy/slurm/render-array.sbatch" "$work/turntable120.toml" \
        "$work/bench_chunks/frame_####.png" "${hd[@]}")
    wait_job "$job" 1800
    chunks_s=$(python3 -c "print(round($EPOCHREALTIME - $start, 1))")
    [[ $(find "$work/bench_chunks" -name 'frame_*.png' | wc -l) -eq 120 ]] || fail "bench: chunks did not write 120 frames"
    start=$EPOCHREALTIME
    for f in $(seq 0 119); do
        "$specula" render "$work/turntable120.toml" --frame "$f" -o "$work/bench_loop/frame_####.png" "${hd[@]}" --quiet
    done
    loop_s=$(python3 -c "print(round($EPOCHREALTIME - $start, 1))")
    for f in 0 59 119; do
        n=$(printf %04d "$f")
        same_pixels "$work/bench_slurm/frame_$n.png" "$work/bench_loop/frame_$n.png"
        same_pixels "$work/bench_chunks/frame_$n.png" "$work/bench_loop/frame_$n.png"
    done
    say "bench: 120 frames 1920x1080: slurm array $slurm_s s ($(python3 -c "print(round(7200 / $slurm_s, 1))") frames/min), 10-frame chunks $chunks_s s ($(python3 -c "print(round(7200 / $chunks_s, 1))") frames/min), shell loop $loop_s s ($(python3 -c "print(round(7200 / $loop_s, 1))") frames/min)"
fi
