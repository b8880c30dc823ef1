#!/usr/bin/env bash
# fuzz/build.sh - builds the libFuzzer targets (fuzz_ray, fuzz_ply, fuzz_obj,
# fuzz_texture) with clang directly against every library source in src/
# (everything but src/cli), under -fsanitize=fuzzer,address,undefined.
# Output: fuzz/build/<target>. Usage: fuzz/build.sh [TARGET...] (default: all).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
out="${FUZZ_BUILD_DIR:-$here/build}"
CC="${CC:-clang}"
case "$CC" in *clang*) ;; *) echo "fuzz/build.sh: libFuzzer needs clang, CC is '$CC'" >&2; exit 2 ;; esac
stb_dir=""
for d in /usr/include/stb /usr/local/include/stb /usr/include; do
    [ -f "$d/stb_image.h" ] && { stb_dir="$d"; break; }
done
[ -n "$stb_dir" ] || { echo "fuzz/build.sh: stb_image.h not found (apt-get install libstb-dev)" >&2; exit 2; }
# src/io writes OpenEXR and JPEG (their headers and libraries) and deflates PNG data with zlib.
exr_cflags=$(pkg-config --cflags OpenEXR 2>/dev/null) ||
    { echo "fuzz/build.sh: OpenEXR not found (apt-get install libopenexr-dev)" >&2; exit 2; }
[ -f /usr/include/jpeglib.h ] || [ -f /usr/local/include/jpeglib.h ] ||
    { echo "fuzz/build.sh: jpeglib.h not found (apt-get install libjpeg-dev)" >&2; exit 2; }

# Same language and warning flags as CMakeLists.txt, plus the sanitizers.
# -fno-sanitize-recover: a UB report is a crash the fuzzer keeps.
cflags=(-std=c11 -g -O1 -Wall -Wextra -Werror -ffp-contract=off -fno-omit-frame-pointer
        -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -DPRISM_FUZZING -DFUZZ_ASSETS_DIR="\"$here/assets/\""
        -I"$root/include" -I"$root/src" -I"$stb_dir" $exr_cflags
        -fsanitize=address,undefined -fno-sanitize-recover=all)
libs=(-lpng -lz -lOpenEXRCore -ljpeg -lm -lpthread)

mkdir -p "$out/obj"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_ray fuzz_ply fuzz_obj fuzz_texture)

# Library objects, rebuilt only when a source or any header is newer.
objs=()
newest_header=$(find "$root/src" "$root/include" -name '*.h' -printf '%T@\n' | sort -n | tail -1)
for src in $(find "$root/src" -name '*.c' -not -path "$root/src/cli/*" | sort); do
    rel="${src#$root/src/}"
    obj="$out/obj/${rel//\//_}.o"
    objs+=("$obj")
    if [ ! -f "$obj" ] || [ "$src" -nt "$obj" ] ||
       awk -v h="$newest_header" -v o="$(stat -c %Y "$obj")" 'BEGIN{exit !(h > o)}'; then
        # Coverage guidance for the parsers and loaders (scene/, io/, base/); the
        # geometry, accelerators and renderer they feed run sanitized but
        # uninstrumented, so that the fuzzer's time goes to the input formats.
        case "$rel" in scene/*|io/*|base/*) cov=(-fsanitize=fuzzer-no-link) ;; *) cov=() ;; esac
        "$CC" "${cflags[@]}" "${cov[@]}" -c "$src" -o "$obj"
    fi
done

for t in "${targets[@]}"; do
    [ -f "$here/$t.c" ] || { echo "fuzz/build.sh: no target $t" >&2; exit 2; }
    "$CC" "${cflags[@]}" -fsanitize=fuzzer "$here/$t.c" "${objs[@]}" "${libs[@]}" -o "$out/$t"
    echo "built $out/$t"
done
