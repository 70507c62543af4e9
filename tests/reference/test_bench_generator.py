#!/usr/bin/python3
"""reference: the independent numpy generator (issue 19). Recordings written from the physics
of DESIGN.md by tests/reference/bench_generator.py, not by the C++ simulator, go through
`radar process` (fast and accurate) and must give the generator's truth: this guards the
file format and the physics conventions (signs, units, the path and phase, the bed's optics)
independently of libradar/sim.

Usage: test_bench_generator.py RADAR_BINARY SOURCE_DIR   (ctest passes both)
"""
import os
import subprocess
import sys
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_generator as bg  # noqa: E402
import scoring  # noqa: E402

RADAR, SOURCE = (sys.argv[1], sys.argv[2]) if len(sys.argv) > 2 else (os.environ.get("RADAR_BINARY"), bg.SOURCE_DIR)

# The targets on nominal recordings: the impact speed within 0.05 %, the heights within
# 0.2 mm RMS over the fall; and the speed and the heights within 3 reported sigmas (a
# two-sided 99.7 % band if the sigma covered the error; the heights of one run share their
# systematic part, so their pulls' RMS is held to the same 3). Measured over the three rigs, 2
# and 20 cm, two seeds, fast and accurate (24 runs): speed pulls' RMS 1.05, 96 % within 2, all
# within 3; the heights' pull RMS of a run 0.75-1.6 (docs/processing.md, "Uncertainty"); tri3
# and low6 at seed 7 (8 runs): speed pulls -2.4 to 1.7, heights' 0.73-1.18 (coverage.py has
# the statistics over hundreds of runs).
SPEED_REL_TARGET = 5e-4
RMSE_TARGET_M = 2e-4
PULL_LIMIT = 3.0


def generate(path, *args):
    done = subprocess.run([sys.executable, scoring.generator(SOURCE), path, "--force", *args],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"bench_generator.py {' '.join(args)}: {done.stderr.strip()}")


class Generator(unittest.TestCase):
    """The generator itself, checked where it can be without the toolkit."""

    def test_penetration_obeys_the_energy_integral(self):
        # v^2 along the RK4 table against the drag law's closed-form v^2(z) (Drop's docstring):
        # RK4's global error at a 1 us step is ~h^4 |d^5 z/dt^5| t, below 1e-12 m^2/s^2 here;
        # 1e-9 leaves room for rounding over 7e4 steps (each ~1e-16 relative).
        for height in (0.0, 0.02, 0.2):
            drop = bg.make_drop(bg.rig_low4(), height, 0.6)
            _, z, v = drop.table
            np.testing.assert_allclose(v**2, drop.speed_squared_at_depth(z), rtol=0, atol=1e-9)
            self.assertGreater(drop.t_stop, drop.t_contact)

    def test_bed_length_of_a_vertical_and_a_slanted_leg(self):
        scene = bg.rig_bundled()["scene"]
        p = np.array([[0.0, 0.0, -0.05], [0.0, 0.0, 0.1]])
        # straight up from 5 cm deep: 5 cm in the bed; from above the bed: none
        np.testing.assert_allclose(bg.length_in_bed(p, np.array([0.0, 0.0, 1.0]), scene), [0.05, 0.0], atol=1e-15)
        # along +x at 5 cm deep: from the axis to the wall, the bed's radius
        np.testing.assert_allclose(bg.length_in_bed(p[:1], np.array([1.0, 0.0, -0.05]), scene), [0.15], atol=1e-15)
        # slanted at 45 degrees from 5 cm deep: out through the surface after 5 sqrt(2) cm
        np.testing.assert_allclose(bg.length_in_bed(p[:1], np.array([1.0, 0.0, 0.95]), scene), [0.05 * np.sqrt(2)],
                                   atol=1e-15)

    def test_the_bundled_sample_is_the_generators_signal_plus_its_noise(self):
        # The C++ simulator wrote data-samples/drop_h20cm.h5 from the same scene: what is left
        # after subtracting this generator's noise-free signal must be white noise of the
        # scene's sigma, with zero mean. Its estimated sigma scatters by sigma / sqrt(2 N)
        # (0.25 % for N = 8e4): 2 % is 8 of those; the mean scatters by sigma / sqrt(N):
        # 5 of those. A wrong sign of phase, skew or gain leaves residuals of the amplitude.
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "clean.h5")
            generate(path, "--rig", "bundled", "--height", "0.2", "--snr-db", "400")
            with h5py.File(path, "r") as f, h5py.File(os.path.join(SOURCE, "data-samples", "drop_h20cm.h5"), "r") as s:
                residual = s["iq"][()].astype(float) - f["iq"][()].astype(float)
                for key in ("contact_time_s", "stop_time_s", "impact_speed_mps", "z_max_m"):
                    self.assertAlmostEqual(f["truth"].attrs[key], s["truth"].attrs[key], delta=1e-9, msg=key)
        rig = bg.rig_bundled()
        sigma = rig["amplitude_v"] / np.sqrt(2 * 10 ** (rig["snr_db"] / 10))
        n = residual.shape[0]
        np.testing.assert_allclose(residual.std(axis=0), sigma, rtol=0.02)
        self.assertLess(np.max(np.abs(residual.mean(axis=0))), 5 * sigma / np.sqrt(n))


@unittest.skipUnless(RADAR, "needs RADAR_BINARY (argument 1)")
class Process(unittest.TestCase):
    """`radar process` on nominal recordings of every rig: the truth within the targets."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def check(self, name, generator_args, modes=("fast", "accurate")):
        recording = os.path.join(self.tmp.name, name + ".h5")
        generate(recording, *generator_args)
        for mode in modes:
            with self.subTest(recording=name, mode=mode):
                result = os.path.join(self.tmp.name, f"{name}-{mode}-result.h5")
                code, stderr = scoring.run_process(RADAR, recording, result, mode)
                self.assertEqual(code, 0, stderr)
                s = scoring.score(recording, result)
                what = (f"{name} {mode}: speed error {s['speed_error_rel']:.2e} (pull {s['pull']:.2f}, heights' "
                        f"{s['height_pull_rms']:.2f}), "
                        f"fall RMSE {s['rmse_fall'] * 1e3:.4f} mm, motion RMSE {s['rmse_motion'] * 1e3:.4f} mm, "
                        f"warnings {s['diagnostics']}")
                print(what, file=sys.stderr)
                self.assertEqual(s["found"], 1, what)
                self.assertLess(abs(s["speed_error_rel"]), SPEED_REL_TARGET, what)
                self.assertLess(abs(s["pull"]), PULL_LIMIT, what)
                self.assertLess(s["height_pull_rms"], PULL_LIMIT, what + f", heights' pull RMS {s['height_pull_rms']:.2f}")
                self.assertLess(s["rmse_fall"], RMSE_TARGET_M, what)
                self.assertLess(s["rmse_motion"], RMSE_TARGET_M, what)  # the penetration too

    def test_every_rig_at_2_and_20_cm(self):
        for rig in ("bundled", "low4", "ring5", "tri3", "low6"):
            for height in ("0.02", "0.2"):
                self.check(f"{rig}-{height}", ["--rig", rig, "--height", height, "--seed", "7"])

    def test_a_bed_of_index_1_03(self):
        # The bed's optics (each leg's excess inside the cylinder) as the generator models them.
        # Declared as 1.0 instead, the same file gives 1.05 mm RMS over the motion (3.1 mm at
        # the bottom): five times the target.
        self.check("bundled-bed", ["--rig", "bundled", "--height", "0.2", "--seed", "9", "--bed-index", "1.03"],
                   modes=("fast",))

    def test_int16_counts(self):
        self.check("bundled-int16", ["--rig", "bundled", "--height", "0.15", "--seed", "8", "--int16"], modes=("fast",))


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
