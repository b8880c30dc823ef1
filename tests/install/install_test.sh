#!/bin/sh
# install_test.sh BUILD_DIR SOURCE_DIR CC [EXTRA_CFLAGS] - `cmake --install`
# into a temporary prefix, then builds examples/render.c against the installed
# copy with `pkg-config --cflags --libs prism` alone, runs it, and checks its
# PNG (signature, size, and the same bytes as the installed `prism render`).
# Also: libprism.so exports exactly the functions prism.h declares PRISM_API.
set -eu
build=$1 src=$2 cc=$3 extra=${4:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "install_test: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
export PKG_CONFIG_PATH="$(dirname "$(find "$tmp/prefix" -name prism.pc)")"
[ -f "$PKG_CONFIG_PATH/prism.pc" ] || fail "no prism.pc installed"
flags=$(pkg-config --cflags --libs prism) || fail "pkg-config does not know prism"
libdir=$(pkg-config --variable=libdir prism)
incdir=$(pkg-config --variable=includedir prism)
[ -f "$incdir/prism.h" ] || fail "prism.h not in $incdir"
[ -e "$libdir/libprism.so" ] || fail "libprism.so not in $libdir"
[ "$(ls "$incdir")" = prism.h ] || fail "headers other than prism.h installed: $(ls "$incdir")"
[ -f "$tmp/prefix/share/man/man1/prism.1" ] || fail "prism.1 not installed in share/man/man1"

# The MPI front end is a module beside the library, opened only under a
# launcher: prism itself must not need libmpi (its start-up cost, ~2.5 ms).
if [ -e "$build/prism-mpi.so" ]; then
    [ -f "$libdir/prism/prism-mpi.so" ] || fail "prism-mpi.so not installed in $libdir/prism"
fi
if command -v readelf >/dev/null; then
    readelf -d "$tmp/prefix/bin/prism" | grep -q 'NEEDED.*libmpi' && fail "bin/prism links libmpi (the MPI front end belongs in prism-mpi.so)"
fi

# The example sees the installed header and library only (no source tree).
# shellcheck disable=SC2086
"$cc" -std=c11 -Wall -Wextra -Werror -pedantic $extra "$src/examples/render.c" $flags -lm \
    -Wl,-rpath,"$libdir" -o "$tmp/render" || fail "examples/render.c does not build against the installed copy"
ldd "$tmp/render" | grep -Eq "$libdir/(glibc-hwcaps/x86-64-v[234]/)?libprism.so" ||
    fail "render is not linked to the installed libprism.so"

scene="$src/scenes/whitted.ray"
"$tmp/render" "$tmp/out.png" "$scene" 64 || fail "render failed"
sig=$(od -An -tx1 -N8 "$tmp/out.png" | tr -d ' \n')
[ "$sig" = 89504e470d0a1a0a ] || fail "out.png is not a PNG (signature $sig)"
w=$(od -An -tu1 -j16 -N4 "$tmp/out.png" | awk '{print $1*16777216+$2*65536+$3*256+$4}')
[ "$w" = 64 ] || fail "out.png is $w pixels wide, not 64"
"$tmp/prefix/bin/prism" render "$scene" --width 64 --quiet -o "$tmp/ref.png" || fail "installed prism failed"
cmp -s "$tmp/out.png" "$tmp/ref.png" || fail "render and prism render give different PNGs"
# Not one flat colour: the scene was really rendered (ImageMagick, when present).
if command -v identify >/dev/null; then
    sd=$(identify -format '%[fx:standard_deviation]' "$tmp/out.png")
    awk -v s="$sd" 'BEGIN { exit !(s > 0.02) }' || fail "out.png is flat (standard deviation $sd)"
fi

# The ISA levels of the library (glibc-hwcaps/x86-64-vN/, picked by the
# loader) give the same bytes as the baseline copy, which a directory holding
# only it forces through LD_LIBRARY_PATH. A level the CPU lacks is skipped.
mkdir "$tmp/baseline"
ln -s "$libdir/libprism.so.0" "$tmp/baseline/libprism.so.0"
# Float output (PFM), so that a difference in the last bit shows.
"$tmp/prefix/bin/prism" render "$scene" --width 64 --quiet -o "$tmp/level.pfm" || fail "installed prism failed"
LD_LIBRARY_PATH="$tmp/baseline" "$tmp/prefix/bin/prism" render "$scene" --width 64 --quiet -o "$tmp/base.pfm" ||
    fail "installed prism failed with the baseline library"
LD_LIBRARY_PATH="$tmp/baseline" ldd "$tmp/prefix/bin/prism" | grep -q "$tmp/baseline/libprism.so" ||
    fail "LD_LIBRARY_PATH did not select the baseline library"
level=$(ldd "$tmp/prefix/bin/prism" | awk '/libprism/ {print $3}')
cmp -s "$tmp/base.pfm" "$tmp/level.pfm" || fail "the baseline library and $level give different images"
# The single-ray path to the last bit: trace-pixel's JSON prints every ray in full.
for px in "20 20" "32 30" "40 25"; do
    # shellcheck disable=SC2086
    "$tmp/prefix/bin/prism" trace-pixel "$scene" $px --width 64 --json >"$tmp/level.json" || fail "trace-pixel failed"
    # shellcheck disable=SC2086
    LD_LIBRARY_PATH="$tmp/baseline" "$tmp/prefix/bin/prism" trace-pixel "$scene" $px --width 64 --json >"$tmp/base.json" ||
        fail "trace-pixel failed with the baseline library"
    cmp -s "$tmp/base.json" "$tmp/level.json" || fail "the baseline library and $level trace pixel ($px) differently"
done

# Exported symbols = the PRISM_API declarations of prism.h, in every level.
sed -n 's/^PRISM_API[^(]*[ *]\([a-z_0-9]*\)(.*/\1/p' "$incdir/prism.h" | sort >"$tmp/declared"
for lib in "$libdir/libprism.so" "$libdir"/glibc-hwcaps/*/libprism.so.0; do
    [ -e "$lib" ] || continue
    nm -D --defined-only "$lib" | awk '$2 ~ /^[TDBR]$/ {print $3}' | sort >"$tmp/exported"
    diff "$tmp/declared" "$tmp/exported" >"$tmp/diff" || { cat "$tmp/diff" >&2; fail "$lib exports differ from prism.h (< declared only, > exported only)"; }
done
echo "install_test: ok ($(wc -l <"$tmp/exported") exported functions, $flags)"
