#!/usr/bin/env bash
# bench/course_extensions.sh - render times of the ten course extension
# scenes (soft/, torus/, quad/) at 512 wide, and the cost of one area-light
# sample: soft1.ray at --light-samples 1, 4, 16, 64, the time per added
# sample per pixel from the least-squares slope. One thread pinned to CPU 0
# (taskset), best of ROUNDS (default 3) rounds, alternating scenes.
# Usage: bench/course_extensions.sh [PRISM_BINARY]   (default build/prism)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
prism="${1:-$root/build/prism}"
scenes="$root/../shared/scenes/sbt/scenes"
rounds="${ROUNDS:-3}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
[ -d "$scenes" ] || { echo "course scenes not found at $scenes" >&2; exit 2; }
pin=(); command -v taskset >/dev/null && pin=(taskset -c 0)

seconds() { # command... -> wall seconds
    local t0 t1
    t0=$(date +%s.%N)
    "$@" >/dev/null 2>&1
    t1=$(date +%s.%N)
    echo "$t1 - $t0" | bc -l
}
best() { sort -g | head -1; }

names=(soft/soft1 soft/soft2 torus/torus1 torus/torus2 torus/torus_reflect torus/torii
       quad/quad_sphere quad/quad_ellipsoid quad/quad_paraboloid quad/quad_cone)
declare -A times
for ((r = 0; r < rounds; r++)); do
    for n in "${names[@]}"; do
        t=$(seconds "${pin[@]}" "$prism" render "$scenes/$n.ray" --width 512 --threads 1 --quiet -o "$out/x.png")
        times[$n]+="$t"$'\n'
    done
done
printf '%-22s %10s\n' scene "best s"
for n in "${names[@]}"; do
    printf '%-22s %10.3f\n' "$n" "$(printf '%s' "${times[$n]}" | best)"
done

echo
echo "soft1.ray (one area light) at 512 x 512, --light-samples N:"
declare -A ls
for ((r = 0; r < rounds; r++)); do
    for n in 1 4 16 64; do
        t=$(seconds "${pin[@]}" "$prism" render "$scenes/soft/soft1.ray" --width 512 --threads 1 --light-samples "$n" \
            --quiet -o "$out/x.png")
        ls[$n]+="$t"$'\n'
    done
done
xs=() ys=()
for n in 1 4 16 64; do
    b=$(printf '%s' "${ls[$n]}" | best)
    printf '  N = %-3s %8.3f s\n' "$n" "$b"
    xs+=("$n") ys+=("$b")
done
# least-squares slope of time against N, per pixel
python3 - "${xs[@]}" "${ys[@]}" <<'PY'
import sys
v = list(map(float, sys.argv[1:])); n = len(v) // 2; x, y = v[:n], v[n:]
mx, my = sum(x) / n, sum(y) / n
slope = sum((a - mx) * (b - my) for a, b in zip(x, y)) / sum((a - mx) ** 2 for a in x)
print(f"  slope {slope * 1e3:.2f} ms per light sample per frame = {slope / (512 * 512) * 1e9:.0f} ns per light sample per pixel")
PY
echo "(one thread on CPU 0; the machine may be shared: compare min with min)"
