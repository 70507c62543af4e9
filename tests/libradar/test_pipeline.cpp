// End to end: simulate a scene with known truth, process it, compare.
#include <catch2/catch.hpp>

#include <cmath>

#include "libradar/errors.h"
#include "libradar/pipeline.h"
#include "libradar/recording.h"
#include "libradar/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

SimOptions scene(double height_m, std::uint64_t seed) {
  SimOptions o = test::sample_scene(height_m, seed);
  o.truth_decimation = 5;
  return o;
}

struct Outcome {
  ProcessResult result;
  Truth truth;
  double z_rmse_m = 0;  // over the motion, against /truth
};

Outcome run(const SimOptions& o, const ProcessOptions& po = ProcessOptions{}) {
  test::TempDir tmp("radar-test-pipeline");
  const std::string rec = tmp.file("run.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  Outcome out;
  out.result = process_recording(rec, po);
  RecordingReader rd(rec);
  out.truth = rd.read_truth();
  out.z_rmse_m = test::z_rmse_m(out.result.trajectory, out.truth);
  return out;
}

// The lab's requirement is 0.5 % (0.0025 m/s below 0.5 m/s) and 0.5 mm; the pipeline is held
// five times tighter: with g known the fit's statistical error is ~1e-4 m/s (12 sigma^2 /
// N T^2) and systematic height errors of tens of micrometres add g dz / v.
void check_impact(const Outcome& o) {
  REQUIRE(o.result.impact.found);
  const double v = o.result.impact.speed_mps, vt = o.truth.impact_speed_mps;
  if (vt >= 0.5)
    CHECK(std::abs(v - vt) < 1e-3 * vt);
  else
    CHECK(std::abs(v - vt) < 5e-4);
  CHECK(o.z_rmse_m < 1e-4);
}

}  // namespace

TEST_CASE("Pipeline: sim then process recovers the impact speed and the trajectory, several heights and seeds") {
  for (double h : {0.05, 0.3})
    for (std::uint64_t seed : {101u, 102u}) {
      INFO("height " << h << " seed " << seed);
      check_impact(run(scene(h, seed)));
    }
}

TEST_CASE("Pipeline: release at the surface gives a speed near zero and the penetration") {
  for (std::uint64_t seed : {103u, 104u}) {
    INFO("seed " << seed);
    const Outcome o = run(scene(0.0, seed));
    check_impact(o);
    CHECK(o.result.motion_model == "vertical");  // short arcs: only the joint fit determines gain and skew
  }
}

TEST_CASE("Pipeline: int16 recordings and low SNR") {
  SimOptions o = scene(0.15, 105);
  o.sample_type = SampleType::Int16;
  o.snr_db = 28;
  check_impact(run(o));
}

TEST_CASE("Pipeline: lateral drift is detected and the free 3-D model used") {
  SimOptions o = scene(0.2, 106);
  o.lateral_velocity_mps = Vec3(0.01, -0.005, 0);
  const Outcome out = run(o);
  CHECK(out.result.motion_model == "free");
  // Free 3-D per sample: the one-sided geometry's GDOP (~7) multiplies path noise; smoothing
  // over 2 ms brings the vertical error to ~0.1 mm, below the 0.5 mm requirement.
  REQUIRE(out.result.impact.found);
  CHECK(out.result.impact.speed_mps == Approx(out.truth.impact_speed_mps).epsilon(1e-3));
  CHECK(out.z_rmse_m < 3e-4);
}

TEST_CASE("Pipeline: a declared bed index is applied inside the bed") {
  SimOptions o = scene(0.2, 107);
  o.scene.bed_refractive_index = 1.03;
  const Outcome out = run(o);
  check_impact(out);
  // Ignoring n = 1.03 would read ~3 mm of false depth at 9 cm (DESIGN.md §3).
  CHECK(out.z_rmse_m < 1e-4);
}

TEST_CASE("Pipeline: reading in small blocks gives exactly the batch result") {
  const SimOptions o = scene(0.1, 108);
  ProcessOptions small;
  small.read_samples = 1000;
  const Outcome a = run(o), b = run(o, small);
  CHECK(a.result.impact.speed_mps == b.result.impact.speed_mps);
  REQUIRE(a.result.trajectory.size() == b.result.trajectory.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.result.trajectory.size(); ++i)
    worst = std::max(worst, (a.result.trajectory.position_m[i] - b.result.trajectory.position_m[i]).norm());
  INFO("largest difference " << worst << " m");
  // The same arithmetic on every sample, whatever the read size, but for the FFT smoothing,
  // whose plans FFTW may choose differently from one call to the next: rounding (1e-16 m of
  // path times a GDOP of ~10) is all that may differ.
  CHECK(worst < 1e-12);
}

TEST_CASE("Pipeline: one thread and two give the same result, bit for bit") {
  const SimOptions o = scene(0.1, 109);
  for (auto mode : {ProcessOptions::Mode::Fast, ProcessOptions::Mode::Accurate}) {
    ProcessOptions one = ProcessOptions::preset(mode), two = one;
    one.num_threads = 1, two.num_threads = 2;
    const Outcome a = run(o, one), b = run(o, two);
    CHECK(a.result.impact.speed_mps == b.result.impact.speed_mps);
    CHECK(a.result.impact.speed_sigma_mps == b.result.impact.speed_sigma_mps);
    REQUIRE(a.result.trajectory.size() == b.result.trajectory.size());
    std::size_t differ = 0;  // the threads read ahead and fit receivers side by side: nothing else changes
    for (std::size_t i = 0; i < a.result.trajectory.size(); ++i)
      differ += a.result.trajectory.position_m[i] != b.result.trajectory.position_m[i];
    CHECK(differ == 0);
    for (std::size_t k = 0; k < a.result.iq.size(); ++k) CHECK(a.result.iq[k].gain == b.result.iq[k].gain);
  }
}

TEST_CASE("Pipeline: a long rest is scanned in coarse blocks and only the motion's read finely") {
  SimOptions o = scene(0.1, 110);
  o.release_time_s = 1.5, o.duration_s = 2.2;  // 1.5 s of rest before the drop, 0.4 s after it
  ProcessOptions coarse;
  coarse.fine_means_max_samples = 0;  // every recording takes the coarse scan
  const Outcome a = run(o), b = run(o, coarse);
  // Both find the same motion (to a block) and the same answer: the fine means cover the
  // motion and 0.1 s of rest each side, which is all the fits and the noise estimate need.
  CHECK(b.result.motion.start_time_s == Approx(a.result.motion.start_time_s).margin(1e-4));
  CHECK(b.result.motion.stop_time_s == Approx(a.result.motion.stop_time_s).margin(1e-3));
  CHECK(std::abs(b.result.impact.speed_mps - b.truth.impact_speed_mps) < 1e-4);
  CHECK(b.z_rmse_m < 5e-5);
  CHECK(std::abs(b.result.impact.speed_mps - a.result.impact.speed_mps) < 2e-5);  // a few sigma (5e-6 m/s)
}

TEST_CASE("Pipeline: no motion is a processing error naming the file") {
  SimOptions o = scene(0.1, 109);
  o.release_time_s = o.duration_s - 1e-3;  // still at rest until the very end
  test::TempDir tmp("radar-test-pipeline");
  const std::string rec = tmp.file("still.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  CHECK_THROWS_AS(process_recording(rec, ProcessOptions{}), ProcessingError);
  CHECK_THROWS_WITH(process_recording(rec, ProcessOptions{}), Catch::Contains("still.h5") && Catch::Contains("no motion"));
}

TEST_CASE("Pipeline: a scene's receiver constants give the circle fit by default and a better depth on short arcs") {
  SimOptions o = scene(0.0, 110);  // released at the surface into a stiff bed (the bench's
  o.kappa_n_per_m = 20;            // short-arc scene): arcs of 0.1-0.3 turns
  for (const SimReceiver& r : o.receivers) o.scene.receiver_constants.push_back(ReceiverConstants{r.gain, r.skew_deg * M_PI / 180});
  const Outcome declared = run(o);
  ProcessOptions estimate;  // the CLI's --estimate-iq
  estimate.scene_receiver_constants = false;
  const Outcome estimated = run(o, estimate);
  for (const ReceiverCorrection& c : declared.result.iq) CHECK(c.method == "constants");
  for (const ReceiverCorrection& c : estimated.result.iq) CHECK(c.method != "constants");
  INFO("z RMSE: scene's constants " << declared.z_rmse_m << " m, estimated " << estimated.z_rmse_m << " m");
  // docs/processing.md: the joint fit leaves the depth scale known to 0.5-1 mm on such arcs;
  // the circle fit with the calibrated constants to micrometres.
  CHECK(declared.z_rmse_m < 5e-5);
  CHECK(declared.z_rmse_m < 0.5 * estimated.z_rmse_m);
}
