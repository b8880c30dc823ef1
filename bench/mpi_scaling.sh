#!/bin/sh
# mpi_scaling.sh - MPI rendering on this machine: wall time of 1 vs 2 ranks
# with 1 render thread each (built-in scene), and per-tile overhead as tiles/s
# on bench/empty.ray (no objects: every ray misses, so the time is hand-out,
# messages and copies). Usage: bench/mpi_scaling.sh [PRISM_BIN]
# (default build/prism). Needs a prism built with MPI and mpirun. docs/mpi.md.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
bin=${1:-$here/../build/prism}
[ -x "$bin" ] || { echo "no prism binary at $bin (pass its path)" >&2; exit 2; }
command -v mpirun >/dev/null || { echo "mpirun not found (apt-get install openmpi-bin)" >&2; exit 2; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
W=${W:-640} H=${H:-480} SPP=${SPP:-16} REPS=${REPS:-3}

# best of REPS wall-clock seconds of a command
best() {
    b=
    for _ in $(seq "$REPS"); do
        t0=$(date +%s.%N)
        "$@" >/dev/null 2>&1
        t1=$(date +%s.%N)
        b=$(echo "$t0 $t1 ${b:-1e9}" | awk '{d = $2 - $1; print (d < $3 ? d : $3)}')
    done
    echo "$b"
}

echo "# scaling: built-in scene ${W}x${H}, --spp $SPP, --threads 1 per rank, best of $REPS"
args="render --width $W --height $H --spp $SPP --threads 1 --quiet"
t_plain=$(best "$bin" $args -o "$tmp/plain.pfm")
t1=$(best mpirun --oversubscribe -np 1 "$bin" $args -o "$tmp/np1.pfm")
t2=$(best mpirun --oversubscribe -np 2 "$bin" $args -o "$tmp/np2.pfm")
cmp -s "$tmp/plain.pfm" "$tmp/np1.pfm" && cmp -s "$tmp/plain.pfm" "$tmp/np2.pfm" || { echo "IMAGES DIFFER" >&2; exit 1; }
echo "plain (no mpirun)  ${t_plain}s"
echo "mpirun -np 1       ${t1}s"
echo "mpirun -np 2       ${t2}s"
echo "$t1 $t2" | awk '{printf "speedup np2/np1    %.2fx (ideal 2 on 2 free cores)\n", $1 / $2}'
echo "(images identical to the plain render)"

echo "# per-tile overhead: bench/empty.ray 1024x1024, --spp 1, --threads 1 per rank"
echo "# (time from rank 0's summary line: hand-out to last tile, without mpirun start-up)"
for tile in 32 8 4; do
    for np in 1 2; do
        b=
        for _ in $(seq "$REPS"); do
            line=$(PRISM_MPI_TILE=$tile mpirun --oversubscribe -x PRISM_MPI_TILE -np $np "$bin" render \
                "$here/empty.ray" --width 1024 --height 1024 --threads 1 -o "$tmp/e.pfm" 2>&1 | grep ' tiles of ')
            b=$(echo "$line" | awk -v b="${b:-1e9}" '{for (i = 1; i <= NF; i++) if ($i == "in") t = $(i + 1); print (t < b ? t : b)}')
            n=$(echo "$line" | awk '{print $2}')
        done
        echo "$n $b $tile $np" | awk '{printf "tile %2dx%-2d np %d: %6d tiles in %.3fs = %6.0f tiles/s (%.1f us/tile)\n", $3, $3, $4, $1, $2, $1 / $2, 1e6 * $2 / $1}'
    done
done
t0=$(best mpirun --oversubscribe -np 2 "$bin" render "$here/empty.ray" --width 1 --height 1 --threads 1 --quiet -o "$tmp/e.pfm")
echo "mpirun -np 2 start-up + 1-pixel render (wall): ${t0}s"
