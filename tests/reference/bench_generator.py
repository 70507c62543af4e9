#!/usr/bin/python3
"""An independent generator of bench recordings (issue 19), written from the physics of
DESIGN.md and the file format of docs/format.md, not from the C++ simulator (libradar/sim):
a mistake shared by the simulator and the processing cannot hide from a test on these files.

What it models (DESIGN.md section in brackets; tests/reference/README.md has the list):
- motion [§1, §2]: a sphere at rest at the release point, released at t_r, free fall with g,
  penetration from first contact (centre at surface + radius) under the seed paper's drag law
  m dv/dt = m g - gamma v^2 - kappa lam (1 - exp(-z/lam)) until v = 0 (then static friction
  holds it) or the sphere's bottom reaches the bed floor; then at rest. Vertical only.
- signal [§3]: bistatic path |p - tx| + |p - rx_k| plus (n_bed/n_air - 1) times each leg's
  length inside the bed cylinder (straight rays); phi = 2 pi path / lambda + phi0 with
  lambda = c / (n_air f); I = A cos(phi) + I0, Q = g A sin(phi + psi) + Q0, white Gaussian
  noise of sigma = A0 / sqrt(2 SNR) on each component (SNR = A^2 / (2 sigma^2) at rest);
  A = A0 |p0 - tx| |p0 - rx| / (|p - tx| |p - rx|).
- bench effects [§3, "What a real bench adds"], each off by default: DC drift (polynomial
  or random walk), an echo from a plane mirror (image target, path |p' - tx| + |p' - rx|),
  static clutter (a fixed reflector, a constant phasor at a fixed path), carrier drift (a
  frequency ramp), I/Q sampling skew (Q sampled later), crosstalk (receiver k into k + 1).

Usage: bench_generator.py OUT.h5 [--rig bundled|low4|ring5|tri3|low6] [--height 0.2] [--seed 1]
       [--snr-db 33] [--dc-drift 0.1] [--echo 0.05] ...     (--help lists all)
Writes a radar-iq v1 recording with its /truth group (docs/format.md); `radar process` reads it.
"""
import argparse
import json
import math
import os
import sys

import h5py
import numpy as np

C = 299792458.0  # m/s, DESIGN.md §2
STEEL_DENSITY = 7800.0  # kg/m^3, DESIGN.md §1
HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_DIR = os.path.dirname(os.path.dirname(HERE))


# ---------------------------------------------------------------------------------------
# Rigs: antennas, receivers' hardware, bed, drag and acquisition.

def _rig(fs, fc, duration, release, amplitude, snr_db, tx, rx, receivers, scene, drag):
    return dict(sample_rate_hz=float(fs), carrier_frequency_hz=float(fc), duration_s=float(duration),
                release_time_s=float(release), amplitude_v=float(amplitude), snr_db=float(snr_db),
                tx=np.asarray(tx, float), rx=np.asarray(rx, float), receivers=receivers,
                scene=scene, drag=drag)


def _default_scene(**over):
    scene = dict(initial_position_m=[0.0, 0.0, 0.205], bed_surface_z_m=0.0, projectile_radius_m=0.005,
                 projectile_mass_kg=-1.0, gravity_mps2=9.81, drag_length_m=0.15, refractive_index=1.0,
                 bed_radius_m=0.15, bed_depth_m=0.23, bed_refractive_index=1.0)
    scene.update(over)
    return scene


def _arc(azimuth_deg, distance, height):
    """Antennas at these azimuths [deg], horizontal distances and heights [m] about the bed's axis."""
    az, distance = np.radians(azimuth_deg), np.asarray(distance, float)
    return np.column_stack([distance * np.cos(az), distance * np.sin(az), height])


def _receivers(rows):
    """Receivers' hardware from (gain, skew_deg, dc_i, dc_q, phase0_rad) rows (DC in units of A0)."""
    return [dict(gain=g, skew_deg=s, dc_i=di, dc_q=dq, phase0_rad=p) for g, s, di, dq, p in rows]


def rig_bundled():
    """data-samples/drop_h20cm.json: only its keys are read (a scene file is data, docs/scene.md)."""
    with open(os.path.join(SOURCE_DIR, "data-samples", "drop_h20cm.json")) as f:
        s = json.load(f)
    receivers = [dict(gain=r["gain"], skew_deg=r["skew_deg"], dc_i=r["dc_i"], dc_q=r["dc_q"],
                      phase0_rad=r["phase0_rad"]) for r in s["receivers"]]
    return _rig(s["sample_rate_hz"], s["carrier_frequency_hz"], s["duration_s"], s["release_time_s"],
                s["amplitude_v"], s["snr_db"], s["geometry"]["tx"], s["geometry"]["rx"], receivers,
                _default_scene(**s["scene"]), dict(s["drag"]))


def rig_low4():
    """Four receivers on one side, low (antennas 0.3-0.8 m high, 1.3-1.8 m from the bed's axis)."""
    rx = [[1.30, 0.40, 0.78], [1.62, -0.35, 0.58], [1.78, 0.12, 0.32], [1.45, -0.10, 0.45]]
    receivers = [dict(gain=0.92, skew_deg=4.0, dc_i=0.15, dc_q=-0.22, phase0_rad=0.7),
                 dict(gain=1.08, skew_deg=-6.0, dc_i=-0.25, dc_q=0.10, phase0_rad=-1.9),
                 dict(gain=1.15, skew_deg=7.5, dc_i=0.05, dc_q=0.30, phase0_rad=2.6),
                 dict(gain=0.88, skew_deg=-3.0, dc_i=-0.12, dc_q=-0.18, phase0_rad=-0.4)]
    return _rig(200e3, 10e9, 0.4, 0.04, 0.5, 33.0, [1.50, 0.0, 0.50], rx, receivers,
                _default_scene(), dict(gamma_kg_per_m=0.006, kappa_n_per_m=3.0))


def rig_ring5():
    """Five receivers spread over 150 degrees of azimuth, 1.3-1.8 m away, 0.3-0.8 m high;
    a 24 GHz carrier and 100 kHz sampling (another wavelength and rate than the bundled rig)."""
    rx = _arc([-75.0, -40.0, 0.0, 35.0, 75.0], [1.35, 1.70, 1.50, 1.80, 1.40], [0.35, 0.75, 0.55, 0.30, 0.65])
    receivers = _receivers([(1.05, 3.0, 0.20, 0.05, 0.1), (0.90, -5.0, -0.10, 0.25, 2.2), (1.12, 6.0, 0.30, -0.15, -1.1),
                            (0.95, -2.0, -0.20, -0.30, 1.6), (1.02, 8.0, 0.10, 0.20, -2.8)])
    return _rig(100e3, 24e9, 0.4, 0.04, 0.5, 33.0, [1.55, 0.05, 0.50], rx, receivers,
                _default_scene(), dict(gamma_kg_per_m=0.006, kappa_n_per_m=3.0))


def rig_tri3():
    """Three receivers, the fewest a 3-D locate needs, over 100 degrees of azimuth, 1.3-1.8 m
    away and high (0.6-1.0 m, looking down on the bed); 24 GHz sampled at 200 kHz."""
    rx = _arc([-50.0, 10.0, 50.0], [1.30, 1.80, 1.55], [0.95, 0.60, 0.80])
    receivers = _receivers([(0.93, -4.0, 0.25, -0.05, 1.3), (1.10, 6.5, -0.15, 0.20, -0.6), (1.04, -9.0, 0.05, -0.25, 2.9)])
    return _rig(200e3, 24e9, 0.4, 0.04, 0.5, 33.0, [1.45, -0.10, 0.85], rx, receivers,
                _default_scene(), dict(gamma_kg_per_m=0.006, kappa_n_per_m=3.0))


def rig_low6():
    """Six receivers over 120 degrees of azimuth, 1.3-1.8 m away and low (0.2-0.5 m: the legs
    from inside the bed leave it through its side, at grazing angles), over a refractive bed
    of index 1.05 (declared in /scene); 10 GHz at 200 kHz."""
    rx = _arc([-60.0, -35.0, -10.0, 15.0, 40.0, 60.0], [1.30, 1.75, 1.45, 1.60, 1.80, 1.35],
              [0.20, 0.45, 0.30, 0.50, 0.25, 0.40])
    receivers = _receivers([(1.06, 2.0, -0.20, 0.15, -2.2), (0.91, -7.0, 0.30, 0.05, 0.4), (1.13, 5.0, 0.10, -0.30, 1.9),
                            (0.97, -3.5, -0.05, 0.25, -1.0), (1.09, 8.5, 0.20, 0.10, 2.7),
                            (0.89, -5.5, -0.25, -0.15, 0.0)])
    return _rig(200e3, 10e9, 0.4, 0.04, 0.5, 33.0, [1.50, 0.05, 0.35], rx, receivers,
                _default_scene(bed_refractive_index=1.05), dict(gamma_kg_per_m=0.006, kappa_n_per_m=3.0))


RIGS = {"bundled": rig_bundled, "low4": rig_low4, "ring5": rig_ring5, "tri3": rig_tri3, "low6": rig_low6}


# ---------------------------------------------------------------------------------------
# Motion (DESIGN.md §1, §2): z up; penetration depth downward from first contact.

class Drop:
    """Height z(t) and vertical velocity of the sphere's centre, for any times."""

    STEP_S = 1e-6  # RK4 step of the penetration: its error (h^4) is far below 1e-12 m

    def __init__(self, z0, z_contact, g, mass, gamma, kappa, lam, bed_depth, t_release, t_end):
        self.z0, self.zc, self.g, self.tr = z0, z_contact, g, t_release
        self.m, self.gamma, self.kappa, self.lam, self.depth = mass, gamma, kappa, lam, bed_depth
        h = max(z0 - z_contact, 0.0)
        self.fall_s = np.sqrt(2.0 * h / g)
        self.t_contact = t_release + self.fall_s
        self.impact_speed = g * self.fall_s  # = sqrt(2 g h)
        # A release below first contact starts in the bed, from rest, at its depth.
        self.depth0 = max(z_contact - z0, 0.0)
        self._penetrate(t_end)

    def accel(self, z, v):
        """Downward acceleration at depth z, downward speed v (the drag law, DESIGN.md §1)."""
        return self.g - (self.gamma * v * v + self.kappa * self.lam * (1.0 - math.exp(-z / self.lam))) / self.m

    def _penetrate(self, t_end):
        """RK4 from contact until v = 0, the floor, or the end of the recording; a table of
        (t, depth, speed) nodes for cubic Hermite interpolation."""
        h, t, z, v = self.STEP_S, self.t_contact, self.depth0, self.impact_speed
        ts, zs, vs = [t], [z], [v]
        self.t_stop = -1.0
        while t < t_end:
            k1z, k1v = v, self.accel(z, v)
            k2z, k2v = v + 0.5 * h * k1v, self.accel(z + 0.5 * h * k1z, v + 0.5 * h * k1v)
            k3z, k3v = v + 0.5 * h * k2v, self.accel(z + 0.5 * h * k2z, v + 0.5 * h * k2v)
            k4z, k4v = v + h * k3v, self.accel(z + h * k3z, v + h * k3v)
            zn = z + h / 6.0 * (k1z + 2 * k2z + 2 * k3z + k4z)
            vn = v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
            if vn <= 0.0:
                # Stopped inside this step: v falls linearly to first order, and the stop's
                # depth is the Hermite curve there (static friction then holds the sphere).
                frac = v / (v - vn)
                self.t_stop = t + frac * h
                zn = self._hermite(frac * h, h, z, v, zn, vn)
                ts.append(self.t_stop), zs.append(zn), vs.append(0.0)
                break
            if zn >= self.depth:
                frac = (self.depth - z) / (zn - z)
                self.t_stop = t + frac * h
                ts.append(self.t_stop), zs.append(self.depth), vs.append(0.0)
                break
            t, z, v = t + h, zn, vn
            ts.append(t), zs.append(z), vs.append(v)
        self.table = (np.array(ts), np.array(zs), np.array(vs))
        self.z_max = zs[-1] if self.t_stop >= 0 else -1.0

    @staticmethod
    def _hermite(s, h, z0, v0, z1, v1):
        u = s / h
        return ((2 * u**3 - 3 * u**2 + 1) * z0 + (u**3 - 2 * u**2 + u) * h * v0
                + (-2 * u**3 + 3 * u**2) * z1 + (u**3 - u**2) * h * v1)

    def height(self, t):
        """(z [m], vz [m/s], up positive) at the times t [s]."""
        t = np.asarray(t, float)
        z = np.full(t.shape, self.z0)
        vz = np.zeros(t.shape)
        fall = (t >= self.tr) & (t < self.t_contact)
        tau = t[fall] - self.tr
        z[fall] = self.z0 - 0.5 * self.g * tau**2
        vz[fall] = -self.g * tau
        tt, zz, vv = self.table
        bed = t >= self.t_contact
        tb = np.minimum(t[bed], tt[-1])
        i = np.clip(np.searchsorted(tt, tb, side="right") - 1, 0, len(tt) - 2)
        hh = tt[i + 1] - tt[i]
        depth = self._hermite(tb - tt[i], hh, zz[i], vv[i], zz[i + 1], vv[i + 1])
        u = (tb - tt[i]) / hh
        speed = ((6 * u**2 - 6 * u) * zz[i] + (3 * u**2 - 4 * u + 1) * hh * vv[i]
                 + (-6 * u**2 + 6 * u) * zz[i + 1] + (3 * u**2 - 2 * u) * hh * vv[i + 1]) / hh
        stopped = t[bed] >= tt[-1]
        depth[stopped], speed[stopped] = zz[-1], 0.0
        z[bed] = self.zc - depth
        vz[bed] = -speed
        return z, vz

    def speed_squared_at_depth(self, z):
        """The energy integral, an independent check of the integration: with u = v^2 the
        drag law is linear in u, du/dz = 2 g - beta u - 2 (kappa lam / m)(1 - exp(-z/lam)),
        beta = 2 gamma / m, solved in closed form from u(depth0) = impact speed^2."""
        beta, q, a = 2.0 * self.gamma / self.m, 2.0 * self.kappa * self.lam / self.m, 1.0 / self.lam
        s = np.asarray(z, float) - self.depth0
        e = np.exp(-beta * s)
        # u' + beta u = (2g - q) + q exp(-a (depth0 + s))
        part_const = (2.0 * self.g - q) * ((1.0 - e) / beta if beta > 0 else s)
        c = q * np.exp(-a * self.depth0)
        part_exp = c * ((np.exp(-a * s) - e) / (beta - a) if abs(beta - a) > 1e-12 else s * e)
        return self.impact_speed**2 * e + part_const + part_exp


def steel_mass(radius):
    return 4.0 / 3.0 * np.pi * radius**3 * STEEL_DENSITY


def make_drop(rig, height, t_end):
    sc, dr = rig["scene"], rig["drag"]
    z_contact = sc["bed_surface_z_m"] + sc["projectile_radius_m"]
    mass = sc["projectile_mass_kg"] if sc["projectile_mass_kg"] > 0 else steel_mass(sc["projectile_radius_m"])
    return Drop(z_contact + height, z_contact, sc["gravity_mps2"], mass, dr["gamma_kg_per_m"],
                dr["kappa_n_per_m"], sc["drag_length_m"], sc["bed_depth_m"], rig["release_time_s"], t_end)


# ---------------------------------------------------------------------------------------
# Optics (DESIGN.md §3): the bistatic path, optical in units of the air's wavelength.

def length_in_bed(p, antenna, scene):
    """Length [m] of each straight segment p[n] -> antenna inside the bed: the cylinder of
    bed_radius_m about the z axis between the surface and bed_depth_m below it (a convex
    set, so the segment's part inside is one interval of its parameter s in [0, 1])."""
    d = antenna[None, :] - p
    top, bottom = scene["bed_surface_z_m"], scene["bed_surface_z_m"] - scene["bed_depth_m"]
    lo, hi = np.zeros(len(p)), np.ones(len(p))
    dz = d[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        s1, s2 = (bottom - p[:, 2]) / dz, (top - p[:, 2]) / dz
    flat = dz == 0
    inside_z = (p[:, 2] > bottom) & (p[:, 2] < top)
    lo = np.where(flat, np.where(inside_z, 0.0, 1.0), np.maximum(lo, np.minimum(s1, s2)))
    hi = np.where(flat, hi, np.minimum(hi, np.maximum(s1, s2)))
    # radial: |p_xy + s d_xy|^2 < R^2, a quadratic a s^2 + b s + c < 0
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2.0 * (p[:, 0] * d[:, 0] + p[:, 1] * d[:, 1])
    c = p[:, 0] ** 2 + p[:, 1] ** 2 - scene["bed_radius_m"] ** 2
    disc = b * b - 4.0 * a * c
    ok = (disc > 0) & (a > 0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1, r2 = (-b - root) / (2 * a), (-b + root) / (2 * a)
    vertical = a == 0
    lo = np.where(ok, np.maximum(lo, r1), np.where(vertical & (c < 0), lo, 1.0))
    hi = np.where(ok, np.minimum(hi, r2), hi)
    return np.linalg.norm(d, axis=1) * np.clip(hi - lo, 0.0, None)


def optical_path(p, tx, rx_k, scene):
    """d_k(p) [m, in air]: each leg's geometric length, plus (n_bed/n_air - 1) times its
    length inside the bed (processing.md's convention; straight rays, no refraction)."""
    d = np.linalg.norm(p - tx, axis=1) + np.linalg.norm(p - rx_k, axis=1)
    excess = scene["bed_refractive_index"] / scene["refractive_index"] - 1.0
    if excess != 0.0:
        d = d + excess * (length_in_bed(p, tx, scene) + length_in_bed(p, rx_k, scene))
    return d


def mirror(p, plane):
    """Mirror images of the points p [n, 3] in the plane (point q, normal n)."""
    q, n = np.asarray(plane[:3], float), np.asarray(plane[3:], float)
    n = n / np.linalg.norm(n)
    return p - 2.0 * ((p - q) @ n)[:, None] * n[None, :]


# ---------------------------------------------------------------------------------------
# Bench effects (DESIGN.md §3, "What a real bench adds"): strengths relative to the rest
# amplitude A0; 0 = off. Each draws from its own random stream, so that switching one on
# changes neither the noise nor the others.

EFFECTS = dict(dc_drift=0.0, dc_drift_kind="poly", dc_drift_degree=3, echo=0.0, echo_phase_rad=np.pi,
               echo_plane=(-0.6, 0.0, 0.0, 1.0, 0.0, 0.0), clutter=0.0, clutter_path_m=3.0,
               carrier_drift_ppm=0.0, iq_skew=0.0, crosstalk=0.0)
STREAM = dict(noise=0, dc_drift=1, clutter=2)


def dc_drift(effects, t, n_receivers, amplitude, seed):
    """[N, R, 2] volts: each receiver's I and Q offsets move from their start by at most
    dc_drift * A0 over the recording, as a polynomial in t/T (degree dc_drift_degree, random
    coefficients) or a random walk (Gaussian steps, one per sample)."""
    out = np.zeros((len(t), n_receivers, 2))
    if effects["dc_drift"] == 0.0:
        return out
    rng = np.random.default_rng([seed, STREAM["dc_drift"]])
    if effects["dc_drift_kind"] == "poly":
        tau = t / t[-1]
        powers = tau[:, None] ** np.arange(1, effects["dc_drift_degree"] + 1)[None, :]
        for k in range(n_receivers):
            for c in range(2):
                out[:, k, c] = powers @ rng.standard_normal(effects["dc_drift_degree"])
    else:
        out = np.cumsum(rng.standard_normal(out.shape), axis=0)
        out -= out[0]
    peak = np.max(np.abs(out), axis=0)
    return out / np.where(peak > 0, peak, 1.0) * effects["dc_drift"] * amplitude


def carrier_hz(rig, effects, t):
    """The oscillator's frequency: a linear ramp of carrier_drift_ppm over the recording."""
    return rig["carrier_frequency_hz"] * (1.0 + 1e-6 * effects["carrier_drift_ppm"] * t / rig["duration_s"])


def phasors(rig, effects, drop, t, seed):
    """[N, R] complex: what each receiver's mixer sees at the times t, before its IQ
    imbalance — the sphere, its echo, static clutter, then crosstalk. Also the optical
    paths [N, R] and the positions [N, 3]."""
    sc, tx, rx = rig["scene"], rig["tx"], rig["rx"]
    z, _ = drop.height(t)
    p0 = np.asarray(sc["initial_position_m"], float)
    p = np.column_stack([np.full(len(t), p0[0]), np.full(len(t), p0[1]), z])
    k_wave = 2.0 * np.pi * sc["refractive_index"] * carrier_hz(rig, effects, t) / C  # 2 pi / lambda
    a0 = rig["amplitude_v"]
    image, image0 = mirror(p, effects["echo_plane"]), mirror(p0[None, :], effects["echo_plane"])[0]
    rng = np.random.default_rng([seed, STREAM["clutter"]])
    clutter_phase = rng.uniform(-np.pi, np.pi, len(rx))
    s = np.empty((len(t), len(rx)), complex)
    paths = np.empty((len(t), len(rx)))
    for k, rec in enumerate(rig["receivers"]):
        paths[:, k] = optical_path(p, tx, rx[k], sc)
        r0 = np.linalg.norm(p0 - tx) * np.linalg.norm(p0 - rx[k])
        amp = a0 * r0 / (np.linalg.norm(p - tx, axis=1) * np.linalg.norm(p - rx[k], axis=1))
        s[:, k] = amp * np.exp(1j * (k_wave * paths[:, k] + rec["phase0_rad"]))
        if effects["echo"] > 0.0:
            # The image target (DESIGN.md §3): both legs through the mirror, in air.
            ri0 = np.linalg.norm(image0 - tx) * np.linalg.norm(image0 - rx[k])
            ri = np.linalg.norm(image - tx, axis=1) * np.linalg.norm(image - rx[k], axis=1)
            d_echo = np.linalg.norm(image - tx, axis=1) + np.linalg.norm(image - rx[k], axis=1)
            s[:, k] += (effects["echo"] * a0 * ri0 / ri
                        * np.exp(1j * (k_wave * d_echo + rec["phase0_rad"] + effects["echo_phase_rad"])))
        if effects["clutter"] > 0.0:
            # A fixed reflector: constant while the carrier is, rotating as it drifts.
            s[:, k] += effects["clutter"] * a0 * np.exp(1j * (k_wave * effects["clutter_path_m"] + clutter_phase[k]))
    if effects["crosstalk"] > 0.0:
        s = s + effects["crosstalk"] * np.roll(s, 1, axis=1)  # receiver k leaks into k + 1 (cyclic)
    return s, paths, p


def synthesize(rig, effects, drop, seed):
    """The recording's I/Q [N, R, 2] in volts (float64), the truth paths [N, R], positions."""
    fs, a0 = rig["sample_rate_hz"], rig["amplitude_v"]
    n = int(round(rig["duration_s"] * fs))
    t = np.arange(n) / fs
    s_i, paths, p = phasors(rig, effects, drop, t, seed)
    # I/Q sampling skew: Q is sampled iq_skew sample periods after I.
    s_q = s_i if effects["iq_skew"] == 0.0 else phasors(rig, effects, drop, t + effects["iq_skew"] / fs, seed)[0]
    R = len(rig["rx"])
    iq = np.empty((n, R, 2))
    for k, rec in enumerate(rig["receivers"]):
        psi = np.radians(rec["skew_deg"])
        iq[:, k, 0] = s_i[:, k].real + rec["dc_i"] * a0
        iq[:, k, 1] = rec["gain"] * (s_q[:, k] * np.exp(1j * psi)).imag + rec["dc_q"] * a0
    iq += dc_drift(effects, t, R, a0, seed)
    sigma = a0 / np.sqrt(2.0 * 10.0 ** (rig["snr_db"] / 10.0))  # SNR = A^2 / (2 sigma^2)
    iq += sigma * np.random.default_rng([seed, STREAM["noise"]]).standard_normal(iq.shape)
    return t, iq, paths, p


# ---------------------------------------------------------------------------------------
# The file (docs/format.md, "Recording: radar-iq, version 1").

def write_recording(path, rig, effects, drop, seed, t, iq, paths, p, decimation, int16, provenance):
    tmp = os.path.join(os.path.dirname(os.path.abspath(path)), f".{os.path.basename(path)}.tmp-{os.getpid()}")
    sc, R = rig["scene"], len(rig["rx"])
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = "radar-iq"
            f.attrs["format_version"] = 1
            f.attrs["sample_rate_hz"] = rig["sample_rate_hz"]
            f.attrs["carrier_frequency_hz"] = rig["carrier_frequency_hz"]
            f.attrs["start_time"] = "2026-01-01T00:00:00Z"
            f.attrs["description"] = f"bench_generator.py: rig {provenance['rig']}, height {provenance['height_m']} m"
            f.attrs["command_line"] = provenance["command_line"]
            f.attrs["options"] = json.dumps(provenance)
            chunks = (min(4096, len(t)), R, 2)
            if int16:
                scale = np.max(np.abs(iq)) / 30000.0
                counts = np.clip(np.round(iq / scale), -32768, 32767).astype("<i2")
                d = f.create_dataset("iq", data=counts, chunks=chunks, maxshape=(None, R, 2))
                d.attrs["scale"] = scale
            else:
                f.create_dataset("iq", data=iq.astype(np.float32), chunks=chunks, maxshape=(None, R, 2))
            f["geometry/tx"] = rig["tx"]
            f["geometry/rx"] = rig["rx"]
            scene = f.create_group("scene")
            for key in ("bed_surface_z_m", "projectile_radius_m", "gravity_mps2", "drag_length_m",
                        "refractive_index", "bed_radius_m", "bed_depth_m", "bed_refractive_index"):
                scene.attrs[key] = float(sc[key])
            scene.attrs["initial_position_m"] = np.asarray(sc["initial_position_m"], float)
            if sc["projectile_mass_kg"] > 0:
                scene.attrs["projectile_mass_kg"] = float(sc["projectile_mass_kg"])
            write_truth(f.create_group("truth"), rig, drop, t, paths, p, decimation, provenance)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write_truth(g, rig, drop, t, paths, p, decimation, provenance):
    """/truth (docs/format.md): every decimation-th sample, the events and the receivers."""
    sel = slice(None, None, decimation)
    _, vz = drop.height(t[sel])
    g["time_s"] = t[sel]
    g["position_m"] = p[sel]
    g["velocity_mps"] = np.column_stack([np.zeros_like(vz), np.zeros_like(vz), vz])
    g["path_m"] = paths[sel]
    rec = rig["receivers"]
    g["gain"] = [r["gain"] for r in rec]
    g["skew_rad"] = np.radians([r["skew_deg"] for r in rec])
    g["dc_i_v"] = [r["dc_i"] * rig["amplitude_v"] for r in rec]
    g["dc_q_v"] = [r["dc_q"] * rig["amplitude_v"] for r in rec]
    g["amplitude_v"] = np.full(len(rec), rig["amplitude_v"])
    g["snr_db"] = np.full(len(rec), rig["snr_db"])
    g["phase0_rad"] = [r["phase0_rad"] for r in rec]
    g["tx_m"], g["rx_m"] = rig["tx"], rig["rx"]
    end = t[-1]
    g.attrs["release_time_s"] = rig["release_time_s"]
    g.attrs["contact_time_s"] = drop.t_contact if drop.t_contact <= end else -1.0
    g.attrs["stop_time_s"] = drop.t_stop if 0 <= drop.t_stop <= end else -1.0
    g.attrs["impact_speed_mps"] = drop.impact_speed
    g.attrs["z_max_m"] = drop.z_max
    g.attrs["gamma_kg_per_m"] = rig["drag"]["gamma_kg_per_m"]
    g.attrs["kappa_n_per_m"] = rig["drag"]["kappa_n_per_m"]
    g.attrs["generator"] = json.dumps(provenance)


# ---------------------------------------------------------------------------------------

def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("output", help="the radar-iq recording to write (HDF5)")
    ap.add_argument("--rig", choices=sorted(RIGS), default="bundled", help="antennas, receivers, rate, carrier")
    ap.add_argument("--height", type=float, default=0.2, help="fall to first contact [m], >= 0 (default 0.2)")
    ap.add_argument("--seed", type=int, default=1, help="random seed, >= 0 (default 1)")
    ap.add_argument("--snr-db", type=float, help="per-sample SNR at rest A^2/(2 sigma^2) [dB] (default: the rig's, 33)")
    ap.add_argument("--duration", type=float, help="recording length [s] (default: the rig's, 0.4)")
    ap.add_argument("--release-time", type=float, help="release [s] (default: the rig's, 0.04)")
    ap.add_argument("--bed-index", type=float,
                    help="the beads' refractive index, modelled and declared (default: the rig's, 1; low6 1.05)")
    ap.add_argument("--dc-drift", type=float, default=0.0, help="DC offsets' peak drift, fraction of A0 (0.1 = 10 %%)")
    ap.add_argument("--dc-drift-kind", choices=("poly", "walk"), default="poly", help="polynomial in t or random walk")
    ap.add_argument("--dc-drift-degree", type=int, default=3, help="degree of the polynomial drift, 1-10 (default 3)")
    ap.add_argument("--echo", type=float, default=0.0, help="echo's amplitude at rest, fraction of A0")
    ap.add_argument("--echo-phase", type=float, default=np.pi, help="echo's extra phase [rad] (default pi: metal)")
    ap.add_argument("--echo-plane", default="-0.6,0,0,1,0,0",
                    help="mirror plane: point x,y,z and normal nx,ny,nz [m] (default: a wall at x = -0.6 m)")
    ap.add_argument("--clutter", type=float, default=0.0, help="static clutter's amplitude, fraction of A0")
    ap.add_argument("--clutter-path", type=float, default=3.0, help="static reflector's bistatic path [m]")
    ap.add_argument("--carrier-drift-ppm", type=float, default=0.0, help="carrier ramp over the recording [ppm]")
    ap.add_argument("--iq-skew", type=float, default=0.0, help="Q sampled this fraction of a sample after I")
    ap.add_argument("--crosstalk", type=float, default=0.0, help="fraction of receiver k's signal in k + 1")
    ap.add_argument("--int16", action="store_true", help="store int16 counts with a scale (default float32)")
    ap.add_argument("--truth-decimation", type=int, default=20, help="/truth keeps every k-th sample (default 20)")
    ap.add_argument("-f", "--force", action="store_true", help="overwrite an existing output")
    return ap.parse_args(argv)


def configure(a):
    """The rig and effects from the arguments; a ValueError names the bad option."""
    rig = RIGS[a.rig]()
    for key, value in (("snr_db", a.snr_db), ("duration_s", a.duration), ("release_time_s", a.release_time)):
        if value is not None:
            rig[key] = float(value)
    if a.bed_index is not None:
        rig["scene"]["bed_refractive_index"] = a.bed_index
    effects = dict(EFFECTS, dc_drift=a.dc_drift, dc_drift_kind=a.dc_drift_kind, dc_drift_degree=a.dc_drift_degree,
                   echo=a.echo, echo_phase_rad=a.echo_phase, clutter=a.clutter, clutter_path_m=a.clutter_path,
                   carrier_drift_ppm=a.carrier_drift_ppm, iq_skew=a.iq_skew, crosstalk=a.crosstalk)
    try:
        effects["echo_plane"] = tuple(float(v) for v in a.echo_plane.split(","))
    except ValueError:
        raise ValueError(f"--echo-plane = {a.echo_plane}: must be 6 numbers x,y,z,nx,ny,nz")
    checks = [("--height", a.height, a.height >= 0 and np.isfinite(a.height), ">= 0 m"),
              ("--seed", a.seed, a.seed >= 0, ">= 0"),
              ("--snr-db", rig["snr_db"], -30 <= rig["snr_db"] <= 400, "in [-30, 400] dB"),
              ("--duration", rig["duration_s"], 0 < rig["duration_s"] <= 60, "in (0, 60] s"),
              ("--release-time", rig["release_time_s"], 0 <= rig["release_time_s"] < rig["duration_s"], "in [0, duration)"),
              ("--bed-index", rig["scene"]["bed_refractive_index"], 1 <= rig["scene"]["bed_refractive_index"] <= 2, "in [1, 2]"),
              ("--dc-drift-degree", a.dc_drift_degree, 1 <= a.dc_drift_degree <= 10, "in [1, 10]"),
              ("--echo-plane", a.echo_plane, len(effects["echo_plane"]) == 6
               and np.linalg.norm(effects["echo_plane"][3:]) > 0, "6 numbers with a non-zero normal"),
              ("--iq-skew", a.iq_skew, 0 <= a.iq_skew <= 1, "in [0, 1] samples"),
              ("--truth-decimation", a.truth_decimation, a.truth_decimation >= 1, ">= 1")]
    checks += [(f"--{name.replace('_', '-')}", a_val, 0 <= a_val <= 1, "in [0, 1]") for name, a_val in
               (("dc_drift", a.dc_drift), ("echo", a.echo), ("clutter", a.clutter), ("crosstalk", a.crosstalk))]
    checks.append(("--carrier-drift-ppm", a.carrier_drift_ppm, abs(a.carrier_drift_ppm) <= 1000, "in [-1000, 1000] ppm"))
    for option, value, ok, rule in checks:
        if not ok:
            raise ValueError(f"{option} = {value}: must be {rule}")
    sc = rig["scene"]
    p0 = list(sc["initial_position_m"])
    p0[2] = sc["bed_surface_z_m"] + sc["projectile_radius_m"] + a.height
    sc["initial_position_m"] = p0
    return rig, effects


def main(argv):
    a = parse_args(argv)
    try:
        rig, effects = configure(a)
        if os.path.exists(a.output) and not a.force:
            raise ValueError(f"{a.output}: exists (use --force)")
        n = int(round(rig["duration_s"] * rig["sample_rate_hz"]))
        drop = make_drop(rig, a.height, (n - 1) / rig["sample_rate_hz"])
        if drop.t_contact > rig["duration_s"]:
            raise ValueError(f"--height = {a.height}: first contact at {drop.t_contact:.4f} s, after the recording ends "
                             f"(--duration {rig['duration_s']} s)")
    except ValueError as e:
        print(f"bench_generator.py: error: {e}", file=sys.stderr)
        return 2
    t, iq, paths, p = synthesize(rig, effects, drop, a.seed)
    provenance = dict(generator="tests/reference/bench_generator.py", rig=a.rig, height_m=a.height, seed=a.seed,
                      snr_db=rig["snr_db"], effects={k: (list(v) if isinstance(v, tuple) else v) for k, v in effects.items()},
                      command_line=" ".join(["bench_generator.py"] + list(argv)))
    write_recording(a.output, rig, effects, drop, a.seed, t, iq, paths, p, a.truth_decimation, a.int16, provenance)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
