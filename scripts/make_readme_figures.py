"""Regenerate the README's demo figures in docs/images/ (small paletted PNGs).

Usage::

    .venv/bin/python scripts/make_readme_figures.py [--out persimon-demo]

Runs the demo (``persimon demo --out DIR`` does the same), then copies its figures to
``docs/images/demo_<name>.png``, downscaled to at most 1000 px wide and reduced to a
128-colour palette so that each stays under 150 kB.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from PIL import Image

from persimon.demo import run_demo

ROOT = Path(__file__).resolve().parent.parent
IMAGES = ROOT / "docs" / "images"
FIGURES = ["scenario", "speed", "surface", "snapshots", "max-field", "slack"]
LIMIT = 150_000


def shrink(src: Path, dst: Path, max_width: int = 1000) -> int:
    """Write ``src`` as a small paletted PNG at ``dst``; returns its size in bytes."""
    with Image.open(src) as im:
        img = im.convert("RGB")
    width = max_width
    while True:
        small = img.copy()
        if small.width > width:
            small.thumbnail((width, width * small.height // small.width), Image.Resampling.LANCZOS)
        small.quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(
            dst, format="PNG", optimize=True
        )
        size = dst.stat().st_size
        if size < LIMIT or width < 400:
            return size
        width = int(width * 0.85)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "persimon-demo",
        help="demo output directory (default: ./persimon-demo)",
    )
    args = parser.parse_args(argv)
    result = run_demo(args.out, progress=False)
    IMAGES.mkdir(parents=True, exist_ok=True)
    for name in FIGURES:
        dst = IMAGES / f"demo_{name.replace('-', '_')}.png"
        size = shrink(args.out / f"{name}.png", dst)
        print(f"{dst.relative_to(ROOT)}: {size / 1000:.0f} kB")
        if size >= LIMIT:
            print(f"error: {dst} is {size} bytes, over {LIMIT}", file=sys.stderr)
            return 1
    columns = ("optimal", "constant max speed", "synchronised")
    for quantity, *values in result.summary_rows():
        shown = zip(columns, values, strict=False)  # the synchronised column may be absent
        print(f"{quantity}: " + ", ".join(f"{c} {v}" for c, v in shown))
    return 0


if __name__ == "__main__":
    sys.exit(main())
