#!/usr/bin/python3
"""Synthetic LIGGGHTS-like dumps with a known answer, for tests/cli/dem_analyses.sh (the C++
tests in tests/libradar/dem/ use the same scenes):

    dem_synth.py collapse DIR   frames every 2.5 ms of a void whose neck closes as
                                h = A (0.05 - t)^0.42 at z = 35 mm (one file per frame)
    dem_synth.py pressure DIR   a sphere (type 2, D = 10 mm) falling at 1 m/s, the beads ahead
                                of it Maxwellian with T decaying as exp(-d / 4 mm) (one file)

Beads of radius 1.5 mm, 92 kg/m^3, one at random in each cell of a 2.85 mm lattice; LIGGGHTS'
columns, no ITEM: TIME (step 1e-6 s)."""
import os
import sys

import numpy as np

R, CELL, RHO = 1.5e-3, 2.85e-3, 92.0


def packing(rng, half_cells, height_cells):
    i, j, k = np.meshgrid(np.arange(2 * half_cells), np.arange(2 * half_cells), np.arange(height_cells), indexing="ij")
    cells = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1).astype(float)
    p = (cells + rng.random(cells.shape)) * CELL
    p[:, :2] -= half_cells * CELL
    return p


def frame(step, pos, vel, types, radius):
    n = len(pos)
    head = (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n"
            f"-0.04 0.04\n-0.04 0.04\n0 0.08\nITEM: ATOMS id type x y z vx vy vz radius mass\n")
    mass = np.where(types == 2, 4e-3, RHO * 4 / 3 * np.pi * radius ** 3)
    cols = np.column_stack([np.arange(1, n + 1), types, pos, vel, radius, mass])
    body = "\n".join(" ".join(f"{v:.9g}" for v in row) for row in cols)
    return head + body + "\n"


def collapse(out):
    a, tc, zc = 12e-3 / 0.05 ** 0.42, 0.05, 0.035
    for n in range(22):
        t = 2.5e-3 * n
        rng = np.random.default_rng(100 + n)
        p = packing(rng, 11, 22)
        h = a * (tc - t) ** 0.42 if t < tc else 0.0
        void = np.minimum(22e-3, h + 0.4 * np.maximum(0, np.abs(p[:, 2] - zc) - 8e-3))
        void[p[:, 2] < zc - 25e-3] = 0
        p = p[np.hypot(p[:, 0], p[:, 1]) >= void]
        step = int(round(t / 1e-6))
        with open(os.path.join(out, f"dump.{step}.txt"), "w") as f:
            f.write(frame(step, p, np.zeros_like(p), np.ones(len(p), int), np.full(len(p), R)))


def pressure(out):
    d, xi, t0 = 10e-3, 4e-3, 0.05
    rng = np.random.default_rng(7)
    text = []
    for n in range(11):
        t = 2e-3 * n
        zi = 0.05 - t
        p = packing(rng, 11, 22)
        p = p[np.linalg.norm(p - [0, 0, zi], axis=1) >= d / 2 + R]
        front = zi - d / 2
        temp = np.where(p[:, 2] < front, t0 * np.exp(-(front - p[:, 2]) / xi), t0)
        v = rng.normal(size=p.shape) * np.sqrt(temp)[:, None]
        pos, vel = np.vstack([p, [0, 0, zi]]), np.vstack([v, [0, 0, -1]])
        types = np.r_[np.ones(len(p), int), 2]
        text.append(frame(int(round(t / 1e-6)), pos, vel, types, np.r_[np.full(len(p), R), d / 2]))
    with open(os.path.join(out, "dump.sphere.txt"), "w") as f:
        f.write("".join(text))


if __name__ == "__main__":
    {"collapse": collapse, "pressure": pressure}[sys.argv[1]](sys.argv[2])
