#!/usr/bin/env python3
"""specula against Mesa's llvmpipe on the same scene files, interleaved in one run.

    python3 benches/compare_llvmpipe.py --harness /tmp/mesa-anchor [--frames 10] [--rounds 3]
        [--scenes perf_1m ...] [--threads 2 ...] [--samples 4] [--pin]

The harness is a copy of the llvmpipe harness after its setup.sh has run (see its README). For
each scene and thread count, llvmpipe (render.py --mode glsl, LP_NUM_THREADS=N) and specula
(render --threads N --frames F --json) run alternately, `rounds` times each; both time a frame
from the loaded scene to the finished framebuffer after one warm-up frame, excluding file
loading, mesh generation, upload/read-back and PNG encoding. Prints one JSON line per
measurement and a Markdown table of the medians over rounds and their ratio, and of the best
round on each side (the least disturbed by other work on a shared machine) and its ratio,
and the median of the rounds' own ratios (each round's llvmpipe and specula runs are
neighbours in time, so a slow stretch that takes both cancels out of their ratio).

Each JSON line also carries `cpu_s` and `wall_s`: the CPU time (user + system) and the wall
time of the whole process (loading and warm-up included), whose ratio says how many cores it
kept busy. llvmpipe's LP_NUM_THREADS counts its rasterizer threads; its vertex work and
binning run on the calling thread besides, so with LP_NUM_THREADS=1 it also uses the second
vCPU, where `specula --threads 1` runs on one. `--pin` runs every one-thread measurement of
both under `taskset -c 0`, so that each has one vCPU.
"""
import argparse
import json
import os
import statistics
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCENES = ["perf_10k", "perf_100k", "perf_1m", "perf_100k_4k"]


def run(cmd, env=None):
    """Runs `cmd`; its last stdout line as JSON, with the process's CPU and wall seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.monotonic()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.monotonic() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{out.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "cpu_s": round(cpu, 3),
            "wall_s": round(wall, 3)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--harness", required=True)
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--specula", default=os.path.join(ROOT, "target/release/specula"))
    ap.add_argument("--scenes", nargs="+", choices=SCENES, default=SCENES)
    ap.add_argument("--threads", nargs="+", type=int, choices=(1, 2), default=(1, 2))
    ap.add_argument("--samples", type=int, default=1, choices=(1, 4),
                    help="samples per pixel for both: 4 is llvmpipe's 4x MSAA (the harness's "
                    "--samples 4, resolved inside each frame) against specula --samples 4")
    ap.add_argument("--pin", action="store_true",
                    help="run one-thread measurements of both under taskset -c 0 (one vCPU each)")
    args = ap.parse_args()
    py = os.path.join(args.harness, ".venv/bin/python")
    msaa = ["--samples", str(args.samples)] if args.samples > 1 else []
    rows = []
    for scene in args.scenes:
        path = os.path.join(args.harness, "scenes", f"{scene}.toml")
        for threads in args.threads:
            lp, sp, lp_cores, sp_cores = [], [], [], []
            pin = ["taskset", "-c", "0"] if args.pin and threads == 1 else []
            for _ in range(args.rounds):
                env = dict(os.environ, LP_NUM_THREADS=str(threads))
                a = run([*pin, py, os.path.join(args.harness, "render.py"), path, "-o",
                         "/tmp/lp.png", "--mode", "glsl", "--frames", str(args.frames),
                         *msaa], env)
                print(json.dumps({"scene": scene, "threads": threads, "pinned": bool(pin), **a}),
                      flush=True)
                lp.append(a["ms_per_frame_median"])
                lp_cores.append(a["cpu_s"] / a["wall_s"])
                b = run([*pin, args.specula, "render", path, "-o", "/tmp/sp.png", "--threads",
                         str(threads), "--frames", str(args.frames), "--json", *msaa])
                print(json.dumps({"scene": scene, "pinned": bool(pin), **b}), flush=True)
                sp.append(b["ms_per_frame_median"])
                sp_cores.append(b["cpu_s"] / b["wall_s"])
            paired = statistics.median(a / b for a, b in zip(lp, sp))
            threads_label = f"{threads} (pinned)" if pin else str(threads)
            rows.append((scene, threads_label, statistics.median(lp), statistics.median(sp),
                         min(lp), min(sp), paired, statistics.median(lp_cores),
                         statistics.median(sp_cores)))
    print("\n| scene | threads | llvmpipe ms | specula ms | speedup | best round, llvmpipe | specula "
          "| speedup | median of the rounds' speedups | cores busy, llvmpipe / specula |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for scene, threads, lp, sp, lp_best, sp_best, paired, lp_c, sp_c in rows:
        print(f"| {scene} | {threads} | {lp:.1f} | {sp:.1f} | {lp / sp:.1f}x "
              f"| {lp_best:.1f} | {sp_best:.1f} | {lp_best / sp_best:.1f}x | {paired:.1f}x "
              f"| {lp_c:.2f} / {sp_c:.2f} |")


if __name__ == "__main__":
    main()
