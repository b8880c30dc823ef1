#!/bin/sh
# bench/rainbow.sh - the README's rainbow (scenes/rainbow.ray, 1280x720, 4 spp)
# rendered at 1 and 2 threads, alternated over ROUNDS rounds (1 thread pinned
# to CPU 0, 2 threads to CPUs 0,1), and the phase function's tabulation time
# (bench/droplet_phase_time.c, pinned to CPU 0). Prints every time and the min
# and median of each. Environment: BUILD (build dir), ROUNDS (default 3),
# WIDTH/HEIGHT/SPP (default 1280/720/4).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build-bench}
ROUNDS=${ROUNDS:-3}
WIDTH=${WIDTH:-1280}
HEIGHT=${HEIGHT:-720}
SPP=${SPP:-4}
OUT=$BUILD/bench-out
mkdir -p "$OUT"

echo "== building (RelWithDebInfo) in $BUILD"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$BUILD" --target prism_cli prism_optics >/dev/null
${CC:-cc} -O2 -fno-lto -std=c11 -D_DEFAULT_SOURCE -D_POSIX_C_SOURCE=200809L -I"$ROOT/src" "$ROOT/bench/droplet_phase_time.c" \
    "$BUILD/libprism_optics.a" "$BUILD/libprism_math.a" "$BUILD/libprism_base.a" -lm -o "$OUT/droplet_phase_time"

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.3f", b - a }'; }
stats() { # label, then times: min and median
    label=$1; shift
    printf '%s\n' "$@" | sort -g | awk -v l="$label" '{t[NR]=$1} END {m=(NR%2)?t[(NR+1)/2]:(t[NR/2]+t[NR/2+1])/2; printf "%-28s min %.3f s  median %.3f s  (%d runs)\n", l, t[1], m, NR}'
}

echo "== tabulation (water, orders 0-6, 80 wavelengths, sun 0.27 deg), CPU 0"
TAB=$(taskset -c 0 "$OUT/droplet_phase_time" $((ROUNDS * 2)))
echo "$TAB" | tr '\n' ' '; echo

echo "== scenes/rainbow.ray ${WIDTH}x${HEIGHT}, $SPP spp, alternating 1 and 2 threads"
T1=""; T2=""
for r in $(seq "$ROUNDS"); do
    a=$(now); taskset -c 0 "$BUILD/prism" render "$ROOT/scenes/rainbow.ray" --width "$WIDTH" --height "$HEIGHT" \
        --spp "$SPP" --threads 1 --quiet -o "$OUT/rainbow1.png"; b=$(now)
    t1=$(elapsed "$a" "$b"); T1="$T1 $t1"
    a=$(now); taskset -c 0,1 "$BUILD/prism" render "$ROOT/scenes/rainbow.ray" --width "$WIDTH" --height "$HEIGHT" \
        --spp "$SPP" --threads 2 --quiet -o "$OUT/rainbow2.png"; b=$(now)
    t2=$(elapsed "$a" "$b"); T2="$T2 $t2"
    echo "round $r: 1 thread $t1 s, 2 threads $t2 s"
done
cmp "$OUT/rainbow1.png" "$OUT/rainbow2.png" && echo "1 and 2 threads: the same bytes"
echo "== summary (wall clock; the machine may be shared: see uptime)"
uptime
stats "tabulation" $TAB
stats "render, 1 thread" $T1
stats "render, 2 threads" $T2
