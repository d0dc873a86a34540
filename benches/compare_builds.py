#!/usr/bin/env python3
"""Two or more specula binaries on one scene, alternated round by round, stage by stage.

    python3 benches/compare_builds.py SCENE BASE OTHER... [--rounds 10] [--frames 20]
        [--threads 1]

Each round runs every binary once (`render SCENE --frames F --json`, one-thread runs under
`taskset -c 0`), in the order BASE, OTHER... on even rounds and reversed on odd ones, so that
neither side always runs first after a slow stretch. For each binary it prints the medians over
rounds of the fastest frame (`ms_per_frame_min`) and of the stage medians, and for each OTHER
the median over rounds of its per-round ratio to BASE: the two runs of a round are
neighbours in time, so a slow stretch that takes both cancels out of their ratio.

Give the same binary twice (an A/A run) to see the noise floor: on a shared 2-vCPU host in a
slow stretch, a stage ratio within about 7% of 1 says nothing (BENCHMARKS.md, "Method").
"""
import argparse
import os
import statistics

from compare_llvmpipe import run as run_json

STAGES = ["vertex", "setup_bin", "raster_cpu", "shade_cpu"]


def run(binary, args):
    """One `render --json` run of `binary`: its fastest frame and stage medians, in ms."""
    cmd = [binary, "render", args.scene, "--frames", str(args.frames), "--json",
           "--threads", str(args.threads), "-o", args.png]
    if args.threads == 1:
        cmd = ["taskset", "-c", "0"] + cmd
    d = run_json(cmd)
    return [d["ms_per_frame_min"]] + [d["stages_ms_median"][s] for s in STAGES]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("base")
    ap.add_argument("others", nargs="+")
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--png", default="/tmp/compare_builds.png", help="where each run writes its image")
    args = ap.parse_args()
    binaries = [args.base] + args.others
    results = [[] for _ in binaries]
    for r in range(args.rounds):
        order = list(range(len(binaries)))
        for i in order if r % 2 == 0 else order[::-1]:
            results[i].append(run(binaries[i], args))
    names = ["frame"] + STAGES
    for i, b in enumerate(binaries):
        rows = results[i]
        line = f"{os.path.basename(b):16s} " + " ".join(
            f"{n} {statistics.median(x[k] for x in rows):7.2f}" for k, n in enumerate(names))
        if i > 0:
            line += " | ratio " + " ".join(
                f"{n} {statistics.median(x[k] / y[k] for x, y in zip(rows, results[0])):.3f}"
                for k, n in enumerate(names))
        print(line, flush=True)


if __name__ == "__main__":
    main()
