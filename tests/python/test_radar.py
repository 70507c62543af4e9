#!/usr/bin/python3
"""The Python module `radar` under Debian's interpreter: the same numbers and the same errors
as the command line, and each stage with known truth. Run by ctest with PYTHONPATH set to
the module's build folder, RADAR_BINARY and RADAR_SOURCE_DIR."""
import json
import re
import os
import subprocess
import tempfile
import unittest

import h5py
import numpy as np

import radar

RADAR = os.environ["RADAR_BINARY"]
SOURCE = os.environ["RADAR_SOURCE_DIR"]
SAMPLE = os.path.join(SOURCE, "data-samples", "drop_h20cm.h5")
SCENE = os.path.join(SOURCE, "data-samples", "drop_h20cm.json")


class Bindings(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        # An independent recording: another seed, height and noise than the bundled sample.
        with open(SCENE) as f:
            scene = json.load(f)
        scene.update(seed=4242, snr_db=28.0, duration_s=0.35)
        scene["scene"]["initial_position_m"] = [0.0, 0.0, 0.155]
        cls.recording = os.path.join(cls.tmp.name, "independent.h5")
        radar.simulate(scene, cls.recording)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.tmp.name, name)

    def cli(self, *args):
        return subprocess.run([RADAR, *args], capture_output=True, text=True)

    def test_process_gives_the_command_lines_impact_speed(self):
        for mode in ("fast", "accurate"):
            out = self.path(f"cli-{mode}.h5")
            done = self.cli("process", self.recording, "-o", out, "--mode", mode, "-q")
            self.assertEqual(done.returncode, 0, done.stderr)
            cli = radar.read_result(out)
            py = radar.process(self.recording, mode=mode)
            # The same code on the same file: equal to the last bit (threads do not matter).
            self.assertEqual(py["impact"]["speed_mps"], cli["impact"]["speed_mps"])
            self.assertEqual(py["impact"]["speed_source"], "fit")
            self.assertEqual(cli["impact"]["speed_source"], "fit")
            np.testing.assert_array_equal(py["position_m"], cli["position_m"])
            # The carrier's drift, fitted on the rests and written to the file, read back the same.
            self.assertEqual(py["carrier_drift"], cli["carrier_drift"])
            self.assertGreater(py["carrier_drift"]["sigma_per_s"], 0)
            self.assertFalse(py["carrier_drift"]["modelled"])  # the simulated carrier is steady
        truth = radar.read_recording(self.recording, count=0)["truth"]
        # 0.1 % of the truth: the accuracy bound for nominal scenes.
        self.assertAlmostEqual(py["impact"]["speed_mps"], truth["impact_speed_mps"], delta=1e-3 * truth["impact_speed_mps"])

    def test_a_release_at_the_surface_says_its_speed_is_not_measured(self):
        with open(SCENE) as f:
            scene = json.load(f)
        scene.update(duration_s=0.15)
        scene["scene"]["initial_position_m"] = [0.0, 0.0, 0.005]  # the centre at contact
        scene["scene"]["initial_position_sigma_m"] = 0.002
        rec = self.path("surface.h5")
        radar.simulate(scene, rec)
        py = radar.process(rec)
        self.assertEqual(py["impact"]["speed_source"], "declared_height")
        self.assertEqual(py["impact"]["speed_mps"], 0.0)
        # sqrt(2 g sigma_h): the speed of a fall of one sigma_h, the scene's 2 mm.
        self.assertAlmostEqual(py["impact"]["speed_sigma_mps"], (2 * 9.81 * 0.002) ** 0.5, delta=1e-12)
        self.assertTrue(any("speed not measured" in d for d in py["diagnostics"]), py["diagnostics"])
        out = self.path("surface-result.h5")
        done = self.cli("process", rec, "-o", out)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertIn("NOT MEASURED, from the declared height", done.stdout)
        self.assertIn("warning: impact: speed not measured", done.stderr)
        self.assertIn("speed source declared_height", self.cli("info", out).stdout)

    def test_online_with_an_earlier_results_iq_corrections(self):
        out = self.path("earlier.h5")
        radar.process(self.recording, output=out)
        r = radar.process(self.recording, online=True, iq_from=out)
        self.assertTrue(any("IQ fit: given" in d for d in r["diagnostics"]), r["diagnostics"])
        with self.assertRaisesRegex(radar.ConfigError, "iq_from: .*online=True"):
            radar.process(self.recording, iq_from=out)

    def test_bad_files_raise_with_the_command_lines_message(self):
        bad = self.path("text.h5")
        with open(bad, "w") as f:
            f.write("not hdf5\n")
        for call in (lambda: radar.process(bad), lambda: radar.read_recording(bad)):
            with self.assertRaises(radar.DataError) as caught:
                call()
            done = self.cli("process", bad, "-o", self.path("x.h5"))
            self.assertEqual(done.returncode, 2)
            self.assertEqual("radar: error: " + str(caught.exception), done.stderr.strip())
        self.assertTrue(issubclass(radar.DataError, radar.Error))
        with self.assertRaisesRegex(radar.DataError, "missing.h5"):
            radar.process(self.path("missing.h5"))

    def test_options_are_checked_and_named(self):
        with self.assertRaisesRegex(radar.ConfigError, "mode = \"fastest\": must be one of fast, accurate, batch"):
            radar.process(SAMPLE, mode="fastest")
        with self.assertRaisesRegex(radar.ConfigError, r"block = 1: must be in \[0, 0.01\] s"):
            radar.process(SAMPLE, block=1.0)
        with self.assertRaisesRegex(radar.ConfigError, "free_g = \"yes\": must be true or false"):
            radar.process(SAMPLE, free_g="yes")
        with self.assertRaisesRegex(TypeError, "unexpected keyword argument 'moed'"):
            radar.process(SAMPLE, moed="fast")
        with self.assertRaisesRegex(radar.ProcessingError, "no motion found"):
            still = self.path("still.h5")
            rec = radar.read_recording(SAMPLE, count=5000)
            radar.write_recording(still, rec["iq"], rec["sample_rate_hz"], rec["geometry"], rec["scene"])
            radar.process(still)

    def test_keywords_are_the_command_lines_options(self):
        # One table makes both: every option of `radar process --help` is a keyword, '-' as '_',
        # but for the command line's printing (-q, --timings) and its help.
        done = self.cli("process", "--help")
        self.assertEqual(done.returncode, 0, done.stderr)
        cli = set(re.findall(r"^\s+(?:-\w,)?--([a-z0-9-]+)", done.stdout, re.M)) - {"help", "quiet", "timings"}
        python = {k.replace("_", "-") for k in radar.process_keywords()}
        self.assertEqual(cli, python)
        for k in radar.process_keywords():  # and each is in radar.process's documentation
            self.assertIn(k, radar.process.__doc__)

    def test_the_provenance_given_back_reproduces_the_run(self):
        out = self.path("given.h5")
        first = radar.process(self.recording, output=out, mode="accurate", smoothing_window=0.003, free_g=True,
                              iq_fit_points=800, vertical_max_iterations=150)
        with h5py.File(out, "r") as f:
            options = json.loads(f.attrs["options"])
        self.assertEqual(options["smoothing_window"], 0.003)
        self.assertIs(options["free_g"], True)
        self.assertEqual(options["locate"], "ceres")  # the mode's preset, written field by field
        options.pop("effective")
        again = radar.process(self.recording, **options)
        self.assertEqual(again["impact"]["speed_mps"], first["impact"]["speed_mps"])
        np.testing.assert_array_equal(again["position_m"], first["position_m"])

    def test_a_written_recording_reads_back_the_same(self):
        rec = radar.read_recording(SAMPLE)
        copy = self.path("copy.h5")
        radar.write_recording(copy, rec["iq"], rec["sample_rate_hz"], rec["geometry"], rec["scene"],
                              carrier_frequency_hz=rec["carrier_frequency_hz"], description="copy")
        back = radar.read_recording(copy)
        np.testing.assert_array_equal(back["iq"], rec["iq"])  # float32 samples: exact both ways
        self.assertEqual(back["scene"], rec["scene"])
        np.testing.assert_array_equal(back["geometry"]["rx"], rec["geometry"]["rx"])
        with self.assertRaisesRegex(radar.DataError, "exists"):
            radar.write_recording(copy, rec["iq"], rec["sample_rate_hz"], rec["geometry"])
        part = radar.read_recording(SAMPLE, first=1000, count=10)
        np.testing.assert_array_equal(part["iq"], rec["iq"][1000:1010])
        with self.assertRaisesRegex(radar.DataError, "unknown key .scene.bed_sufrace_z_m."):
            radar.write_recording(self.path("y.h5"), rec["iq"], 200e3, rec["geometry"], {"bed_sufrace_z_m": 0})

    def test_the_stages_one_by_one_reconstruct_the_drop(self):
        rec = radar.read_recording(SAMPLE)
        fs, iq, geometry, truth = rec["sample_rate_hz"], rec["iq"], rec["geometry"], rec["truth"]
        t = np.arange(iq.shape[0]) / fs
        wavelength = 299792458.0 / rec["carrier_frequency_hz"]
        start = np.array(rec["scene"]["initial_position_m"])
        rest = radar.model_paths(start, geometry)
        paths = np.empty((iq.shape[0], iq.shape[1]))
        for k in range(iq.shape[1]):
            fit = radar.fit_iq(iq[::20, k, 0], iq[::20, k, 1], t[::20])
            self.assertTrue(fit["ok"], fit["message"])
            z = radar.correct_iq(iq[:, k, 0], iq[:, k, 1], fit["correction"])
            phase = radar.unwrap(z)
            rest_phase = phase[: int(0.03 * fs)].mean()  # the release is at 0.04 s
            paths[:, k] = rest[k] + wavelength / (2 * np.pi) * (phase - rest_phase)
        positions, summary = radar.locate(paths, geometry, start, vertical=True)
        self.assertEqual(summary["rank_deficient"], 0)
        z_true = np.interp(t, truth["time_s"], truth["position_m"][:, 2])
        # Per-sample heights: the per-sample bound at 33 dB is ~50 um; 0.2 mm is 4 of them.
        self.assertLess(np.sqrt(np.mean((positions[:, 2] - z_true) ** 2)), 2e-4)
        # The free fall of the truth: the parabola's speed at contact, to rounding.
        v = np.gradient(truth["position_m"], truth["time_s"], axis=0)
        impact = radar.fit_impact(truth["time_s"], truth["position_m"], v, truth["release_time_s"], rec["scene"])
        self.assertTrue(impact["found"])
        self.assertAlmostEqual(impact["speed_mps"], truth["impact_speed_mps"], delta=1e-4)

    def test_the_drag_fit_of_a_result(self):
        out = self.path("sample.h5")
        radar.process(SAMPLE, output=out)
        fit = radar.fit_drag(out)
        self.assertTrue(fit["ok"], fit["message"])
        truth = radar.read_recording(SAMPLE, count=0)["truth"]
        # The fit's own sigma bounds the error (5 sigma), with 2 % for the drag law's model error.
        self.assertLess(abs(fit["z_max_m"] - truth["z_max_m"]), 5 * fit["z_max_sigma_m"] + 0.02 * truth["z_max_m"])
        # The accelerating phase is m g > gamma v0^2 at contact, from the fit's own numbers (the
        # sample: 0.040 N against 0.024 N, far from the edge).
        scene = radar.read_recording(SAMPLE, count=0)["scene"]
        mass = 7800 * 4 / 3 * np.pi * scene["projectile_radius_m"] ** 3  # the steel sphere (no mass given)
        self.assertLess(scene["projectile_mass_kg"], 0)
        weight, drag = mass * scene["gravity_mps2"], fit["gamma_kg_per_m"] * fit["impact_speed_mps"] ** 2
        self.assertEqual(fit["accelerating_phase"], weight > drag)
        self.assertTrue(fit["accelerating_phase"])

        # read_result: no /drag before radar analyze drag, the same fit to the last bit after it.
        self.assertIsNone(radar.read_result(out)["drag"])
        done = self.cli("analyze", "drag", out, "-q")
        self.assertEqual(done.returncode, 0, done.stderr)
        stored = radar.read_result(out)["drag"]
        for key in ("gamma_kg_per_m", "kappa_n_per_m", "z_max_m", "stop_time_s", "impact_speed_mps", "accelerating_phase", "points"):
            self.assertEqual(stored[key], fit[key], key)
        np.testing.assert_array_equal(stored["model_depth_m"], fit["model_depth_m"])

    def test_the_worked_example_runs(self):
        png = self.path("drop.png")
        example = os.path.join(SOURCE, "examples", "process_drop.py")
        done = subprocess.run(["/usr/bin/python3", example, self.recording, png], capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertIn("impact speed", done.stdout)
        # figsize (10, 4) in at 120 dpi (examples/process_drop.py), and drawn: axes with their
        # labels alone give about 256 colours, the sample's two panels 1256 (measured).
        from PIL import Image
        with Image.open(png) as im:
            self.assertEqual((im.format, im.size), ("PNG", (1200, 480)))
            self.assertGreater(len(im.convert("RGB").getcolors(1 << 24)), 1000)


if __name__ == "__main__":
    unittest.main(verbosity=2)
