#!/usr/bin/python3
"""A DEM-like intruder trajectory for the CLI tests: the drag law integrated (RK4, 10 us) for
the scene's steel sphere (r = 5 mm) and lambda = 0.15 m, from 10 ms before contact, sampled
at 10 kHz as `time [ms],depth [mm]`.

usage: drag_law_csv.py GAMMA_KG_PER_M KAPPA_N_PER_M IMPACT_SPEED_MPS > trajectory.csv
"""
import math
import sys

gamma, kappa, v0 = (float(a) for a in sys.argv[1:4])
m, g, lam, h = 7800 * 4 / 3 * math.pi * 0.005 ** 3, 9.81, 0.15, 1e-5


def acc(z, v):
    return g - gamma / m * v * v - kappa / m * lam * (1 - math.exp(-z / lam))


print("time [ms],depth [mm]")
t, z, v = -0.01, -(v0 * 0.01 - 0.5 * g * 0.01 ** 2), v0 - g * 0.01
for i in range(20000):
    if i % 10 == 0:
        print(f"{1e3 * t:.3f},{1e3 * z:.6f}")
    if t < 0:
        z, v = z + v * h + 0.5 * g * h * h, v + g * h
    elif v > 0:
        k1 = (v, acc(z, v))
        k2 = (v + h / 2 * k1[1], acc(z + h / 2 * k1[0], v + h / 2 * k1[1]))
        k3 = (v + h / 2 * k2[1], acc(z + h / 2 * k2[0], v + h / 2 * k2[1]))
        k4 = (v + h * k3[1], acc(z + h * k3[0], v + h * k3[1]))
        z += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = max(0.0, v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))
    t += h
