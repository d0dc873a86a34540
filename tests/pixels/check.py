#!/usr/bin/env python3
"""Pixel identity: every example and benchmark scene, in every shading mode, and the textbook
figure, renders to exactly the pixels recorded in tests/pixels/hashes.txt.

A change that must not change what users see (a refactoring, a speed-up) keeps this green;
one that changes pixels on purpose records the new hashes with --update and says why in its
commit. The hash is SHA-256 of the decoded RGB rows (not of the PNG file, whose compression
may change), with the size. Scenes render with `--kernel simd8`, so that the hashes hold on
every host, with or without AVX-512.

    python3 tests/pixels/check.py [--specula target/release/specula] [--update]

Needs only Python 3 (the PNG decoder is below: 8-bit RGB, non-interlaced, as specula
writes).
"""

import argparse
import hashlib
import os
import struct
import subprocess
import sys
import tempfile
import zlib

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
HASHES = os.path.join(ROOT, "tests", "pixels", "hashes.txt")
MODES = ("phong", "gouraud", "flat")


def decode_png(data):
    """The (width, height, RGB bytes) of an 8-bit RGB PNG."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, width = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if (depth, color, interlace) != (8, 2, 0):
                raise ValueError(f"unsupported PNG: depth {depth}, color {color}, interlace {interlace}")
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    raw = zlib.decompress(idat)
    stride, bpp = width * 3, 3
    out, prev = bytearray(), bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
            elif f != 0:
                raise ValueError(f"bad PNG filter {f}")
        out += line
        prev = line
    return width, height, bytes(out)


def cases():
    """(name, command arguments after `specula`) for every picture checked."""
    scenes = []
    for folder in ("examples", os.path.join("benches", "scenes")):
        for f in sorted(os.listdir(os.path.join(ROOT, folder))):
            if f.endswith(".toml"):
                scenes.append(os.path.join(folder, f))
    for scene in scenes:
        text = open(os.path.join(ROOT, scene), encoding="utf-8").read()
        big = "perf_1m" in scene
        for mode in MODES if not big else ("phong",):
            yield f"{scene} {mode}", scene, mode, text
    yield "diagram --equations", None, None, None


def render(specula, scene, mode, text, out, work):
    if scene is None:
        cmd = [specula, "diagram", "-o", out, "--equations"]
    else:
        path = os.path.join(ROOT, scene)
        if mode != "phong" or "shading =" in text:
            # The scene with [lighting] shading set to `mode`, beside the original so that
            # its relative mesh paths still resolve.
            lines, done = [], False
            for line in text.splitlines():
                if line.strip().startswith("shading ="):
                    continue
                lines.append(line)
                if line.strip() == "[lighting]" and not done:
                    lines.append(f'shading = "{mode}"')
                    done = True
            if not done:
                lines += ["[lighting]", f'shading = "{mode}"']
            path = os.path.join(os.path.dirname(path), f".pixels-{os.getpid()}-{mode}.toml")
            with open(path, "w", encoding="utf-8") as f:
                f.write("\n".join(lines) + "\n")
        # The 8-lane kernel: the default (`simd`) runs 16 lanes on AVX-512 CPUs, whose
        # estimates round differently (held to the scalar reference by tests/it/kernel.rs);
        # the 8-lane pixels are the same on every CPU the default build runs on.
        cmd = [specula, "render", path, "-o", out, "--quiet", "--kernel", "simd8"]
    try:
        subprocess.run(cmd, check=True, cwd=work)
    finally:
        if scene is not None and os.path.basename(cmd[2]).startswith(".pixels-"):
            os.remove(cmd[2])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--specula", default=os.path.join(ROOT, "target", "release", "specula"))
    ap.add_argument("--update", action="store_true", help="record the current pixels")
    args = ap.parse_args()
    args.specula = os.path.abspath(args.specula)
    want = {}
    if os.path.exists(HASHES) and not args.update:
        for line in open(HASHES, encoding="utf-8"):
            if line.strip() and not line.startswith("#"):
                digest, size, name = line.rstrip("\n").split(" ", 2)
                want[name] = (digest, size)
    got, failed = [], 0
    with tempfile.TemporaryDirectory() as work:
        out = os.path.join(work, "out.png")
        for name, scene, mode, text in cases():
            render(args.specula, scene, mode, text, out, work)
            w, h, rgb = decode_png(open(out, "rb").read())
            digest, size = hashlib.sha256(rgb).hexdigest(), f"{w}x{h}"
            got.append(f"{digest} {size} {name}")
            if not args.update:
                if name not in want:
                    print(f"new picture, no recorded hash: {name}")
                    failed += 1
                elif want[name] != (digest, size):
                    print(f"pixels changed: {name} ({want[name][1]} -> {size})")
                    failed += 1
    if args.update:
        with open(HASHES, "w", encoding="utf-8") as f:
            f.write("# sha256 of the decoded RGB rows, size, picture (tests/pixels/check.py)\n")
            f.write("\n".join(got) + "\n")
        print(f"recorded {len(got)} pictures in {os.path.relpath(HASHES, ROOT)}")
        return 0
    missing = set(want) - {g.split(" ", 2)[2] for g in got}
    for name in sorted(missing):
        print(f"recorded but not rendered: {name}")
    failed += len(missing)
    print(f"pixels: {len(got) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
