"""A straightforward numpy/scipy pipeline on a radar-iq v1 recording: the reference that
`radar bench` times `radar process --mode fast` against (docs/benchmarks.md).

Direct ellipse fit per receiver (Fitzgibbon/Halir-Flusser by numpy's eig), correction,
np.arctan2 + np.unwrap, absolute paths from the rest, Savitzky-Golay smoothing (scipy), a
vectorised 3-D Gauss-Newton per sample, and a free-fall parabola with g known before contact.

Usage: numpy_pipeline.py RECORDING.h5   -> prints the impact speed [m/s]
"""
import sys

import h5py
import numpy as np
from scipy.signal import savgol_filter

C = 299792458.0


def fit_ellipse(x, y):
    """Halir-Flusser direct least-squares ellipse: conic coefficients a..f."""
    mx, my, s = x.mean(), y.mean(), max(x.std(), y.std())
    x, y = (x - mx) / s, (y - my) / s
    D1 = np.column_stack([x * x, x * y, y * y])
    D2 = np.column_stack([x, y, np.ones_like(x)])
    S1, S2, S3 = D1.T @ D1, D1.T @ D2, D2.T @ D2
    T = -np.linalg.solve(S3, S2.T)
    M = S1 + S2 @ T
    M = np.array([M[2] / 2, -M[1], M[0] / 2])
    w, v = np.linalg.eig(M)
    cond = 4 * v[0] * v[2] - v[1] ** 2
    a1 = v[:, cond > 0][:, 0].real
    a, b, c, d, e, f = np.concatenate([a1, T @ a1])
    # back to the unscaled frame: x' = (x - mx) / s
    A, B, Cc = a / s**2, b / s**2, c / s**2
    D = d / s - 2 * A * mx - B * my
    E = e / s - 2 * Cc * my - B * mx
    F = f + A * mx**2 + B * mx * my + Cc * my**2 - d * mx / s - e * my / s
    return A, B, Cc, D, E, F


def correction(conic):
    """I0, Q0, gain, skew of I = A cos p + I0, Q = g A sin(p + psi) + Q0 from the conic."""
    A, B, Cc, D, E, F = conic
    den = B * B - 4 * A * Cc
    i0 = (2 * Cc * D - B * E) / den
    q0 = (2 * A * E - B * D) / den
    # (I', Q') quadratic form: A I'^2 + B I'Q' + C Q'^2 = const; with Q' = g(sin p cos psi + cos p sin psi)
    g = np.sqrt(A / Cc)
    psi = np.arcsin(np.clip(-B / (2 * np.sqrt(A * Cc)), -1, 1))
    return i0, q0, g, psi


def main(path):
    f = h5py.File(path, "r")
    iq = f["iq"][...].astype(np.float64)
    if "scale" in f["iq"].attrs:
        iq *= f["iq"].attrs["scale"]
    fs = float(f.attrs["sample_rate_hz"])
    lam = C / float(f.attrs["carrier_frequency_hz"])
    tx = f["geometry/tx"][...]
    rx = f["geometry/rx"][...]
    sc = f["scene"].attrs
    p0 = np.asarray(sc["initial_position_m"], dtype=float)
    zc = float(sc["bed_surface_z_m"]) + float(sc["projectile_radius_m"])
    n, R, _ = iq.shape
    t = np.arange(n) / fs
    nref = int(0.02 * fs)  # the first 20 ms are at rest
    paths = np.empty((n, R))
    for k in range(R):
        i, q = iq[:, k, 0], iq[:, k, 1]
        sel = slice(None, None, 10)
        i0, q0, g, psi = correction(fit_ellipse(i[sel], q[sel]))
        ic = i - i0
        qc = ((q - q0) / g - ic * np.sin(psi)) / np.cos(psi)
        ph = np.unwrap(np.arctan2(qc, ic))
        d0 = np.linalg.norm(p0 - tx) + np.linalg.norm(p0 - rx[k])
        paths[:, k] = d0 + lam / (2 * np.pi) * (ph - ph[:nref].mean())
    paths = savgol_filter(paths, 401, 2, axis=0)
    p = np.tile(p0, (n, 1))
    for _ in range(6):  # Gauss-Newton on every sample at once
        ut = p - tx
        rt = np.linalg.norm(ut, axis=1)
        H = np.empty((n, R, 3))
        model = np.empty((n, R))
        for k in range(R):
            ur = p - rx[k]
            rr = np.linalg.norm(ur, axis=1)
            H[:, k] = ut / rt[:, None] + ur / rr[:, None]
            model[:, k] = rt + rr
        r = paths - model
        step = np.linalg.solve(np.einsum("nki,nkj->nij", H, H), np.einsum("nki,nk->ni", H, r)[..., None])[..., 0]
        p += step
    z = p[:, 2]
    ic = np.argmax(z <= zc)
    moving = np.argmax(np.abs(z - p0[2]) > 1e-4)
    w = slice(moving + int(0.002 * fs), ic - int(0.002 * fs))
    tau = t[w] - t[ic]
    coef = np.polyfit(tau, z[w] + 0.5 * 9.81 * tau**2, 1)
    v0, z0 = coef
    speed = np.sqrt(v0 * v0 + 2 * 9.81 * (z0 - zc))
    print(f"{speed:.6f}")


if __name__ == "__main__":
    main(sys.argv[1])
