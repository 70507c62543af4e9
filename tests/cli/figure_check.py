#!/usr/bin/python3
"""Checks a figure for the CLI tests: a PNG of the expected size with some drawing in it
and the text chunks it should carry.

    figure_check.py PNG [--size W,H] [--width W] [--height-range LO,HI] [--min-colours N]
                        [--text KEY=SUBSTRING]...

W, H in pixels (figsize in inches x the scripts' 110 dpi). --min-colours: distinct colours,
a floor a blank or one-line canvas does not reach (antialiased text and lines give a few
hundred; a colour map thousands). Exit 1 with one line naming the figure and the failure."""
import argparse
import sys

from PIL import Image


def main():
    p = argparse.ArgumentParser()
    p.add_argument("png")
    p.add_argument("--size")
    p.add_argument("--width", type=int)
    p.add_argument("--height-range")
    p.add_argument("--min-colours", type=int, default=0)
    p.add_argument("--text", action="append", default=[])
    a = p.parse_args()
    with Image.open(a.png) as im:
        if im.format != "PNG":
            return f"not a PNG but {im.format}"
        w, h = im.size
        if a.size and (w, h) != tuple(int(x) for x in a.size.split(",")):
            return f"size {w}x{h}, expected {a.size.replace(',', 'x')}"
        if a.width and w != a.width:
            return f"width {w}, expected {a.width}"
        if a.height_range:
            lo, hi = (int(x) for x in a.height_range.split(","))
            if not lo <= h <= hi:
                return f"height {h}, expected {lo} to {hi}"
        colours = im.convert("RGB").getcolors(maxcolors=1 << 24)
        if len(colours) < a.min_colours:
            return f"{len(colours)} distinct colours, fewer than {a.min_colours}: next to nothing drawn"
        chunks = dict(im.text)
        for kv in a.text:
            key, _, want = kv.partition("=")
            if want not in chunks.get(key, ""):
                return f"text chunk {key} {chunks.get(key)!r} does not hold {want!r}"
    return None


if __name__ == "__main__":
    why = main()
    if why:
        print(f"{sys.argv[1]}: {why}", file=sys.stderr)
    sys.exit(1 if why else 0)
