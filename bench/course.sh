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
# Usage: bench/course.sh [PRISM_BINARY]         (default build/prism)
# Environment: ROUNDS, FILTER (substring of the scene path), KEEP=DIR (keep
# each scene's PNG there), SAME_AS=DIR (compare each PNG with DIR's, byte
# for byte, and say which differ), TIMINGS=1 (one extra run per scene with
# PRISM_TIMINGS=1: the phases the library reports).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
prism="$(realpath "${1:-$root/build/prism}")"
sbt="$root/../shared/scenes/sbt"
[ -d "$sbt/ref" ] || { echo "course scenes not found at $sbt" >&2; exit 2; }
[ -x "$prism" ] || { echo "no prism binary at $prism" >&2; exit 2; }
command -v taskset >/dev/null || { echo "taskset (util-linux) is needed" >&2; exit 2; }
export PRISM="$prism" SBT="$sbt" ROUNDS="${ROUNDS:-5}" FILTER="${FILTER:-}" KEEP="${KEEP:-}" \
       SAME_AS="${SAME_AS:-}" TIMINGS="${TIMINGS:-}"
exec python3 - <<'PY'
import os, statistics, subprocess, sys, tempfile, time

prism, sbt, rounds = os.environ["PRISM"], os.environ["SBT"], int(os.environ["ROUNDS"])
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

def run(scene, threads, pin, env=None):
    png = os.path.join(out, scene.replace("/", "_") + f".{threads}.png")
    cmd = (["taskset", "-c", "0"] if pin else []) + [prism, "render", os.path.join(sbt, "scenes", scene + ".ray"),
           "--compat", "--depth", "5", "--width", "512", "--threads", str(threads), "-o", png, "--quiet"]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    t = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"{scene}: prism failed ({p.returncode}): {err.decode().strip()}")
    cpu[threads].setdefault(scene, []).append(ru.ru_utime + ru.ru_stime)
    return t, png, err.decode()

cpu = {1: {}, 2: {}}  # user + system seconds of each run
t2 = {s: [] for s in scenes}
t1 = {s: [] for s in scenes}
for r in range(rounds):
    for s in scenes:
        t, png2, _ = run(s, 2, False)
        t2[s].append(t)
        t, png1, _ = run(s, 1, True)
        t1[s].append(t)
        if r == 0:
            a, b = open(png2, "rb").read(), open(png1, "rb").read()
            if a != b:
                sys.exit(f"{s}: 1 and 2 threads wrote different bytes")
            if keep:
                open(os.path.join(keep, s.replace("/", "_") + ".png"), "wb").write(a)
            if same_as:
                ref = os.path.join(same_as, s.replace("/", "_") + ".png")
                if not os.path.exists(ref) or open(ref, "rb").read() != a:
                    print(f"DIFFERS from {same_as}: {s}")

print(f"prism render SCENE --compat --depth 5 --width 512 --quiet; wall seconds, start-up included; "
      f"{rounds} rounds; {prism}")
print(f"{'scene':<36} {'2t min':>7} {'2t med':>7} {'1t min':>7} {'1t med':>7} {'course':>7} {'ratio':>7} {'cpu2':>6} {'cpu1':>6}")
tot2 = tot1 = 0.0
for s in scenes:
    m2, d2, m1, d1 = min(t2[s]), statistics.median(t2[s]), min(t1[s]), statistics.median(t1[s])
    tot2 += d2
    tot1 += d1
    c = course.get(s)
    cs, rs = (f"{c:7.1f}", f"{c / d2:6.0f}x") if c else ("", "")
    print(f"{s:<36} {m2:7.3f} {d2:7.3f} {m1:7.3f} {d1:7.3f} {cs:>7} {rs:>7} {min(cpu[2][s]):6.3f} {min(cpu[1][s]):6.3f}")
print(f"{'sum of medians':<36} {'':7} {tot2:7.3f} {'':7} {tot1:7.3f}")
slow = sorted(scenes, key=lambda s: -statistics.median(t2[s]))
print("slowest at 2 threads:", ", ".join(f"{s} {statistics.median(t2[s]):.3f}" for s in slow[:5]))
over = [s for s in slow[3:] if statistics.median(t2[s]) > 0.1]
print("over 0.1 s (median, 2 threads) beyond the three slowest:", ", ".join(over) if over else "none")
if os.environ["TIMINGS"]:
    n_t = int(os.environ["TIMINGS"]) if os.environ["TIMINGS"].isdigit() else 3
    top = int(os.environ.get("TIMINGS_TOP", "8"))
    print(f"\nPRISM_TIMINGS=1, 2 threads, least of {n_t} runs per phase (seconds; cpu = the process's CPU time):")
    env = dict(os.environ, PRISM_TIMINGS="1")
    for s in slow[:top]:
        best = {}
        order = []
        for _ in range(n_t):
            _, _, err = run(s, 2, False, env)
            line = [l for l in err.splitlines() if l.startswith("timings:")]
            if not line:
                continue
            w = line[-1].replace("(", "").replace(")", "").split()[1:]
            for k, v in zip(w[0::2], w[1::2]):
                if k not in best:
                    order.append(k)
                best[k] = min(best.get(k, float("inf")), float(v))
        print(f"{s:<28} " + " ".join(f"{k} {best[k]:.4f}" for k in order) if best else f"{s}: (no timings reported)")
for f in os.listdir(out):
    os.unlink(os.path.join(out, f))
os.rmdir(out)
PY
