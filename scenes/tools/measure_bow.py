#!/usr/bin/env python3
"""Reads the bow radii off a rendered scenes/rainbow.ray (a .pfm render):
every pixel's camera ray is turned into its angle from the antisolar point,
pixels are averaged in 0.1-degree rings, and the rings where red and blue
peak are reported for the primary (36-46 deg) and secondary (47-58 deg) bows.
Usage: python3 scenes/tools/measure_bow.py rainbow.pfm"""
import math
import struct
import sys

SUN_ELEVATION_DEG = 12.0      # as in gen_rainbow.py
LOOK_ELEVATION_DEG = 24.0
FOV_DEG = 44.0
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
    w, h, rows = read_pfm(sys.argv[1])
    le = math.radians(LOOK_ELEVATION_DEG)
    look = (0.0, math.sin(le), -math.cos(le))
    up = (0.0, math.cos(le), math.sin(le))
    hh = 2 * math.tan(math.radians(FOV_DEG) / 2)
    u = (hh * ASPECT, 0.0, 0.0)  # (up x -look) is +x here
    v = tuple(c * hh for c in up)
    se = math.radians(SUN_ELEVATION_DEG)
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
