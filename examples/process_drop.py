#!/usr/bin/python3
"""A worked example of the Python module: process a recording, look at what each stage did,
and draw the drop. Run from the checkout after the build:

    PYTHONPATH=build/python /usr/bin/python3 examples/process_drop.py data-samples/drop_h20cm.h5 drop.png
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import radar

recording, figure = sys.argv[1], sys.argv[2]

# The whole pipeline, with its options as keywords (here the accurate mode, g fitted too).
try:
    result = radar.process(recording, mode="accurate", free_g=True)
except radar.Error as e:  # DataError, ConfigError or ProcessingError, as the command line says
    sys.exit(f"{recording}: {e}")
impact = result["impact"]
print(f"impact speed {impact['speed_mps']:.5f} +- {impact['speed_sigma_mps']:.1g} m/s "
      f"at t = {impact['time_s']:.5f} s ({impact['method']})")
print(f"g from the fall: {impact['fitted_gravity_mps2']:.4f} +- {impact['fitted_gravity_sigma_mps2']:.1g} m/s^2")
print(f"Cramer-Rao bound on the speed: {result['crb_speed_sigma_mps']:.2g} m/s")
for k, c in enumerate(result["iq"]):
    print(f"receiver {k}: gain {c['gain']:.4f} +- {c['gain_sigma']:.1g}, "
          f"skew {np.degrees(c['skew_rad']):.3f} deg, arc {c['arc_turns']:.1f} turns")
for d in result["diagnostics"]:
    print("note:", d)

# One receiver's raw and corrected I/Q, the stages called one by one.
rec = radar.read_recording(recording)
i, q = rec["iq"][:, 0, 0], rec["iq"][:, 0, 1]
fit = radar.fit_iq(i[::20], q[::20])
z = radar.correct_iq(i, q, fit["correction"])

fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
a.plot(i[::10], q[::10], ",", label="raw")
a.plot(z.real[::10], z.imag[::10], ",", label="corrected")
a.set(xlabel="I [V]", ylabel="Q [V]", title="receiver 0", aspect="equal")
a.legend(markerscale=20)
b.plot(result["time_s"], 1e3 * result["position_m"][:, 2], label="z(t)")
if rec["truth"]:
    b.plot(rec["truth"]["time_s"], 1e3 * rec["truth"]["position_m"][:, 2], "--", label="truth")
b.axvline(impact["time_s"], color="k", lw=0.5)
b.set(xlabel="t [s]", ylabel="height [mm]", title=f"impact {impact['speed_mps']:.4f} m/s")
b.legend()
fig.tight_layout()
fig.savefig(figure, dpi=120)
print("figure:", figure)
