#!/bin/sh
# bench/trace_rays_auto.sh - `prism trace-rays` as a renderer would trace the
# shared harness's ray sets: camera rays (primary.rays) and shadow rays
# towards one light (shadow.rays) as packets of 16 (AVX-512) or 8 consecutive rays
# (--packets), incoherent diffuse rays (diffuse.rays) as a closest-hit stream
# (--stream: the rays' setup 16 at a time, the 16 down the tree's first
# levels together, then each ray alone with the stack entries they left it). Called by
# kernel_compare.sh in place of the prism binary (bench/run.sh); PRISM_BIN
# names the binary.
set -eu
mode=""
for a in "$@"; do
    case "$a" in
    */primary.rays | */shadow.rays) mode=--packets ;;
    */diffuse.rays) mode=--stream ;;
    esac
done
exec "${PRISM_BIN:-prism}" "$@" $mode
