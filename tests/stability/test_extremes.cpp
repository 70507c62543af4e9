// Stability at the extremes: each case gives the right answer within a tolerance, or a clear
// error; never a silent wrong number, a NaN or a hang.
#include <catch2/catch.hpp>

#include <cmath>

#include "libradar/errors.h"
#include "libradar/pipeline.h"
#include "libradar/recording.h"
#include "libradar/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

struct Run {
  bool ok = false;
  std::string error;
  ProcessResult result;
  Truth truth;
  double z_rmse_m = NAN;
};

Run run(const SimOptions& o) {
  test::TempDir tmp("radar-test-stability");
  const std::string rec = tmp.file("run.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  Run r;
  r.truth = RecordingReader(rec).read_truth();
  try {
    r.result = process_recording(rec, ProcessOptions{});
    r.ok = true;
  } catch (const ProcessingError& e) {
    r.error = e.what();
    return r;
  }
  r.z_rmse_m = test::z_rmse_m(r.result.trajectory, r.truth);
  return r;
}

bool all_finite(const ProcessResult& r) {
  for (const auto& p : r.trajectory.position_m)
    if (!p.allFinite()) return false;
  for (const auto& v : r.trajectory.velocity_mps)
    if (!v.allFinite()) return false;
  return std::isfinite(r.impact.speed_mps) && std::isfinite(r.impact.speed_sigma_mps);
}

bool warns(const ProcessResult& r, const std::string& what) {
  for (const auto& d : r.diagnostics)
    if (d.find(what) != std::string::npos) return true;
  return false;
}

}  // namespace

TEST_CASE("Stability: DC offsets larger than the amplitude (the origin outside the ellipse)") {
  SimOptions o = test::sample_scene(0.15, 301);
  for (auto& rx : o.receivers) rx.dc_i = 1.6, rx.dc_q = -1.3;
  const Run r = run(o);
  REQUIRE(r.ok);
  REQUIRE(all_finite(r.result));
  // Offsets are removed by the fit whatever their size: the nominal tolerances hold
  // (see test_pipeline.cpp: 0.1 % of the speed, 0.1 mm).
  CHECK(r.result.impact.speed_mps == Approx(r.truth.impact_speed_mps).epsilon(1e-3));
  CHECK(r.z_rmse_m < 1e-4);
}

TEST_CASE("Stability: gain imbalance from 0.3 to 3 and skew up to 45 degrees") {
  SimOptions o = test::sample_scene(0.2, 302);
  o.receivers[0].gain = 0.3, o.receivers[0].skew_deg = 44;
  o.receivers[1].gain = 3.0, o.receivers[1].skew_deg = -44;
  o.receivers[2].gain = 1.0, o.receivers[2].skew_deg = 30;
  const Run r = run(o);
  REQUIRE(r.ok);
  REQUIRE(all_finite(r.result));
  CHECK(r.result.impact.speed_mps == Approx(r.truth.impact_speed_mps).epsilon(1e-3));
  CHECK(r.z_rmse_m < 2e-4);  // the weak Q channel of the 0.3 receiver has a third of the SNR
}

TEST_CASE("Stability: total motion under a quarter wavelength is measured or flagged") {
  SimOptions o = test::sample_scene(0.0, 303);
  o.kappa_n_per_m = 60;  // a stiff bed: the sphere sinks about 1.3 mm
  const Run r = run(o);
  if (!r.ok) {
    CHECK_THAT(r.error, Catch::Contains("run.h5"));
    return;
  }
  REQUIRE(all_finite(r.result));
  CHECK(r.result.impact.speed_mps < 0.0025);
  // Either within the lab's 0.5 mm, or the result says the depth is poorly determined.
  if (r.z_rmse_m >= 5e-4) CHECK(warns(r.result, "poorly determined"));
}

TEST_CASE("Stability: low SNR gives a result within its stated uncertainty, or a clear error") {
  for (double snr : {10.0, 0.0}) {
    INFO("SNR " << snr << " dB");
    SimOptions o = test::sample_scene(0.2, 304);
    o.snr_db = snr;
    const Run r = run(o);
    if (!r.ok) {
      CHECK_THAT(r.error, Catch::Contains("run.h5"));
      continue;
    }
    REQUIRE(all_finite(r.result));
    // The reported sigma must cover the error (5 sigma, or the 0.5 % requirement if larger).
    const double err = std::abs(r.result.impact.speed_mps - r.truth.impact_speed_mps);
    CHECK(err < std::max(5 * r.result.impact.speed_sigma_mps, 5e-3 * r.truth.impact_speed_mps));
  }
}

TEST_CASE("Stability: float32 and int16 recordings of the same signal agree") {
  SimOptions o = test::sample_scene(0.1, 305);
  const Run f = run(o);
  o.sample_type = SampleType::Int16;
  const Run i = run(o);
  REQUIRE(f.ok);
  REQUIRE(i.ok);
  // Quantisation to ~30000 counts adds noise 1/sqrt(12) counts, far below the 33 dB noise
  // (~60 counts): the two agree to a small fraction of the statistical sigma.
  CHECK(std::abs(f.result.impact.speed_mps - i.result.impact.speed_mps) < 0.5 * f.result.impact.speed_sigma_mps + 1e-6);
  CHECK(std::abs(f.z_rmse_m - i.z_rmse_m) < 2e-5);
}

TEST_CASE("Stability: antennas nearly coplanar with the target") {
  SimOptions o = test::sample_scene(0.1, 306);
  // Receivers and transmitter all at the height of the bed surface: z is barely seen at rest.
  o.geometry.tx.z() = 0.01;
  for (auto& rx : o.geometry.rx) rx.z() = 0.0 + 0.02 * (&rx - &o.geometry.rx[0]);
  const Run r = run(o);
  if (!r.ok) {
    CHECK_THAT(r.error, Catch::Contains("run.h5"));
    return;
  }
  REQUIRE(all_finite(r.result));
  const double err = std::abs(r.result.impact.speed_mps - r.truth.impact_speed_mps);
  CHECK(err < std::max(5 * r.result.impact.speed_sigma_mps, 5e-3 * r.truth.impact_speed_mps));
}
