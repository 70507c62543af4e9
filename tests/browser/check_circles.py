"""Checks screenshots of the dashboard's I/Q canvases. By default each shows the fitted
ellipse as a closed ring (the fit colour all around a centre, none inside it) and the live
samples (the trail colour); with --live (taken mid-fall), the live samples themselves form
the ring. usage: check_circles.py [--live] IQ.png... ; exit 1 naming the file otherwise."""
import sys

import matplotlib.image
import numpy as np

FIT = (224, 112, 32)    # --fit in daq/dashboard/index.html
TRAIL = (31, 111, 180)  # --trail


def mask(rgb, colour, tol=40):
    return np.all(np.abs(rgb - np.array(colour)) <= tol, axis=2)


def check(path, live):
    rgb = matplotlib.image.imread(path)[:, :, :3] * 255.0
    h, w = rgb.shape[:2]
    ring, other = (TRAIL, FIT) if live else (FIT, TRAIL)
    ys, xs = np.nonzero(mask(rgb, ring))
    if len(xs) < 200:
        return f"{len(xs)} pixels of the {'trail' if live else 'fit'} colour: no ring drawn"
    cx, cy = xs.mean(), ys.mean()
    r = np.hypot(xs - cx, ys - cy)
    med = np.median(r)
    if med < 0.2 * min(w, h):
        return f"the ellipse is {2 * med:.0f} px across in a {w} x {h} canvas: too small to read"
    # A ring: its pixels near one radius (an ellipse of axis ratio up to 2 stays within 40 %),
    # none in the middle, and all around the centre (every 10 degrees).
    if np.mean(np.abs(r / med - 1) < 0.4) < 0.95 or np.any(r < 0.4 * med):
        return "the colour is not a ring around its centre"
    bins = np.unique((np.degrees(np.arctan2(ys - cy, xs - cx)) // 10).astype(int))
    if len(bins) < 36:
        return f"the ring covers {len(bins)} of 36 10-degree sectors: not closed"
    if not live and mask(rgb, other).sum() < 4:
        return "no live I/Q samples drawn"
    return None


live = "--live" in sys.argv[1:]
files = [a for a in sys.argv[1:] if a != "--live"]
failures = 0
for p in files:
    why = check(p, live)
    print(f"{p}: {why or ('the live samples run round a closed ring' if live else 'a closed fitted ring and live samples')}")
    failures += why is not None
sys.exit(1 if failures or not files else 0)
