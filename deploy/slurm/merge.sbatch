#!/usr/bin/env bash
# Assembles the tiles of render-tiles.sbatch into the full image (submitted by
# submit-tiles.sh with --dependency=afterok on the tile array).
#
#   sbatch --dependency=afterok:TILES_JOB deploy/slurm/merge.sbatch TILE_DIR OUT.png
#
# `specula merge` refuses gaps, overlaps and tiles of other images, and writes OUT.png
# atomically.
#SBATCH --job-name=specula-merge
#SBATCH --output=specula-merge-%j.log
set -euo pipefail

if [[ $# -ne 2 ]]; then
    echo "usage: sbatch $0 TILE_DIR OUT.png" >&2
    exit 2
fi
shopt -s nullglob
tiles=("$1"/tile_*.png)
if [[ ${#tiles[@]} -eq 0 ]]; then
    echo "$0: no tiles in $1" >&2
    exit 2
fi
exec "${SPECULA:-specula}" merge "${tiles[@]}" -o "$2"
