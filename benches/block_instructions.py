#!/usr/bin/env python3
"""Where one function's instructions per frame go, by how often each instruction runs.

Runs `specula render SCENE --frames A` and `--frames B` under callgrind with per-instruction
counts (`--dump-instr=yes`, collecting inside `Renderer::render` only), takes the difference
per instruction address and divides by B - A: how many times each instruction of FUNCTION
(a substring of its symbol, default `shade_as`) runs in one frame. Instructions that run
equally often form a class: the body of one loop, or a path taken as often as another. The
classes are printed by their instructions per frame, so the listing says, for example, how
many instructions a code path run once per light pair and segment holds. `--disasm K` prints
the disassembly of the K largest classes (objdump).

    python3 benches/block_instructions.py benches/scenes/perf_10k.toml
    python3 benches/block_instructions.py SCENE --function raster_as --specula /tmp/copy --disasm 2

Needs valgrind and objdump. One thread. On perf_10k the two runs take about 1.5 minutes.
"""

import argparse
import collections
import re
import subprocess
import sys

from frame_instructions import callgrind, per_frame


def instruction_counts(specula, scene, frames, function, workdir):
    """Executions of each instruction address of the functions matching `function`."""
    out = callgrind(specula, scene, frames, 1, workdir, ["--dump-instr=yes"])
    counts = collections.Counter()
    names = {}
    current = ""
    addr = 0
    after_call = False
    with open(out) as f:
        for line in f:
            line = line.rstrip("\n")
            if not line:
                continue
            m = re.match(r"(c?fn)=\((\d+)\)(?: (.*))?$", line)
            if m:
                if m.group(3):
                    names[m.group(2)] = m.group(3)
                if m.group(1) == "fn":
                    current = names.get(m.group(2), "")
                continue
            if line.startswith("calls="):
                # The next cost line is the call's inclusive cost, not this function's own.
                after_call = True
                continue
            if line[0] not in "0123456789+-*":
                continue
            fields = line.split()
            pos = fields[0]
            if pos.startswith(("+", "-")):
                step = int(pos[1:], 0)
                addr += step if pos[0] == "+" else -step
            elif pos != "*":
                addr = int(pos, 0)
            if after_call:
                after_call = False
                continue
            # positions: instr line -> address, line, Ir
            if function in current and len(fields) >= 3:
                counts[addr] += int(fields[2])
    return counts


def disassembly(binary, lo, hi):
    text = subprocess.run(
        [
            "objdump",
            "-d",
            "-M",
            "intel",
            "--no-show-raw-insn",
            f"--start-address={lo}",
            f"--stop-address={hi + 16}",
            binary,
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    lines = {}
    for line in text.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(.*)$", line)
        if m:
            lines[int(m.group(1), 16)] = re.sub(r"\s+#.*$", "", m.group(2))
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene")
    p.add_argument("--specula", default="target/release/specula")
    p.add_argument("--function", default="shade_as")
    p.add_argument("--frames", type=int, nargs=2, default=[1, 2], metavar=("A", "B"))
    p.add_argument("--top", type=int, default=16)
    p.add_argument("--disasm", type=int, default=0, metavar="K")
    args = p.parse_args()
    per_address = per_frame(
        lambda n, tmp: instruction_counts(args.specula, args.scene, n, args.function, tmp),
        args.frames,
        "block_instructions.py",
    )
    per_address = {k: v for k, v in per_address.items() if v > 0}
    if not per_address:
        sys.exit(f"block_instructions.py: no instructions of a function matching {args.function!r}")
    classes = collections.defaultdict(list)
    for address, runs in per_address.items():
        classes[round(runs)].append(address)
    total = sum(per_address.values())
    print(f"{args.scene}: {args.function}: {total / 1e6:.1f} M instructions per frame")
    print(f"{'runs per frame':>15} {'instructions':>12} {'M per frame':>11} {'share':>6}  first address")
    ranked = sorted(classes.items(), key=lambda kv: -kv[0] * len(kv[1]))
    for runs, addresses in ranked[: args.top]:
        n = runs * len(addresses)
        print(
            f"{runs:15,} {len(addresses):12} {n / 1e6:11.1f} {100 * n / total:5.1f}%  {min(addresses):#x}"
        )
    if args.disasm:
        code = disassembly(args.specula, min(per_address), max(per_address))
        for runs, addresses in ranked[: args.disasm]:
            print(f"\n== {len(addresses)} instructions run {runs:,} times per frame")
            for address in sorted(addresses):
                print(f"  {address:#x}  {code.get(address, '?')}")


if __name__ == "__main__":
    main()
