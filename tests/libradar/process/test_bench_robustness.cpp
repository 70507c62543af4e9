// A real bench end to end (issue 19): the bench's effects (docs/scene.md, `bench`) through
// radar process, each case a row of radar bench's robustness table made a test.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/score.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

TEST_CASE("Pipeline: a bench whose DC drifts gives the nominal drop's numbers") {
  // The bundled drop with every receiver's offsets drifting by 10-20 % of the amplitude over
  // the run (the bench): the vertical model must be kept and the heights stay at the
  // noise level. Bound: the nominal drop's height RMSE is ~4 um; the target is 0.2 mm
  // (constant offsets: 0.34 mm at 10 %, and the run went 3-D).
  test::TempDir tmp("radar-test-dc-drift");
  for (double f : {0.1, 0.2}) {
    SimOptions o = test::bundled_sim();
    o.duration_s = 0.3;
    o.bench.receivers.resize(o.geometry.rx.size());
    for (std::size_t k = 0; k < o.bench.receivers.size(); ++k) {
      o.bench.receivers[k].dc_drift_i = {k % 2 ? f : -f};
      o.bench.receivers[k].dc_drift_q = {0.5 * f, -0.5 * f};
    }
    const std::string file = tmp.file("dc_drift.h5");
    simulate_to_file(o, file, Provenance::current("test"), true);
    const Truth truth = RecordingReader(file).read_truth();
    for (auto mode : {ProcessOptions::Mode::Fast, ProcessOptions::Mode::Accurate}) {
      const ProcessResult r = process_recording(file, ProcessOptions::preset(mode));
      INFO("drift " << f << ", mode " << int(mode));
      CHECK(r.motion_model == "vertical");
      CHECK(height_rmse_m(r.trajectory, truth) < 0.2e-3);
      const double dv = r.impact.speed_mps - truth.impact_speed_mps;
      CHECK(std::abs(dv) < 5e-4 * truth.impact_speed_mps);  // the target: 0.05 %
      // (Its reported sigma does not yet hold the IQ fit's systematic part: issue 19, item 8.)
    }
  }
}

TEST_CASE("Pipeline: a cycle slip at 10 dB is repaired in every mode") {
  // The bundled drop at 10 dB, seed 2: receiver 1 loses a turn near the impact (fast mode) or
  // gains one (accurate, batch). Before the repair: 3.5 % and 29 mm RMS off in fast mode, exit 0.
  // Bounds: the 10 dB drop's own noise gives heights of ~0.06-0.08 mm RMS and speeds within
  // 0.01 %; the targets at 10-12 dB are 0.3 mm and 0.1 %.
  test::TempDir tmp("radar-test-slip");
  SimOptions o = test::bundled_sim();
  o.duration_s = 0.3;
  o.snr_db = 10;
  o.seed = 2;
  const std::string file = tmp.file("slip.h5");
  simulate_to_file(o, file, Provenance::current("test"), true);
  const Truth truth = RecordingReader(file).read_truth();
  for (auto mode : {ProcessOptions::Mode::Fast, ProcessOptions::Mode::Accurate, ProcessOptions::Mode::Batch}) {
    const ProcessResult r = process_recording(file, ProcessOptions::preset(mode));
    INFO("mode " << int(mode));
    bool repaired = false;
    for (const std::string& d : r.diagnostics) repaired |= d.find("cycle slip of") != std::string::npos;
    CHECK(repaired);
    CHECK(r.motion_model == "vertical");
    CHECK(height_rmse_m(r.trajectory, truth) < 0.3e-3);
    CHECK(std::abs(r.impact.speed_mps - truth.impact_speed_mps) < 1e-3 * truth.impact_speed_mps);
  }
}

TEST_CASE("Pipeline: crosstalk on a short fall is not read as a lateral drift, a real drift on it still is") {
  // A 4 cm fall at 40 dB, 1.7 % of each neighbour's signal in every receiver: the z-only solve
  // misfits by ~90 um, and a 5 mm/s drift line left ~20 um, within the vertical model's 20 um
  // floor, so it was chosen and the heights went 0.33 mm off, their pulls' RMS 5.4. The drift
  // line is now judged by the noise over the motion alone. Bounds: the issue's 0.2 mm; the same
  // fall with a real 5 mm/s drift and no crosstalk is still modelled as one (heights ~3 um).
  test::TempDir tmp("radar-test-crosstalk");
  SimOptions o = test::sample_scene(0.04, 1);
  o.snr_db = 40;
  o.bench.crosstalk = 0.017;
  o.bench.crosstalk_phase_rad = 0.5;
  const std::string file = tmp.file("crosstalk.h5");
  simulate_to_file(o, file, Provenance::current("test"), true);
  Truth truth = RecordingReader(file).read_truth();
  ProcessResult r = process_recording(file, ProcessOptions{});
  CHECK(r.motion_model == "vertical");
  CHECK(height_rmse_m(r.trajectory, truth) < 0.2e-3);
  REQUIRE(r.impact.found);
  CHECK(std::abs(r.impact.speed_mps - truth.impact_speed_mps) < 3 * r.impact.speed_sigma_mps);

  o.bench.crosstalk = 0;
  o.lateral_velocity_mps = Vec3(0.005, 0, 0);
  simulate_to_file(o, file, Provenance::current("test"), true);
  truth = RecordingReader(file).read_truth();
  r = process_recording(file, ProcessOptions{});
  CHECK(r.motion_model == "vertical+drift");
  CHECK(r.lateral_drift_mps.x() == Approx(0.005).margin(3 * r.lateral_drift_sigma_mps.x()));
  CHECK(height_rmse_m(r.trajectory, truth) < 0.2e-3);
}

TEST_CASE("Pipeline: a drifting carrier is measured on the rests and taken off the paths") {
  // The bundled drop, recorded for 0.5 s, while the oscillator drifts by 30 ppm/s (15 ppm over
  // the run): every path reads long by its length times that, up to 37 um, a common shift the
  // fall cannot tell from z. Before, no word, speed pulls of 3-7 ([.effects]). The rate's sigma
  // from the 0.18 s of rest after the detected stop is ~2 ppm/s at 33 dB (the bundled 0.4 s
  // leave 77 ms: 7 ppm/s, under the 4 sigmas modelled, and the budget carries the rate then);
  // the bounds are 3 of the reported sigmas and the targets.
  test::TempDir tmp("radar-test-carrier");
  SimOptions o = test::bundled_sim();
  o.duration_s = 0.5;
  o.bench.carrier_drift_ppm_per_s = 30;
  const std::string file = tmp.file("carrier.h5");
  simulate_to_file(o, file, Provenance::current("test"), true);
  const Truth truth = RecordingReader(file).read_truth();
  for (auto mode : {ProcessOptions::Mode::Fast, ProcessOptions::Mode::Accurate}) {
    INFO("mode " << int(mode));
    const ProcessResult r = process_recording(file, ProcessOptions::preset(mode));
    CHECK(r.carrier_drift);
    CHECK(std::any_of(r.diagnostics.begin(), r.diagnostics.end(),
                      [](const std::string& d) { return d.find("the carrier drifts") != std::string::npos; }));
    CHECK(std::abs(r.carrier_drift_per_s - 30e-6) < 3 * r.carrier_drift_sigma_per_s);
    CHECK(r.motion_model == "vertical");
    CHECK(height_rmse_m(r.trajectory, truth) < 0.2e-3);
    REQUIRE(r.impact.found);
    CHECK(std::abs(r.impact.speed_mps - truth.impact_speed_mps) < 3 * r.impact.speed_sigma_mps);
  }
}
