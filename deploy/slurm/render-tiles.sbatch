#!/usr/bin/env bash
# One tile of a still per Slurm array task: the WIDTH x HEIGHT image cut into a COLS x ROWS
# grid, task I renders tile I (row I / COLS, column I % COLS) with --crop into
# TILE_DIR/tile_IIII.png. `specula merge TILE_DIR/tile_*.png -o full.png` (merge.sbatch)
# assembles them; submit-tiles.sh submits both, the merge after the tiles (afterok).
#
#   sbatch --array=0-$((COLS * ROWS - 1)) deploy/slurm/render-tiles.sbatch \
#       SCENE WIDTH HEIGHT COLS ROWS TILE_DIR [RENDER OPTIONS...]
#
# Runs $SPECULA if set, else `specula` from PATH. Tiles are written atomically and existing
# ones are left alone (--skip-existing): a resubmitted array renders only missing tiles.
#SBATCH --job-name=specula-tiles
#SBATCH --output=specula-tiles-%A_%a.log
set -euo pipefail

if [[ $# -lt 6 ]]; then
    echo "usage: sbatch --array=0-N $0 SCENE WIDTH HEIGHT COLS ROWS TILE_DIR [RENDER OPTIONS...]" >&2
    exit 2
fi
scene=$1 width=$2 height=$3 cols=$4 rows=$5 dir=$6
shift 6
i=${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-N}
if (( i >= cols * rows )); then
    echo "$0: task $i is past the $cols x $rows grid (tasks 0-$((cols * rows - 1)))" >&2
    exit 2
fi
col=$((i % cols)) row=$((i / cols))
# Columns and rows split as evenly as integers allow; the windows cover the image exactly.
x0=$((col * width / cols)) x1=$(((col + 1) * width / cols))
y0=$((row * height / rows)) y1=$(((row + 1) * height / rows))

exec "${SPECULA:-specula}" render "$scene" --width "$width" --height "$height" \
    --crop "$x0,$y0,$x1,$y1" -o "$(printf '%s/tile_%04d.png' "$dir" "$i")" --skip-existing \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet "$@"
