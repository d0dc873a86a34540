#!/usr/bin/env python3
"""Bounded memory: a large render of the default scene peaks under 1.5x its RGB8 image.

Renders the embedded default scene at SIZE x SIZE (8192 by default) with 1 and 4 samples per
pixel, each in its own process, and reads each one's peak resident set (ru_maxrss). The
image lives in the tiles as 4 bytes a pixel and is streamed into the PNG encoder row by
row, so the peak is about 4/3 of the RGB8 image (3 bytes a pixel) plus the program; a
row-major copy of the image for the encoder would make it about 2.4x and fail here.

    python3 tests/memory/check.py [--specula target/release/specula] [--size 8192]
"""

import argparse
import os
import subprocess
import sys
import tempfile

LIMIT = 1.5


def peak_bytes(cmd):
    """Runs `cmd` in a child of a fresh Python, so that ru_maxrss is this render's alone."""
    probe = (
        "import resource, subprocess, sys\n"
        "r = subprocess.run(sys.argv[1:])\n"
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
        "sys.exit(r.returncode)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe, *cmd], capture_output=True, text=True
    )
    if out.returncode != 0:
        sys.exit(f"memory check: {' '.join(cmd)} failed:\n{out.stderr}")
    return int(out.stdout.strip()) * 1024  # ru_maxrss is in KiB on Linux


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--specula", default="target/release/specula")
    parser.add_argument("--size", type=int, default=8192)
    args = parser.parse_args()
    rgb8 = 3 * args.size * args.size
    failed = False
    with tempfile.TemporaryDirectory() as tmp:
        for samples in (1, 4):
            out = os.path.join(tmp, f"big{samples}.png")
            peak = peak_bytes(
                [args.specula, "render", "-q", "-o", out,
                 "--width", str(args.size), "--height", str(args.size),
                 "--samples", str(samples)]
            )
            ratio = peak / rgb8
            ok = ratio < LIMIT
            failed |= not ok
            print(
                f"{args.size}x{args.size}, {samples} sample(s): peak {peak / 1e6:.1f} MB, "
                f"{ratio:.2f}x the {rgb8 / 1e6:.1f} MB RGB8 image "
                f"({'ok' if ok else f'over {LIMIT}x'})"
            )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
