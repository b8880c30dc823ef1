#!/usr/bin/env python3
"""Converts a linear PFM render to an sRGB 8-bit PNG at a given exposure
(in stops), with ImageMagick's `convert` for the PNG encoding.
Usage: python3 scenes/tools/pfm_to_png.py in.pfm out.png [EV]"""
import os
import struct
import subprocess
import sys
import tempfile


def srgb(v):
    v = max(0.0, min(1.0, v))
    return 12.92 * v if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055


def main():
    src, dst = sys.argv[1], sys.argv[2]
    gain = 2.0 ** float(sys.argv[3]) if len(sys.argv) > 3 else 1.0
    with open(src, "rb") as f:
        assert f.readline().strip() == b"PF", "colour PFM expected"
        w, h = map(int, f.readline().split())
        fmt = "<" if float(f.readline()) < 0 else ">"
        data = struct.unpack(fmt + "%df" % (w * h * 3), f.read(w * h * 12))
    out = bytearray()
    for y in range(h):  # PFM rows run bottom to top
        row = data[(h - 1 - y) * w * 3:(h - y) * w * 3]
        out += bytes(int(srgb(v * gain) * 255 + 0.5) for v in row)
    with tempfile.NamedTemporaryFile(suffix=".ppm", delete=False) as t:
        t.write(b"P6\n%d %d\n255\n" % (w, h) + bytes(out))
    try:
        subprocess.run(["convert", t.name, dst], check=True)
    finally:
        os.unlink(t.name)


if __name__ == "__main__":
    main()
