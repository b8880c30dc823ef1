#!/bin/sh
# bench/povray.sh - Whitted's scene against POV-Ray 3.7 on equal work
# (../shared/bench/povray/, its README), and Prism's instructions per eye
# sample under callgrind. See docs/performance.md for results.
#
# Equal work (the README): POV's `max_trace_level 5` counts the eye ray, so
# it is Prism's `--depth 4`; POV's `+A0.0 +AM1 +R3` is 9 supersamples a pixel
# plus one initial ray (10.06 eye rays a pixel by its statistics) against
# Prism's 9. The README's Prism command line says `--depth 5`, one bounce
# more than POV-Ray traces: DEPTH=5 measures that (Prism does more work).
#
# Each round runs POV-Ray then Prism on 1 thread, both pinned to CPU 0, then
# on 2 threads, both on CPUs 0,1; the ratio POV time / Prism time is taken
# per round and per thread count, and its min and median printed.
#
# Environment: BUILD (build dir holding prism; default build/), ROUNDS (3),
# DEPTH (4), W, H (1280x960), SPP (9), THREADS ("1 2"), POV (1: time POV-Ray;
# 0: Prism only), REF (a PNG of the same render to report the PSNR against),
# CALLGRIND (1: also count instructions per eye sample; 0: skip), OUT (where
# images go; a temporary directory by default).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
PRISM=${PRISM:-$BUILD/prism}
SCENES=${SCENES:-$ROOT/../shared/bench/povray}
ROUNDS=${ROUNDS:-3}
DEPTH=${DEPTH:-4}
W=${W:-1280}
H=${H:-960}
SPP=${SPP:-9}
THREADS=${THREADS:-1 2}
POV=${POV:-1}
CALLGRIND=${CALLGRIND:-1}
REF=${REF:-}
OUT=${OUT:-$(mktemp -d)}
POV_LEVEL=$((DEPTH + 1))

[ -x "$PRISM" ] || { echo "povray.sh: no prism at $PRISM (set BUILD or PRISM)" >&2; exit 2; }
[ -f "$SCENES/whitted.pov" ] || { echo "povray.sh: $SCENES/whitted.pov not found" >&2; exit 2; }
if [ "$POV" = 1 ] && ! command -v povray >/dev/null; then
    echo "povray.sh: povray not installed (apt-get install povray), or POV=0" >&2
    exit 2
fi
mkdir -p "$OUT"
# POV's trace level follows DEPTH; its scene file fixes 5, so a copy says otherwise.
sed "s/max_trace_level 5/max_trace_level $POV_LEVEL/" "$SCENES/whitted.pov" >"$OUT/whitted.pov"

# "wall user+sys" seconds of one command (its output discarded). CPU time
# is printed beside wall time: on a loaded machine it is the steadier one.
timed() {
    /usr/bin/time -f '%e %U %S' -o "$OUT/time.txt" "$@" >/dev/null 2>&1 ||
        { echo "povray.sh: failed: $*" >&2; exit 1; }
    awk '{printf "%s %.2f", $1, $2 + $3}' "$OUT/time.txt"
}
cpus_for() { [ "$1" = 1 ] && echo 0 || echo 0,1; }
pov_run() {
    (cd "$OUT" && timed taskset -c "$(cpus_for "$1")" povray +Iwhitted.pov +Opov_$1.png +W"$W" +H"$H" -D -GA \
        +A0.0 +AM1 +R3 +WT"$1")
}
prism_run() {
    timed taskset -c "$(cpus_for "$1")" "$PRISM" render "$SCENES/whitted.ray" -o "$OUT/prism_$1.png" --width "$W" \
        --height "$H" --spp "$SPP" --depth "$DEPTH" --threads "$1" --quiet
}
# min and median of the numbers on stdin
stats() { sort -g | awk '{v[NR] = $1} END {m = NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
    printf "min %.3f median %.3f", v[1], m}'; }

echo "== Whitted scene ${W}x$H, $SPP spp: POV-Ray max_trace_level $POV_LEVEL vs prism --depth $DEPTH, $ROUNDS rounds"
echo "   prism: $PRISM ($(cd "$ROOT" && git rev-parse --short HEAD 2>/dev/null || echo '?'))"
for r in $(seq 1 "$ROUNDS"); do
    for n in $THREADS; do
        tp="0 0"
        [ "$POV" = 1 ] && tp=$(pov_run "$n")
        tq=$(prism_run "$n")
        echo "$n $tp $tq" >>"$OUT/times"
        echo "$n $tp $tq" | awk -v r="$r" -v pov="$POV" '{
            if (pov == 1)
                printf "round %d, %d thread(s): povray %.2f s (cpu %.2f), prism %.3f s (cpu %.2f), ratio %.2f (cpu %.2f)\n",
                    r, $1, $2, $3, $4, $5, $2 / $4, $3 / $5
            else
                printf "round %d, %d thread(s): prism %.3f s (cpu %.2f)\n", r, $1, $4, $5 }'
    done
done
echo "== summary (min and median over $ROUNDS rounds)"
for n in $THREADS; do
    printf '%d thread(s): prism wall s: %s\n' "$n" "$(awk -v n="$n" '$1 == n {print $4}' "$OUT/times" | stats)"
    if [ "$POV" = 1 ]; then
        printf '%d thread(s): povray wall s: %s\n' "$n" "$(awk -v n="$n" '$1 == n {print $2}' "$OUT/times" | stats)"
        printf '%d thread(s): ratio povray/prism, wall: %s\n' "$n" \
            "$(awk -v n="$n" '$1 == n {print $2 / $4}' "$OUT/times" | stats)"
        printf '%d thread(s): ratio povray/prism, cpu:  %s\n' "$n" \
            "$(awk -v n="$n" '$1 == n {print $3 / $5}' "$OUT/times" | stats)"
    fi
done
set -- $THREADS
if [ $# -ge 2 ] && ! cmp -s "$OUT/prism_$1.png" "$OUT/prism_$2.png"; then
    echo "prism: the $1- and $2-thread images differ" >&2
    exit 1
fi
[ $# -ge 2 ] && echo "prism: the $1- and $2-thread images are the same bytes"
if [ -n "$REF" ]; then
    psnr=$(compare -metric PSNR "$REF" "$OUT/prism_$1.png" null: 2>&1 || true)
    echo "PSNR against $REF: $psnr dB"
fi
if [ "$POV" = 1 ]; then
    psnr=$(compare -metric PSNR "$OUT/pov_$1.png" "$OUT/prism_$1.png" null: 2>&1 || true)
    echo "PSNR prism vs POV-Ray: $psnr dB (the README: about 37 dB; antialiasing and the glass interior)"
fi

if [ "$CALLGRIND" = 1 ] && command -v valgrind >/dev/null; then
    # The issue's measurement: 160x120, 9 spp, depth 5, one thread; the whole
    # program and the render alone (prism_render), per eye sample.
    # --trace-children: PRISM may be a wrapper script; the largest count is prism's.
    # The render alone: written as .pfm, so that prism_render makes the image
    # (a .png is encoded as the render goes, inside prism_render_write).
    cgrun() {
        ext=$1
        shift
        rm -f "$OUT"/cg.out.*
        valgrind --tool=callgrind --trace-children=yes "$@" --callgrind-out-file="$OUT/cg.out.%p" "$PRISM" render \
            "$SCENES/whitted.ray" -o "$OUT/cg.$ext" --width 160 --height 120 --spp 9 --depth 5 --threads 1 --quiet \
            >/dev/null 2>&1
        cat "$OUT"/cg.out.* | awk '/^(summary|totals):/ && $2 > m {m = $2} END {print m + 0}'
    }
    total=$(cgrun png)
    render=$(cgrun pfm --toggle-collect=prism_render)
    samples=$((160 * 120 * 9))
    echo "== callgrind, 160x120, 9 spp, depth 5, 1 thread ($samples eye samples)"
    printf 'whole program: %d instructions, %.0f per eye sample\n' "$total" "$(echo "$total / $samples" | bc -l)"
    printf 'prism_render:  %d instructions, %.0f per eye sample\n' "$render" "$(echo "$render / $samples" | bc -l)"
fi
echo "images in $OUT"
