#!/usr/bin/env python3
"""Instructions per frame, by function, under callgrind: a count that host noise cannot move.

Runs `specula render SCENE --frames A` and `--frames B` under
`valgrind --tool=callgrind --toggle-collect=*::Renderer::render` (so scene
loading, mesh generation and PNG encoding are not counted) and prints, per function, the
exclusive instructions of one frame: (count at B - count at A) / (B - A). The difference
also removes what only the first frame does (buffers growing).

    python3 benches/frame_instructions.py benches/scenes/perf_1m.toml
    python3 benches/frame_instructions.py SCENE --specula /tmp/specula-copy --threads 1

Needs valgrind (callgrind_annotate). On a 1M-triangle scene each run takes about a minute.
"""

import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile


def callgrind(specula, scene, frames, threads, workdir, extra=()):
    """Runs `specula render SCENE --frames N` under callgrind, collecting inside
    `Renderer::render` only (`extra`: more valgrind options), and returns the output file."""
    out = os.path.join(workdir, f"callgrind.{frames}.out")
    subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            *extra,
            "--toggle-collect=*::Renderer::render",
            f"--callgrind-out-file={out}",
            specula,
            "render",
            scene,
            "-o",
            os.path.join(workdir, "frame.png"),
            "--frames",
            str(frames),
            "--threads",
            str(threads),
            "--json",
        ],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return out


def per_frame(count, frames, script):
    """`count(frames, workdir)` (a Counter) at frame counts A < B, differenced: one frame's
    share, without what only the first frame does."""
    a, b = frames
    if b <= a:
        sys.exit(f"{script}: --frames A B needs B > A")
    with tempfile.TemporaryDirectory() as tmp:
        lo = count(a, tmp)
        hi = count(b, tmp)
    return {k: (hi[k] - lo.get(k, 0)) / (b - a) for k in hi}


def per_function(specula, scene, frames, threads, workdir):
    out = callgrind(specula, scene, frames, threads, workdir)
    text = subprocess.run(
        ["callgrind_annotate", "--auto=no", "--threshold=100", out],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    counts = collections.Counter()
    for line in text.splitlines():
        m = re.match(r"\s*([0-9,]+) \([ 0-9.]+%\)\s+(\S.*)$", line)
        if not m or "PROGRAM TOTALS" in line:
            continue
        name = m.group(2).rsplit(":", 1)[-1]
        name = re.sub(r" \[.*\]$", "", name).strip()
        counts[name] += int(m.group(1).replace(",", ""))
    return counts


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene")
    p.add_argument("--specula", default="target/release/specula")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--frames", type=int, nargs=2, default=[1, 3], metavar=("A", "B"))
    p.add_argument("--top", type=int, default=12)
    args = p.parse_args()
    frame = per_frame(
        lambda n, tmp: per_function(args.specula, args.scene, n, args.threads, tmp),
        args.frames,
        "frame_instructions.py",
    )
    total = sum(frame.values())
    print(f"{args.scene}: {total / 1e6:.1f} M instructions per frame")
    for name, n in sorted(frame.items(), key=lambda kv: -kv[1])[: args.top]:
        print(f"{n / 1e6:9.1f} M {100 * n / total:5.1f}%  {name}")


if __name__ == "__main__":
    main()
