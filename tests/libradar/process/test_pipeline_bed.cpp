// End to end through a refractive bed seen by low antennas: the legs graze the bed's surface,
// where its term in the paths' gradient outweighs the geometric one (docs/processing.md,
// "Locate"). Simulated, processed in each mode, compared with the truth.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <utility>

#include "libradar/phase/smoothing.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

// The bundled drop seen from low antennas (0.2 to 0.45 m high, 1.35 to 1.75 m from the bed's
// axis) over beads of index 1.05: three receivers, or four.
SimOptions low_antennas(std::uint64_t seed, bool fourth) {
  SimOptions o = test::sample_scene(0.2, seed);
  o.geometry.tx = Vec3(1.5, 0.0, 0.3);
  o.geometry.rx = {Vec3(1.4, 0.3, 0.45), Vec3(1.7, -0.25, 0.25), Vec3(1.35, 0.05, 0.2)};
  if (fourth) {
    o.geometry.rx.push_back(Vec3(1.55, 0.45, 0.35));
    o.receivers.push_back(o.receivers[1]);
  }
  o.scene.bed_refractive_index = 1.05;
  return o;
}

}  // namespace

TEST_CASE("Pipeline: low antennas over a bed of index 1.05, every mode converges and finds the heights") {
  using M = ProcessOptions::Mode;
  using Motion = ProcessOptions::Motion;
  struct Run {
    bool fourth;
    M mode;
    Motion motion;
  };
  // The three modes on the scene's model (auto: vertical) with three receivers, and the batch
  // fit in free 3-D with four. Not asked: free 3-D with three receivers, where near the surface
  // the bed's terms, alike for the low legs, make the Jacobian nearly singular (GDOP ~100 at
  // 5 mm depth, 16 in air) and three paths have more than one exact solution millimetres apart;
  // nor the per-sample free or planar solve with four, which past a leg's switch from the top
  // to the wall (a concave kink of its path) can settle in a local minimum beside the true one
  // (docs/processing.md, "Locate"): the batch fit's smooth trajectory does not.
  const Run runs[] = {{false, M::Fast, Motion::Scene},
                      {false, M::Accurate, Motion::Scene},
                      {false, M::Batch, Motion::Scene},
                      {true, M::Batch, Motion::Free}};
  test::TempDir tmp("radar-test-bed");
  const std::string rec[2] = {tmp.file("low3.h5"), tmp.file("low4.h5")};
  Truth truth[2];
  for (int f = 0; f < 2; ++f) {
    simulate_to_file(low_antennas(401 + f, f == 1), rec[f], Provenance::current("test"), false);
    truth[f] = RecordingReader(rec[f]).read_truth();
  }
  for (const Run& run : runs) {
    ProcessOptions po = ProcessOptions::preset(run.mode);
    po.motion_model = run.motion;
    ProcessResult res;
    REQUIRE_NOTHROW(res = process_recording(rec[run.fourth], po));
    std::string all;
    for (const auto& d : res.diagnostics) all += d + "\n";
    INFO((run.fourth ? 4 : 3) << " receivers, mode " << int(run.mode) << ", model " << res.motion_model << "\n"
                              << all);
    CHECK(all.find("did not converge") == std::string::npos);
    // The heights at the noise level: the per-sample Cramer-Rao bound at rest times the
    // smoothing's noise gain is the smoothed height's sigma (here 22 and 58 um; in the bed the
    // bound changes with the refraction term); their RMS over the motion within 3 times that
    // leaves room for the IQ fits' small systematic part, where an unconverged or misplaced
    // stretch of samples (or the bed ignored: ~1 mm at 2 cm depth) would not fit.
    const double gain = SavitzkyGolay(std::size_t(std::lround(po.smoothing.window_s * res.sample_rate_hz / 2)),
                                      po.smoothing.degree)
                            .noise_gain();
    const double rmse = test::z_rmse_m(res.trajectory, truth[run.fourth]);
    CHECK(rmse < 3 * res.crb_z_sigma_m * gain);
    // And the impact speed within 4 of its sigmas (a false alarm of 6e-5 per run).
    REQUIRE(res.impact.found);
    CHECK(std::abs(res.impact.speed_mps - truth[run.fourth].impact_speed_mps) < 4 * res.impact.speed_sigma_mps);
  }
}
