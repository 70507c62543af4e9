// Lateral drift of a vertical drop: the drift line from synthetic positions, and end to end a
// drifting drop whose scene declares it, against the plain vertical and the free 3-D models.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/locate/lateral_drift.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

struct Run {
  ProcessResult result;
  double z_rmse_m = 0;
};

Run process(const std::string& rec, const ProcessOptions& po) {
  Run r{process_recording(rec, po), 0};
  r.z_rmse_m = test::z_rmse_m(r.result.trajectory, RecordingReader(rec).read_truth());
  return r;
}

}  // namespace

TEST_CASE("LateralDrift: the drift line of noisy positions is recovered within its sigma") {
  const Geometry g = test::bundled_geometry();
  const Vec3 release(0.01, -0.02, 0.2);
  const double start = 0.05, stop = 0.3, v[2] = {0.01, -0.005};
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 20e-6);  // the free 3-D solve's lateral scatter
  std::vector<double> t;
  std::vector<Vec3> p;
  for (int i = 0; i < 4000; ++i) {  // 10 kHz output samples, 0.4 s
    t.push_back(i * 1e-4);
    const double s = std::min(std::max(t.back(), start), stop) - start;
    p.push_back(Vec3(release.x() + v[0] * s + noise(rng), release.y() + v[1] * s + noise(rng), 0.1));
  }
  const double sigma[3] = {1e-6, 1e-6, 1e-6};
  const LateralDrift d =
      fit_lateral_drift(g, t.data(), p.data(), t.size(), release, start, stop, sigma, 20, LateralDriftOptions{}, BedModel{});
  INFO(d.message);
  REQUIRE(d.ok);
  CHECK(d.samples == 175);  // every 20th sample from the start on
  REQUIRE(d.rest_fitted);
  for (int a = 0; a < 2; ++a) {
    // White noise: a line through the release point over 125 samples, 20 um sqrt(3 / 125) /
    // 0.25 s = 1.24e-5 m/s (30 %: the sigma's own scatter and the correlation factor); 4 sigma.
    CHECK(std::abs(d.velocity_mps[a] - v[a]) < 4 * d.sigma_mps[a]);
    CHECK(d.sigma_mps[a] == Approx(1.24e-5).epsilon(0.3));
    CHECK(d.rest_m[a] == Approx(release[a] + v[a] * (stop - start)).margin(2e-5));  // 20 um / sqrt(50): 7 sigma
  }
  CHECK(d.at(0.0) == release.head<2>());
  CHECK(d.at(0.1).x() == Approx(release.x() + d.velocity_mps.x() * 0.05));

  const LateralDrift brief =
      fit_lateral_drift(g, t.data(), p.data(), t.size(), release, start, start + 1e-3, sigma, 20, LateralDriftOptions{}, BedModel{});
  CHECK_FALSE(brief.ok);
  CHECK_THAT(brief.message, Catch::Contains("too short"));
  LateralDriftOptions bad;
  bad.min_samples = 1;
  CHECK_THROWS_WITH(fit_lateral_drift(g, t.data(), p.data(), t.size(), release, start, stop, sigma, 20, bad, BedModel{}),
                    Catch::Contains("lateral_drift.min_samples"));
}

TEST_CASE("Pipeline: a declared lateral drift is estimated, and z beats both the vertical and the free model") {
  test::TempDir tmp("radar-test-drift");
  SimOptions o = test::sample_scene(0.2, 106);
  o.lateral_velocity_mps = Vec3(0.01, -0.005, 0);
  o.scene.lateral_drift = true;
  const std::string rec = tmp.file("drift.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  REQUIRE(RecordingReader(rec).info().scene.lateral_drift);

  const Run drift = process(rec, ProcessOptions{});
  ProcessOptions vertical, free;
  vertical.lateral_drift = free.lateral_drift = ProcessOptions::Declared::No;
  vertical.motion_model = ProcessOptions::Motion::Vertical;
  free.motion_model = ProcessOptions::Motion::Free;
  const Run plain = process(rec, vertical), full = process(rec, free);
  const ProcessResult& r = drift.result;
  CHECK(r.motion_model == "vertical+drift");
  REQUIRE(r.lateral_drift);
  INFO("z RMSE: drift " << drift.z_rmse_m << ", vertical " << plain.z_rmse_m << ", free " << full.z_rmse_m);
  INFO("drift " << r.lateral_drift_mps.transpose() << " +- " << r.lateral_drift_sigma_mps.transpose());
  for (int a = 0; a < 2; ++a) {
    // 4 sigma of the fit's statistics, plus what the free 3-D solve it starts from leaves
    // systematically along its weak direction (measured: up to 25 um over the 0.27 s of motion
    // from the IQ fit's errors, 0.1 mm/s).
    CHECK(std::abs(r.lateral_drift_mps[a] - o.lateral_velocity_mps[a]) < 4 * r.lateral_drift_sigma_mps[a] + 1e-4);
    CHECK(r.lateral_drift_sigma_mps[a] > 0);
  }
  CHECK(drift.z_rmse_m < 0.7 * full.z_rmse_m);  // measured 17 um against 36 um: the lateral GDOP escaped
  CHECK(drift.z_rmse_m < 0.1 * plain.z_rmse_m);  // z alone at the release x, y: millimetres off
  CHECK(drift.z_rmse_m < 5e-5);                   // the default rung's bound
  REQUIRE(r.impact.found);
  // 1e-4 relative: the lab's 0.5 % held fifty times tighter (the fit's sigma is 5e-6 m/s).
  CHECK(r.impact.speed_mps == Approx(RecordingReader(rec).read_truth().impact_speed_mps).epsilon(1e-4));
}

TEST_CASE("Pipeline: a scene that declares nothing is processed as before the declarations") {
  test::TempDir tmp("radar-test-drift");
  SimOptions o = test::sample_scene(0.1, 108);
  const std::string rec = tmp.file("plain.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  ProcessOptions none;  // every declaration overridden to "not modelled": the old defaults
  none.lateral_drift = none.estimate_bed_index = ProcessOptions::Declared::No;
  none.scene_receiver_constants = false;
  const ProcessResult a = process_recording(rec, ProcessOptions{}), b = process_recording(rec, none);
  CHECK(a.motion_model == "vertical");
  CHECK_FALSE(a.lateral_drift);
  CHECK(a.bed_index == 0);
  CHECK(a.iq[0].method == b.iq[0].method);
  CHECK(a.impact.speed_mps == b.impact.speed_mps);
  REQUIRE(a.trajectory.size() == b.trajectory.size());
  for (std::size_t i = 0; i < a.trajectory.size(); i += 97) CHECK(a.trajectory.position_m[i] == b.trajectory.position_m[i]);
}
