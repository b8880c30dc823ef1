#!/bin/sh
# bench/kernel_instructions.sh - instructions per ray of Prism's triangle
# kernel and of Embree's, counted by callgrind on the same slice of the shared
# harness's ray sets (bench/run.sh makes them). The repeatable measure on a
# loaded machine, where wall-clock ratios of a few percent are noise; but not
# a time: a change can save instructions and still cost time (memory, the
# compiler's register allocation), so confirm any gain with pinned A/B timings.
# Valgrind has no AVX-512: both sides count their AVX2 compilations.
# Environment: BUILD (default build/), OUT (bench/run.sh's, default
# $BUILD/bench-embree), LIST (meshes, default bunny dragon crytek_sponza),
# KINDS (primary diffuse shadow), N (rays per slice, default 65536, taken from
# the middle of each set), PACKETS=1 (Prism's packet kernel too), EMBREE=0
# (skip Embree).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
SHARED=${SHARED:-$ROOT/../shared}
OUT=${OUT:-$BUILD/bench-embree}
LIST=${LIST:-"bunny dragon crytek_sponza"}
KINDS=${KINDS:-"primary diffuse shadow"}
N=${N:-65536}
PACKETS=${PACKETS:-0}
EMBREE=${EMBREE:-1}
command -v valgrind >/dev/null || { echo "kernel_instructions.sh: needs valgrind" >&2; exit 2; }
[ -x "$BUILD/prism" ] || { echo "kernel_instructions.sh: no $BUILD/prism (make build)" >&2; exit 2; }
[ "$EMBREE" = 0 ] || [ -x "$OUT/embree_rays" ] || { echo "kernel_instructions.sh: no $OUT/embree_rays (run bench/run.sh once)" >&2; exit 2; }
export EMBREE_QUALITY=medium # the harness's build quality for Embree's three APIs
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Instructions inside the functions matching the toggles, per ray of the slice.
count() { # rays toggle... -- command...
    rays=$1; shift
    toggles=""
    while [ "$1" != "--" ]; do toggles="$toggles --toggle-collect=$1"; shift; done
    shift
    # shellcheck disable=SC2086
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" $toggles "$@" >/dev/null 2>"$tmp/cg.err" ||
        { cat "$tmp/cg.err" >&2; exit 1; }
    awk -v n="$rays" '/^summary:/ {printf "%8.1f", $2 / n; exit}' "$tmp/cg.out"
}

printf '%-14s %-8s %8s' mesh kind p_single
[ "$PACKETS" = 1 ] && printf ' %8s' p_packet
[ "$EMBREE" = 1 ] && printf ' %8s %8s %8s' e_sgl e_strm e_coh
printf '\n'
for m in $LIST; do
    for k in $KINDS; do
        src=$OUT/rays/$m/$k.rays
        [ -f "$src" ] || { echo "kernel_instructions.sh: no $src (run bench/run.sh once)" >&2; exit 2; }
        total=$(($(wc -c <"$src") / 32))
        n=$N
        [ "$n" -gt "$total" ] && n=$total
        dd if="$src" of="$tmp/slice.rays" bs=32 skip=$(((total - n) / 2)) count="$n" status=none
        mesh=$SHARED/data/meshes/$m.ply
        occ=""
        eocc=""
        [ "$k" = shadow ] && occ=--occluded && eocc=-occ
        printf '%-14s %-8s ' "$m" "$k"
        count "$n" 'prism_accel_intersect*' 'prism_accel_occluded*' -- \
            "$BUILD/prism" trace-rays "$mesh" "$tmp/slice.rays" -o "$tmp/x" $occ
        if [ "$PACKETS" = 1 ]; then
            printf ' '
            count "$n" 'prism_accel_intersect*' 'prism_accel_occluded*' -- \
                "$BUILD/prism" trace-rays "$mesh" "$tmp/slice.rays" -o "$tmp/x" $occ --packets
        fi
        if [ "$EMBREE" = 1 ]; then
            for mode in "" -stream -coherent; do
                printf ' '
                count "$n" rtcIntersect1 rtcOccluded1 rtcIntersect1M rtcOccluded1M -- \
                    "$OUT/embree_rays" trace "$mesh" "$tmp/slice.rays" $eocc -r 1 $mode
            done
        fi
        printf '\n'
    done
done
