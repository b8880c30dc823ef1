#!/usr/bin/env bash
# fuzz/run.sh TARGET SECONDS [extra libFuzzer flags...] - runs one fuzz target
# (ray, ply, obj, texture or fuzz_<name>) for a bounded time. Builds it and the
# seed corpus when missing; the growing corpus lives in fuzz/corpus/<target>/
# (not committed) and findings in fuzz/artifacts/<target>/. Exits non-zero when
# libFuzzer reports a crash, hang (> 5 s), leak, out-of-memory or sanitizer error.
# The last line is "fuzz <target>: <seconds> s, <execs> executions, <result>".
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
[ $# -ge 2 ] || { echo "usage: fuzz/run.sh TARGET SECONDS [libFuzzer flags]" >&2; exit 2; }
t="${1#fuzz_}"; secs="$2"; shift 2
case "$t" in
    ray) max_len=16384 ;;
    ply) max_len=16384 ;;
    obj) max_len=8192 ;;
    texture) max_len=16384 ;;
    *) echo "fuzz/run.sh: unknown target '$t' (ray, ply, obj, texture)" >&2; exit 2 ;;
esac
bin="$here/build/fuzz_$t"
[ -x "$bin" ] || "$here/build.sh" "fuzz_$t"
[ -d "$here/corpus-seed/$t" ] || "$here/make_seeds.sh"
corpus="$here/corpus/$t"
art="$here/artifacts/$t"
mkdir -p "$corpus" "$art"
log="$art/run-$(date -u +%Y%m%dT%H%M%SZ).log"
# detect_leaks: a leak on an error path is a finding too. stdin is /dev/null so
# that an input naming /dev/stdin cannot block.
set +e
ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1:${ASAN_OPTIONS:-}" \
UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}" \
"$bin" "$corpus" "$here/corpus-seed/$t" -max_len="$max_len" -timeout=5 -rss_limit_mb=2048 \
    -max_total_time="$secs" -print_final_stats=1 -artifact_prefix="$art/" "$@" </dev/null >"$log" 2>&1
rc=$?
set -e
execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
took=$(grep -o 'stat::[a-z_]*time[a-z_]*: *[0-9]*' "$log" | head -1 | grep -o '[0-9]*$' || true)
if [ $rc -eq 0 ]; then result="no crashes, hangs or sanitizer reports"; else
    result="FAILED (exit $rc): $(grep -m1 -E 'ERROR: |fuzz invariant|runtime error|SUMMARY' "$log" || echo see log); log $log"
    grep -E 'Test unit written|artifact' "$log" | tail -3 >&2 || true
fi
echo "fuzz $t: ${secs} s, ${execs:-?} executions, $result"
exit $rc
