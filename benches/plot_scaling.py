#!/usr/bin/env python3
"""Plots how a frame's time grows with resolution and triangle count, from the criterion
results of `cargo bench --bench pipeline -- frame/` (target/criterion/frame/...), as an SVG
with no dependencies beyond the standard library.

    python3 benches/plot_scaling.py [--out docs/frame_scaling.svg]
"""
import argparse
import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = [("perf_10k", 10082), ("perf_100k", 100802), ("perf_1m", 1000162)]
SIZES = [(1280, 720), (1920, 1080), (3840, 2160)]
COLORS = ["#1e64dc", "#e69600", "#10963c"]


def estimate(scene, w, h, threads):
    path = os.path.join(ROOT, "target/criterion/frame", f"{scene}_{w}x{h}", f"{threads}_threads",
                        "new", "estimates.json")
    with open(path) as f:
        return json.load(f)["median"]["point_estimate"] / 1e6  # ns -> ms


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "docs/frame_scaling.svg"))
    args = ap.parse_args()
    W, H, M = 720, 420, 60
    data = {(s, size, t): estimate(s, *size, t) for s, _ in SCENES for size in SIZES for t in (1, 2)}
    ymax = max(data.values()) * 1.1
    pixels = [w * h for w, h in SIZES]
    xmax = max(pixels) * 1.05
    sx = lambda p: M + (W - 2 * M) * p / xmax
    sy = lambda ms: H - M - (H - 2 * M) * ms / ymax
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>',
           f'<line x1="{M}" y1="{H - M}" x2="{W - M}" y2="{H - M}" stroke="black"/>',
           f'<line x1="{M}" y1="{M}" x2="{M}" y2="{H - M}" stroke="black"/>',
           f'<text x="{W / 2}" y="{H - 15}" text-anchor="middle">pixels per frame (1280x720, 1920x1080, 3840x2160)</text>',
           f'<text x="15" y="{H / 2}" transform="rotate(-90 15 {H / 2})" text-anchor="middle">ms per frame (median)</text>',
           f'<text x="{W / 2}" y="25" text-anchor="middle" font-size="14">specula frame time: solid 2 threads, dashed 1 thread</text>']
    step = 10 ** int(f"{ymax:e}".split("e")[1])
    tick = 0.0
    while tick <= ymax:
        out.append(f'<line x1="{M - 4}" y1="{sy(tick):.1f}" x2="{W - M}" y2="{sy(tick):.1f}" stroke="#e0e0e0"/>')
        out.append(f'<text x="{M - 8}" y="{sy(tick) + 4:.1f}" text-anchor="end">{tick:g}</text>')
        tick += step if ymax / step < 12 else 2 * step
    for p, (w, h) in zip(pixels, SIZES):
        out.append(f'<text x="{sx(p):.1f}" y="{H - M + 16}" text-anchor="middle">{w}x{h}</text>')
    for (scene, tris), color in zip(SCENES, COLORS):
        for t, dash in ((2, ""), (1, ' stroke-dasharray="6 4"')):
            pts = " ".join(f"{sx(p):.1f},{sy(data[(scene, size, t)]):.1f}" for p, size in zip(pixels, SIZES))
            out.append(f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="2"{dash}/>')
        last = data[(scene, SIZES[-1], 2)]
        out.append(f'<text x="{sx(pixels[-1]) - 6:.1f}" y="{sy(last) - 8:.1f}" text-anchor="end" fill="{color}">{tris:,} triangles</text>')
    out.append("</svg>")
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as f:
        f.write("\n".join(out) + "\n")
    print(f"wrote {args.out}")
    for k, v in sorted(data.items()):
        print(k, f"{v:.1f} ms")


if __name__ == "__main__":
    main()
