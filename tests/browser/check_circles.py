"""Checks screenshots of the dashboard's I/Q canvases: each shows the fitted ellipse as a
closed ring (the fit colour all around a centre, none inside it) and the live samples (the
trail colour). usage: check_circles.py IQ.png... ; exit 1 naming the file otherwise."""
import sys

import matplotlib.image
import numpy as np

FIT = (224, 112, 32)    # --fit in daq/dashboard/index.html
TRAIL = (31, 111, 180)  # --trail


def mask(rgb, colour, tol=40):
    return np.all(np.abs(rgb - np.array(colour)) <= tol, axis=2)


def check(path):
    rgb = matplotlib.image.imread(path)[:, :, :3] * 255.0
    h, w = rgb.shape[:2]
    ys, xs = np.nonzero(mask(rgb, FIT))
    if len(xs) < 200:
        return f"{len(xs)} pixels of the fit colour: no ellipse drawn"
    cx, cy = xs.mean(), ys.mean()
    r = np.hypot(xs - cx, ys - cy)
    med = np.median(r)
    if med < 0.2 * min(w, h):
        return f"the ellipse is {2 * med:.0f} px across in a {w} x {h} canvas: too small to read"
    # A ring: its pixels near one radius (an ellipse of axis ratio up to 2 stays within 40 %),
    # none in the middle, and all around the centre (every 10 degrees).
    if np.mean(np.abs(r / med - 1) < 0.4) < 0.95 or np.any(r < 0.4 * med):
        return "the fit colour is not a ring around its centre"
    bins = np.unique((np.degrees(np.arctan2(ys - cy, xs - cx)) // 10).astype(int))
    if len(bins) < 36:
        return f"the ring covers {len(bins)} of 36 10-degree sectors: not closed"
    if mask(rgb, TRAIL).sum() < 4:
        return "no live I/Q samples drawn"
    return None


failures = 0
for p in sys.argv[1:]:
    why = check(p)
    print(f"{p}: {why or 'a closed ring and live samples'}")
    failures += why is not None
sys.exit(1 if failures or not sys.argv[1:] else 0)
