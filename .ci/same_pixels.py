#!/usr/bin/env python3
"""Exit 0 when two PNGs hold the same decoded RGB pixels (any compression, any text chunks),
else say where they differ and exit 1.

    python3 .ci/same_pixels.py A.png B.png
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "pixels"))
from check import decode_png  # noqa: E402  (the repository's one PNG decoder)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__.strip())
    a, b = sys.argv[1:]
    (wa, ha, pa), (wb, hb, pb) = (decode_png(open(p, "rb").read()) for p in (a, b))
    if (wa, ha) != (wb, hb):
        print(f"{a} is {wa}x{ha}, {b} is {wb}x{hb}", file=sys.stderr)
        return 1
    if pa != pb:
        i = next(k for k in range(len(pa)) if pa[k] != pb[k]) // 3
        x, y = i % wa, i // wa
        print(f"{a} and {b} differ first at pixel {x},{y}: {tuple(pa[3*i:3*i+3])} vs {tuple(pb[3*i:3*i+3])}",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
