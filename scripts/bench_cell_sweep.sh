#!/usr/bin/env bash
# Cell-side sweep of the two dilute benchmark cases (disks phi = 5e-4, N = 6400; spheres
# phi = 5e-4, N = 1e4): collisions/s and events per collision against the cell side, the data
# of the crossing/pair-test cost model in the README ("Against the targets of issue 11").
#
#   scripts/bench_cell_sweep.sh [HAFF_BINARY]
set -euo pipefail
haff=${1:-target/release/haff}
[[ -x "$haff" ]] || { echo "bench_cell_sweep.sh: $haff is not an executable" >&2; exit 2; }
"$haff" bench md --dim 2 --phi 5e-4 --n 6400 --alpha 1 | sed -n '1,4p'
for side in 28 40 56 80 113; do
    "$haff" bench md --dim 2 --phi 5e-4 --n 6400 --alpha 1 --cell-side "$side" | grep '^ 2 '
done
for side in 5 6.5 7.8 10 13; do
    "$haff" bench md --dim 3 --phi 5e-4 --n 10000 --alpha 1 --collisions-per-particle 10 \
        --cell-side "$side" | grep '^ 3 '
done
