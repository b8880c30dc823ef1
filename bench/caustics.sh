#!/bin/sh
# bench/caustics.sh - caustic rendering (issue 19): photons traced and
# photon-pixel pairs gathered per second on 1 and 2 threads; the photon
# search structures (kd-tree, hash grid) on scenes/caustic.ray and
# scenes/newton.ray, build and gather time per pass; and the time to reach
# a given RMSE on scenes/caustic.ray (see bench/README.md).
# Environment: BUILD (build dir), W, H (image), PHOTONS (per pass), PASSES,
# ROUNDS (alternations of the 1- and 2-thread runs), TARGET (RMSE),
# REF_PASSES (passes of the reference; 16x the longest run by default),
# STORES=0 skips the search-structure comparison.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build-bench}
W=${W:-640}
H=${H:-360}
PHOTONS=${PHOTONS:-200000}
PASSES=${PASSES:-8}
ROUNDS=${ROUNDS:-2}
TARGET=${TARGET:-0.02}
REF_PASSES=${REF_PASSES:-256}
SCENE=${SCENE:-$ROOT/scenes/caustic.ray}
echo "== building (RelWithDebInfo, -O2, no -march) in $BUILD"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$BUILD" --target prism_render >/dev/null
LIBS="$BUILD/libprism_render.a $BUILD/libprism_scene.a $BUILD/libprism_accel.a $BUILD/libprism_io.a"
LIBS="$LIBS $BUILD/libprism_optics.a $BUILD/libprism_geometry.a $BUILD/libprism_math.a $BUILD/libprism_base.a"
${CC:-cc} -O2 -fno-lto -std=c11 -D_DEFAULT_SOURCE -D_POSIX_C_SOURCE=200809L -I"$ROOT/include" -I"$ROOT/src" \
    "$ROOT/bench/caustics.c" $LIBS $(pkg-config --libs libpng) -lm -lpthread -o "$BUILD/caustics"
B="$BUILD/caustics"
echo "== $SCENE at ${W}x$H, $PHOTONS photons x $PASSES passes; 1 thread pinned to CPU 0, 2 threads on CPUs 0-1"
r=1
while [ $r -le "$ROUNDS" ]; do
    taskset -c 0 "$B" rate "$SCENE" "$W" "$H" "$PHOTONS" "$PASSES" 1
    taskset -c 0,1 "$B" rate "$SCENE" "$W" "$H" "$PHOTONS" "$PASSES" 2
    r=$((r + 1))
done
if [ "${STORES:-1}" != 0 ]; then
    echo "== search structures, 2 threads, $PHOTONS photons x $PASSES passes at ${W}x$H (kdtree, grid alternated)"
    for sc in caustic newton; do
        r=1
        while [ $r -le "$ROUNDS" ]; do
            for st in kdtree grid; do
                printf '%s: ' "$sc"
                "$B" rate "$ROOT/scenes/$sc.ray" "$W" "$H" "$PHOTONS" "$PASSES" 2 $st
            done
            r=$((r + 1))
        done
    done
fi
REF="$BUILD/caustic_ref_${W}x${H}_${PHOTONS}_$REF_PASSES.pfm"
if [ ! -f "$REF" ]; then
    echo "== reference: $REF_PASSES passes (independent of the timed ones), 2 threads"
    "$B" ref "$SCENE" "$W" "$H" "$PHOTONS" "$REF_PASSES" 2 "$REF"
fi
echo "== time to RMSE < $TARGET against the reference, 2 threads"
"$B" rmse "$SCENE" "$W" "$H" "$PHOTONS" $((REF_PASSES / 16)) 2 "$REF" "$TARGET"
