#!/usr/bin/env bash
# One frame of an animation per Slurm array task: task N renders frame N.
#
#   sbatch --array=0-119 deploy/slurm/render-array.sbatch SCENE OUT_PATTERN [RENDER OPTIONS...]
#
# OUT_PATTERN names the frames with a run of `#` for the zero-padded frame number
# (out/frame_####.png); its directory must exist and be shared by the nodes. Options after it
# go to `specula render` (--width, --height, --kernel, --crop, ...). Runs $SPECULA if set,
# else `specula` from PATH, with one thread per CPU Slurm gave the task (--cpus-per-task).
# Frames are written atomically and existing ones are left alone (--skip-existing), so
# resubmitting the same array after a failure, a preemption or an scancel renders only the
# frames that are missing.
#
# FRAMES_PER_TASK=K (in the environment of sbatch) makes task N render the chunk of frames
# N*K .. N*K+K-1 in one process (--frame A..B), for frames so quick that starting a task
# costs more than rendering: `FRAMES_PER_TASK=10 sbatch --array=0-11 ...` for 120 frames.
# K must divide the frame count: a chunk past the scene's last frame is an error.
#SBATCH --job-name=specula-frames
#SBATCH --output=specula-frames-%A_%a.log
set -euo pipefail

if [[ $# -lt 2 ]]; then
    echo "usage: sbatch --array=0-119 $0 SCENE OUT_PATTERN [RENDER OPTIONS...]" >&2
    exit 2
fi
scene=$1
out=$2
shift 2
task=${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=FIRST-LAST}
per=${FRAMES_PER_TASK:-1}
first=$((task * per)) last=$((task * per + per - 1))

exec "${SPECULA:-specula}" render "$scene" --frame "$first..$last" -o "$out" --skip-existing \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet "$@"
