#!/usr/bin/env bash
# Renders a still as COLS x ROWS tiles on Slurm and merges them once every tile succeeded:
#
#   deploy/slurm/submit-tiles.sh SCENE WIDTH HEIGHT COLS ROWS OUT.png [RENDER OPTIONS...]
#
# The tiles and the jobs' logs go to OUT.tiles/ (next to OUT.png, on storage the nodes
# share). Prints the two
# job ids (tiles, merge). sbatch options come from the environment (SBATCH_PARTITION,
# SBATCH_ACCOUNT, ...); $SPECULA is passed on to the jobs.
set -euo pipefail

if [[ $# -lt 6 ]]; then
    echo "usage: $0 SCENE WIDTH HEIGHT COLS ROWS OUT.png [RENDER OPTIONS...]" >&2
    exit 2
fi
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
scene=$1 width=$2 height=$3 cols=$4 rows=$5 out=$6
shift 6
tiles="${out%.png}.tiles"
mkdir -p "$tiles"
tiles_job=$(sbatch --parsable --array="0-$((cols * rows - 1))" --output="$tiles/tiles-%A_%a.log" \
    "$here/render-tiles.sbatch" "$scene" "$width" "$height" "$cols" "$rows" "$tiles" "$@")
tiles_job=${tiles_job%%;*}
merge_job=$(sbatch --parsable --dependency="afterok:$tiles_job" --output="$tiles/merge-%j.log" \
    "$here/merge.sbatch" "$tiles" "$out")
merge_job=${merge_job%%;*}
echo "$tiles_job $merge_job"
