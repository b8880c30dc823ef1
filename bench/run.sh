#!/bin/sh
# bench/run.sh - ray-kernel benchmark: prism trace-rays against Embree 3 on
# identical primary, diffuse and shadow rays (see bench/README.md).
# Environment: BUILD (build dir), MESHES (dir), LIST (mesh names), RES (primary
# rays per side), REPEAT (best of N), ROUNDS (alternations of prism and
# Embree, best of all), SPATIAL=1 (also time --spatial-splits).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build-bench}
MESHES=${MESHES:-$ROOT/../shared/data/meshes}
LIST=${LIST:-"bunny dragon crytek_sponza"}
RES=${RES:-512}
REPEAT=${REPEAT:-5}
ROUNDS=${ROUNDS:-3}
SPATIAL=${SPATIAL:-0}
OUT=$BUILD/bench-out
CC=${CC:-cc}
mkdir -p "$OUT"

echo "== building (RelWithDebInfo, -O2, no -march) in $BUILD"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$BUILD" --target prism_base prism_accel prism_scene >/dev/null
LIBS="$BUILD/libprism_scene.a $BUILD/libprism_accel.a $BUILD/libprism_base.a -lm -lpthread"
CFLAGS="-O2 -std=c11 -D_DEFAULT_SOURCE -D_POSIX_C_SOURCE=200809L -I$ROOT/include -I$ROOT/src"

PRISM="$BUILD/prism"
cli_ok=0
if cmake --build "$BUILD" --target prism_cli >/dev/null 2>&1; then
    # A wired-in trace-rays answers a bare call with a usage error (exit 2).
    rc=0; "$PRISM" trace-rays >/dev/null 2>&1 || rc=$?
    [ "$rc" -eq 2 ] && cli_ok=1
fi
if [ "$cli_ok" = 0 ]; then
    # The CLI may be mid-change: drive the same command code from a stand-in main.
    PRISM="$OUT/prism-bench"
    $CC $CFLAGS -I"$ROOT/src/cli" "$ROOT/bench/trace_main.c" "$ROOT/src/cli/cmd_trace_rays.c" \
        "$ROOT/src/cli/cmd_info.c" -o "$PRISM" $LIBS
fi
$CC $CFLAGS "$ROOT/bench/gen_rays.c" -o "$OUT/gen_rays" $LIBS
EMBREE=""
if [ -f /usr/include/embree3/rtcore.h ] && \
   $CC $CFLAGS "$ROOT/bench/embree_trace.c" -o "$OUT/embree_trace" $LIBS -lembree3 2>/dev/null; then
    EMBREE="$OUT/embree_trace"
else
    echo "(Embree 3 not found: prism numbers only)"
fi

val() { echo "$1" | sed -n "s/.*$2=\([^ ]*\).*/\1/p"; }
best() { awk -v k="$1" -v a="$2" -v b="$3" 'BEGIN { if (a == "") print b; else if (k == "max") print (b + 0 > a + 0 ? b : a); else print (b + 0 < a + 0 ? b : a) }'; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (b > 0) printf "%.2f", a / b; else print "-" }'; }

printf "\n%-14s %-14s %8s %10s %10s %6s %7s %9s %9s %6s %s\n" mesh rays n prism_Mr/s embree_Mr/s ratio \
    cpu_rat prism_bld embree_bld ratio mismatches
for name in $LIST; do
    mesh="$MESHES/$name.ply"
    [ -f "$mesh" ] || { echo "missing $mesh"; continue; }
    inside=""
    case "$name" in *sponza*) inside="--inside" ;; esac
    "$OUT/gen_rays" "$mesh" "$OUT/$name" "$RES" $inside >/dev/null
    for kind in primary diffuse shadow; do
        rays="$OUT/$name.$kind.rays"
        if [ "$kind" = shadow ]; then flag=--occluded; ext=occ; else flag=""; ext=hits; fi
        modes="plain"
        [ "$SPATIAL" = 1 ] && modes="plain sbvh"
        for mode in $modes; do
            extra=""
            [ "$mode" = sbvh ] && extra="--spatial-splits"
            # ROUNDS alternations of prism and Embree, each best of REPEAT: a
            # slow spell on the shared machine then hits both sides alike.
            pm=0; pb=""; pc=""; em="-"; eb=""; ec=""; mm="-"
            for round in $(seq "$ROUNDS"); do
                p=$("$PRISM" trace-rays "$mesh" "$rays" -o "$OUT/$name.$kind.$mode.prism.$ext" $flag $extra --repeat "$REPEAT")
                pm=$(best max "$pm" "$(val "$p" mrays_per_s)"); pb=$(best min "$pb" "$(val "$p" build_ms)")
                pc=$(best min "$pc" "$(val "$p" trace_cpu_ms)"); n=$(val "$p" rays)
                if [ -n "$EMBREE" ]; then
                    e=$("$EMBREE" "$mesh" "$rays" -o "$OUT/$name.$kind.embree.$ext" $flag --repeat "$REPEAT")
                    [ "$em" = "-" ] && em=0
                    em=$(best max "$em" "$(val "$e" mrays_per_s)"); eb=$(best min "$eb" "$(val "$e" build_ms)")
                    ec=$(best min "$ec" "$(val "$e" trace_cpu_ms)")
                fi
            done
            if [ -n "$EMBREE" ]; then
                mm=$("$OUT/gen_rays" compare "$OUT/$name.$kind.$mode.prism.$ext" "$OUT/$name.$kind.embree.$ext" |
                     sed 's/mismatches=//')
            else
                eb="-"; ec="-"
            fi
            label=$kind; [ "$mode" = sbvh ] && label="$kind+sbvh"
            printf "%-14s %-14s %8s %10s %10s %6s %7s %9s %9s %6s %s\n" "$name" "$label" "$n" "$pm" "$em" \
                "$(ratio "$pm" "$em")" "$(ratio "$ec" "$pc")" "$pb" "$eb" "$(ratio "$eb" "$pb")" "$mm"
        done
    done
done
echo
echo "Mr/s: million rays per second (wall clock), one thread, best of $REPEAT x $ROUNDS rounds (prism and Embree"
echo "alternating); cpu_rat: the same ratio from"
echo "thread CPU time (robust when the machine is shared). *_bld: BVH build in ms (all cores for both)."
echo "Build ratio is embree_ms / prism_ms (> 1 means prism builds faster); trace ratio is prism / embree."
