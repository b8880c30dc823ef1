#!/usr/bin/env python3
"""Reads the bow radii off a rendered rainbow (a .pfm render of
scenes/rainbow.ray, or of scenes/droplets.ray with --sun 12 --look 24 --fov 44):
every pixel's camera ray is turned into its angle from the antisolar point,
pixels are averaged in 0.1-degree rings, and the rings where red and blue
peak are reported for the primary (36-46 deg) and secondary (47-58 deg) bows.
The camera looks along the meridian of the antisolar point; its elevation,
the sun's and the vertical field of view are those of scenes/rainbow.ray
unless given.
Usage: python3 scenes/tools/measure_bow.py rainbow.pfm [--sun DEG] [--look DEG] [--fov DEG]"""
import argparse
import math
import struct

ASPECT = 16 / 9


def read_pfm(path):
    with open(path, "rb") as f:
        assert f.readline().strip() == b"PF", "colour PFM expected"
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        fmt = "<" if scale < 0 else ">"
        data = struct.unpack(fmt + "%df" % (w * h * 3), f.read(w * h * 12))
    rows = [data[(h - 1 - y) * w * 3:(h - y) * w * 3] for y in range(h)]  # top row first
    return w, h, rows


def main():
    ap = argparse.ArgumentParser(description="bow radii off a rainbow render")
    ap.add_argument("pfm")
    ap.add_argument("--sun", type=float, default=8.0, help="sun elevation, degrees")
    ap.add_argument("--look", type=float, default=20.0, help="camera elevation, degrees")
    ap.add_argument("--fov", type=float, default=62.0, help="vertical field of view, degrees")
    args = ap.parse_args()
    w, h, rows = read_pfm(args.pfm)
    le = math.radians(args.look)
    look = (0.0, math.sin(le), -math.cos(le))
    up = (0.0, math.cos(le), math.sin(le))
    hh = 2 * math.tan(math.radians(args.fov) / 2)
    u = (hh * ASPECT, 0.0, 0.0)  # (up x -look) is +x here
    v = tuple(c * hh for c in up)
    se = math.radians(args.sun)
    anti = (0.0, -math.sin(se), -math.cos(se))  # where the light travels: the antisolar point
    bins = {}
    for y in range(h):
        row = rows[y]
        fy = 1 - (y + 0.5) / h
        for x in range(w):
            fx = (x + 0.5) / w
            d = [look[i] + (fx - 0.5) * u[i] + (fy - 0.5) * v[i] for i in range(3)]
            n = math.sqrt(sum(c * c for c in d))
            cosang = sum(d[i] * anti[i] for i in range(3)) / n
            ang = math.degrees(math.acos(max(-1.0, min(1.0, cosang))))
            k = int(ang * 10)
            b = bins.setdefault(k, [0.0, 0.0, 0.0, 0])
            b[0] += row[3 * x]
            b[1] += row[3 * x + 1]
            b[2] += row[3 * x + 2]
            b[3] += 1

    def mean(k, c):
        b = bins.get(k)
        return b[c] / b[3] if b and b[3] > 20 else 0.0

    def smooth(k, c):  # 0.5-degree box over the 0.1-degree rings
        return sum(mean(j, c) for j in range(k - 2, k + 3)) / 5

    def peak(lo, hi, c):
        best = max(range(int(lo * 10), int(hi * 10)), key=lambda k: smooth(k, c))
        return (best + 0.5) / 10

    print("primary bow:   red peak %.1f deg, blue peak %.1f deg" % (peak(36, 46, 0), peak(36, 46, 2)))
    print("secondary bow: red peak %.1f deg, blue peak %.1f deg" % (peak(47, 58, 0), peak(47, 58, 2)))
    inside = sum(smooth(k, 1) for k in range(300, 380)) / 80
    band = sum(smooth(k, 1) for k in range(440, 490)) / 50
    print("mean green inside the primary (30-38 deg) %.4f, in the dark band (44-49 deg) %.4f" % (inside, band))


if __name__ == "__main__":
    main()
