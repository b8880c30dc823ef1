#!/bin/sh
# bench/run.sh - the triangle kernel against Embree 3, measured the way the
# shared harness measures it (see bench/README.md): ../shared/bench/embree's
# ray sets (`embree_rays gen`, 1024 x 1024), its tracer, and its
# kernel_compare.sh (both sides pinned to one CPU, alternated per round,
# median of ROUNDS rounds of best-of-5 wall time). Prism traces camera and
# shadow rays as packets (trace-rays --packets) and diffuse rays as a closest-hit stream (--stream),
# as a renderer would (bench/trace_rays_auto.sh); PACKETS=0 times single
# rays throughout.
# Environment: BUILD (build dir with bin prism, default build/), MESHES (mesh
# dir), LIST (mesh names), ROUNDS (default 5), CPU (default 0), RES (default
# 1024), OUT (ray sets and the Embree tracer, default $BUILD/bench-embree),
# PACKETS (1).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
SHARED=${SHARED:-$ROOT/../shared}
MESHES=${MESHES:-$SHARED/data/meshes}
LIST=${LIST:-"bunny dragon crytek_sponza"}
ROUNDS=${ROUNDS:-5}
CPU=${CPU:-0}
RES=${RES:-1024}
OUT=${OUT:-$BUILD/bench-embree}
PACKETS=${PACKETS:-1}
HARNESS=$SHARED/bench/embree
[ -f "$HARNESS/kernel_compare.sh" ] || { echo "run.sh: $HARNESS not found (../shared)" >&2; exit 2; }
[ -f /usr/include/embree3/rtcore.h ] || { echo "run.sh: needs libembree-dev (Embree 3)" >&2; exit 2; }
mkdir -p "$OUT"

echo "== building prism (RelWithDebInfo, as make build) in $BUILD"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$BUILD" --target prism_cli -j2 >/dev/null
# The harness's tracer, built as its README says.
gcc -O2 -std=c11 -D_POSIX_C_SOURCE=200809L -o "$OUT/embree_rays" "$HARNESS/embree_rays.c" -lembree3 -lm

for name in $LIST; do
    [ -f "$OUT/rays/$name/shadow.rays" ] && continue
    mkdir -p "$OUT/rays/$name"
    echo "== ray sets for $name (embree_rays gen, $RES x $RES)"
    "$OUT/embree_rays" gen "$MESHES/$name.ply" "$OUT/rays/$name" "$RES" "$RES"
done

PRISM="$BUILD/prism"
[ "$PACKETS" = 1 ] && PRISM="$ROOT/bench/trace_rays_auto.sh"
PRISM_BIN="$BUILD/prism" MESHES="$LIST" "$HARNESS/kernel_compare.sh" "$PRISM" "$OUT/embree_rays" "$MESHES" "$OUT/rays" \
    "$ROUNDS" "$CPU"
echo
echo "Mrays/s: median over $ROUNDS rounds of each tracer's best of 5 passes (wall clock, one thread, CPU $CPU);"
echo "e_sgl/e_strm/e_coh: Embree's rtcIntersect1/rtcOccluded1, rtcIntersect1M, and 1M with the coherent flag;"
echo "p/sgl, p/best: min and median of the per-round ratios prism / Embree single and prism / Embree's best API."
[ "$PACKETS" = 1 ] && echo "prism: primary and shadow rays as packets of 16 on AVX-512, else 8 (trace-rays --packets), diffuse rays as a closest-hit stream (trace-rays --stream)."
exit 0
