#!/usr/bin/env bash
# fuzz/make_seeds.sh - builds the seed corpora fuzz/corpus-seed/<target>/ at run
# time: the checked-in hand-made seeds of fuzz/seeds/<target>/, plus the small
# files of ../shared (scenes/sbt: .ray scenes and PNG/BMP images under the size
# cap; data/meshes: subsets of teapot.ply written by seedgen.c as PLY and OBJ).
# Nothing generated here is committed. Usage: fuzz/make_seeds.sh [SHARED_DIR]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
shared="${1:-${PRISM_SHARED_DIR:-$here/../../shared}}"
out="$here/corpus-seed"
max_bytes=${FUZZ_SEED_MAX_BYTES:-16384} # "small files only": seeds above this are skipped
rm -rf "$out"
mkdir -p "$out"/{ray,ply,obj,texture}
for t in ray ply obj texture; do
    cp "$here/seeds/$t"/* "$out/$t/"
done
if [ -d "$shared/scenes/sbt" ]; then
    # Flattened names (simple/box.ray -> simple_box.ray) keep same-named scenes apart.
    (cd "$shared/scenes/sbt" && find . -name '*.ray' -size -"$max_bytes"c -print0) |
        while IFS= read -r -d '' f; do n="${f#./}"; cp "$shared/scenes/sbt/$f" "$out/ray/${n//\//_}"; done
    # Images: with ImageMagick, every texture and cube-map face of the scenes
    # shrunk to 16x16 in its own format (decoding their full 256-512 pixel
    # sides per input would make the fuzzer 100x slower).
    if command -v convert >/dev/null; then
        (cd "$shared/scenes/sbt" && find scenes cubemaps \( -name '*.png' -o -name '*.bmp' \) -print0) |
            while IFS= read -r -d '' f; do
                n="${f//\//_}"
                case "$f" in *.bmp) fmt=BMP3: ;; *) fmt=PNG: ;; esac
                convert "$shared/scenes/sbt/$f" -resize '16x16!' "$fmt$out/texture/small_$n" 2>/dev/null || true
            done
    fi
else
    echo "fuzz/make_seeds.sh: $shared/scenes/sbt not found; hand-made seeds only" >&2
fi
teapot="$shared/data/meshes/teapot.ply"
if [ -f "$teapot" ]; then
    cc -std=c11 -O1 -o "$out/seedgen" "$here/seedgen.c"
    "$out/seedgen" "$teapot" "$out/ply" "$out/obj" 24
    mkdir -p "$out/tmp"
    "$out/seedgen" "$teapot" "$out/tmp" "$out/tmp" 200
    for f in "$out/tmp"/*; do mv "$f" "$out/$(case "$f" in *.ply) echo ply;; *) echo obj;; esac)/big_$(basename "$f")"; done
    rmdir "$out/tmp"
    rm -f "$out/seedgen"
    # The real file's first bytes: a header with large counts and a truncated body.
    head -c 4096 "$teapot" > "$out/ply/teapot_head.ply"
else
    echo "fuzz/make_seeds.sh: $teapot not found; hand-made mesh seeds only" >&2
fi
for t in ray ply obj texture; do
    echo "seeds/$t: $(ls "$out/$t" | wc -l) files, $(du -sk "$out/$t" | cut -f1) KiB"
done
