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
ldd "$tmp/render" | grep -q "$libdir/libprism.so" || fail "render is not linked to the installed libprism.so"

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

# Exported symbols = the PRISM_API declarations of prism.h.
nm -D --defined-only "$libdir/libprism.so" | awk '$2 ~ /^[TDBR]$/ {print $3}' | sort >"$tmp/exported"
sed -n 's/^PRISM_API[^(]*[ *]\([a-z_0-9]*\)(.*/\1/p' "$incdir/prism.h" | sort >"$tmp/declared"
diff "$tmp/declared" "$tmp/exported" >"$tmp/diff" || { cat "$tmp/diff" >&2; fail "libprism.so exports differ from prism.h (< declared only, > exported only)"; }
echo "install_test: ok ($(wc -l <"$tmp/exported") exported functions, $flags)"
