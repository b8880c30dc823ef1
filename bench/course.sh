#!/usr/bin/env bash
# bench/course.sh - wall time of every standard course scene (the 67 with an
# image in ../shared/scenes/sbt/ref/) rendered with the course grader's
# settings, `prism render SCENE --compat --depth 5 --width 512 -o OUT --quiet`,
# start-up included: the time from spawning the process to its exit.
# ROUNDS rounds (default 5), each round every scene once at 2 threads and once
# at 1 thread pinned to CPU 0 (taskset -c 0), alternating, so a slow spell on
# the shared machine hits all scenes alike. Prints min and median per scene
# and, for the mesh scenes whose course-renderer times issue 17 gives, the
# ratio course time / Prism's median at 2 threads (target >= 100); cpu2 and
# cpu1 are the least user + system CPU seconds of a run (steadier than wall
# time when the machine is shared).
#
# Usage: bench/course.sh [PRISM_BINARY [BASELINE_BINARY]]   (default build/prism)
# With a baseline, each run of PRISM_BINARY is followed by the same run of the
# baseline (a before/after in one sitting) and the table adds the baseline's
# medians and the speed-up (baseline median / median).
# Environment: ROUNDS, FILTER (substring of the scene path), KEEP=DIR (keep
# each scene's PNG there), SAME_AS=DIR (compare each PNG's pixels with DIR's,
# decoded: the files' bytes may differ; say which differ), TIMINGS=1 (one extra
# run per scene with
# PRISM_TIMINGS=1: the phases the library reports).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
prism="$(realpath "${1:-$root/build/prism}")"
base="${2:+$(realpath "$2")}"
sbt="$root/../shared/scenes/sbt"
[ -d "$sbt/ref" ] || { echo "course scenes not found at $sbt" >&2; exit 2; }
[ -x "$prism" ] || { echo "no prism binary at $prism" >&2; exit 2; }
command -v taskset >/dev/null || { echo "taskset (util-linux) is needed" >&2; exit 2; }
[ -z "$base" ] || [ -x "$base" ] || { echo "no baseline binary at $base" >&2; exit 2; }
export PRISM="$prism" BASE="$base" SBT="$sbt" ROUNDS="${ROUNDS:-5}" FILTER="${FILTER:-}" KEEP="${KEEP:-}" \
       SAME_AS="${SAME_AS:-}" TIMINGS="${TIMINGS:-}"
exec python3 - <<'PY'
import os, statistics, subprocess, sys, tempfile, time, zlib

prism, base, sbt, rounds = os.environ["PRISM"], os.environ["BASE"], os.environ["SBT"], int(os.environ["ROUNDS"])
keep, same_as = os.environ["KEEP"], os.environ["SAME_AS"]
# The course renderer's times from issue 17 (trimesh2: FORMAT.md's 330 s, which
# the issue's ratio 993x also implies).
course = {"polymesh/dragon5": 16.5, "polymesh/dragon4": 16.7, "polymesh/trimesh3": 13.8,
          "polymesh/dragon1": 5.5, "polymesh/trimesh1": 2.6, "polymesh/trimesh2": 330.0}
scenes = sorted(os.path.relpath(os.path.join(d, f), os.path.join(sbt, "ref"))[:-4]
                for d, _, fs in os.walk(os.path.join(sbt, "ref")) for f in fs if f.endswith(".png"))
# Only scenes that exist (anything else written under ref/ is not a course scene).
scenes = [s for s in scenes if os.environ["FILTER"] in s and os.path.exists(os.path.join(sbt, "scenes", s + ".ray"))]
out = tempfile.mkdtemp(prefix="prism_course_")
if keep:
    os.makedirs(keep, exist_ok=True)
binaries = [prism] + ([base] if base else [])
wall = {(b, t): {s: [] for s in scenes} for b in binaries for t in (1, 2)}
cpu = {(b, t): {s: [] for s in scenes} for b in binaries for t in (1, 2)}  # user + system seconds

def png_rows(data):
    """A PNG's size, colour format and filtered rows (zlib's inflate of the
    IDAT stream), or None if it is not a PNG this can read."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    pos, idat, hdr = 8, [], None
    while pos + 8 <= len(data):
        n = int.from_bytes(data[pos:pos + 4], "big")
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            hdr = body[:13]
        elif kind == b"IDAT":
            idat.append(body)
        pos += 12 + n
    if hdr is None or hdr[12] != 0:  # no interlacing expected
        return None
    return hdr, zlib.decompress(b"".join(idat))

def unfilter(hdr, raw):
    w, h = int.from_bytes(hdr[0:4], "big"), int.from_bytes(hdr[4:8], "big")
    bpp = {0: 1, 2: 3, 4: 2, 6: 4}[hdr[9]] * hdr[8] // 8
    stride, prev, out = w * bpp, bytearray(w * bpp), []
    for y in range(h):
        f, row = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = row[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 1:
                row[i] = (row[i] + a) & 255
            elif f == 2:
                row[i] = (row[i] + b) & 255
            elif f == 3:
                row[i] = (row[i] + (a + b) // 2) & 255
            elif f == 4:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                row[i] = (row[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out.append(bytes(row))
        prev = row
    return b"".join(out)

def same_pixels(a, b):
    """Whether two PNG files hold the same pixels (their bytes may differ:
    zlib level, chunking). Equal inflated streams need no unfiltering."""
    if a == b:
        return True
    ra, rb = png_rows(a), png_rows(b)
    if ra is None or rb is None or ra[0] != rb[0]:
        return False
    return ra[1] == rb[1] or unfilter(*ra) == unfilter(*rb)

def run(binary, scene, threads, env=None):
    png = os.path.join(out, scene.replace("/", "_") + f".{threads}.png")
    cmd = (["taskset", "-c", "0"] if threads == 1 else []) + [binary, "render",
           os.path.join(sbt, "scenes", scene + ".ray"), "--compat", "--depth", "5", "--width", "512",
           "--threads", str(threads), "-o", png, "--quiet"]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    t = time.perf_counter() - t0
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        sys.exit(f"{scene}: {binary} failed ({code}): {err.decode().strip()}")
    if env is None:
        wall[binary, threads][scene].append(t)
        cpu[binary, threads][scene].append(ru.ru_utime + ru.ru_stime)
    return png, err.decode()

for r in range(rounds):
    for s in scenes:
        for threads in (2, 1):
            for b in binaries:
                png = run(b, s, threads)[0]
                if r > 0 or b != prism:
                    continue
                data = open(png, "rb").read()
                if threads == 2:
                    first = data
                    if keep:
                        open(os.path.join(keep, s.replace("/", "_") + ".png"), "wb").write(data)
                    if same_as:
                        ref = os.path.join(same_as, s.replace("/", "_") + ".png")
                        if not os.path.exists(ref) or not same_pixels(open(ref, "rb").read(), data):
                            print(f"DIFFERS from {same_as}: {s}")
                elif data != first:
                    sys.exit(f"{s}: 1 and 2 threads wrote different bytes")

med = statistics.median
print(f"prism render SCENE --compat --depth 5 --width 512 --quiet; wall seconds, start-up included; "
      f"{rounds} rounds; 2 threads, and 1 thread pinned (taskset -c 0)")
print(f"binary: {prism}" + (f"\nbaseline: {base}" if base else ""))
hdr = f"{'scene':<30} {'2t min':>7} {'2t med':>7} {'1t min':>7} {'1t med':>7} {'cpu2':>6} {'course':>6} {'ratio':>6}"
if base:
    hdr += f" {'b 2t med':>8} {'b 1t med':>8} {'b cpu2':>6} {'x 2t':>5} {'x 1t':>5}"
print(hdr)
tot = {}
for s in scenes:
    w2, w1 = wall[prism, 2][s], wall[prism, 1][s]
    tot["new2"] = tot.get("new2", 0) + med(w2)
    tot["new1"] = tot.get("new1", 0) + med(w1)
    c = course.get(s)
    cs, rs = (f"{c:6.1f}", f"{c / med(w2):5.0f}x") if c else ("", "")
    line = (f"{s:<30} {min(w2):7.3f} {med(w2):7.3f} {min(w1):7.3f} {med(w1):7.3f} {min(cpu[prism, 2][s]):6.3f}"
            f" {cs:>6} {rs:>6}")
    if base:
        b2, b1 = wall[base, 2][s], wall[base, 1][s]
        tot["base2"] = tot.get("base2", 0) + med(b2)
        tot["base1"] = tot.get("base1", 0) + med(b1)
        line += (f" {med(b2):8.3f} {med(b1):8.3f} {min(cpu[base, 2][s]):6.3f} {med(b2) / med(w2):5.2f}"
                 f" {med(b1) / med(w1):5.2f}")
    print(line)
line = f"{'sum of medians':<30} {'':7} {tot['new2']:7.3f} {'':7} {tot['new1']:7.3f}"
if base:
    line += f" {'':6} {'':6} {'':6} {tot['base2']:8.3f} {tot['base1']:8.3f}"
print(line)
slow = sorted(scenes, key=lambda s: -med(wall[prism, 2][s]))
print("slowest at 2 threads:", ", ".join(f"{s} {med(wall[prism, 2][s]):.3f}" for s in slow[:5]))
over = [s for s in slow[3:] if med(wall[prism, 2][s]) > 0.1]
print(f"over 0.1 s (median, 2 threads) beyond the three slowest: {len(over)}", ", ".join(over[:12]),
      "..." if len(over) > 12 else "")
if os.environ["TIMINGS"]:
    n_t = int(os.environ["TIMINGS"]) if os.environ["TIMINGS"].isdigit() else 3
    top = int(os.environ.get("TIMINGS_TOP", "8"))
    print(f"\nPRISM_TIMINGS=1, 2 threads, least of {n_t} runs per phase (seconds; cpu = the process's CPU time):")
    env = dict(os.environ, PRISM_TIMINGS="1")
    for s in slow[:top]:
        best, order = {}, []
        for _ in range(n_t):
            err = run(prism, s, 2, env)[1]
            line = [l for l in err.splitlines() if l.startswith("timings:")]
            if not line:
                continue
            w = line[-1].replace("(", "").replace(")", "").split()[1:]
            for k, v in zip(w[0::2], w[1::2]):
                if k not in best:
                    order.append(k)
                best[k] = min(best.get(k, float("inf")), float(v))
        print(f"{s:<24} " + " ".join(f"{k} {best[k]:.4f}" for k in order) if best else f"{s}: (no timings)")
for f in os.listdir(out):
    os.unlink(os.path.join(out, f))
os.rmdir(out)
PY
