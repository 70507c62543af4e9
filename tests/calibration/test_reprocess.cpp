// The lab's acceptance of a calibration: five drops calibrate the rig, a sixth is processed
// with the calibrated geometry and compared with its truth, and with the nominal geometry.
#include <catch2/catch.hpp>

#include <cmath>

#include "calibration/calibrate.h"
#include "libradar/process/pipeline.h"
#include "tests/calibration/rig.h"

using namespace radar;

namespace {

struct Outcome {
  double speed_error_mps, height_rmse_m;
};

Outcome process_with(const std::string& path, const Geometry& g, const std::vector<CalibratedReceiver>& receivers,
                     const Truth& truth) {
  ProcessOptions po = ProcessOptions::preset(ProcessOptions::Mode::Accurate);
  po.geometry = g;
  for (const auto& r : receivers) po.receiver_constants.push_back(ReceiverConstants{r.gain, r.skew_rad});
  const ProcessResult res = process_recording(path, po);
  REQUIRE(res.impact.found);
  return {std::abs(res.impact.speed_mps - truth.impact_speed_mps), test::z_rmse_m(res.trajectory, truth)};
}

}  // namespace

TEST_CASE("Calibrate: a sixth drop reprocessed with the calibration meets the lab's 0.5 % and 0.5 mm") {
  test::TempDir tmp("radar-test-reprocess");
  std::vector<calib::CalibrationRun> runs;
  const auto points = test::rig_points();
  Geometry truth;
  for (std::size_t j = 0; j < points.size(); ++j) {
    const SimOptions o = test::rig_scene(points[j], 900 + j);
    truth = o.geometry;
    const std::string path = tmp.file("cal" + std::to_string(j) + ".h5");
    simulate_to_file(o, path, Provenance::current("test"), false);
    runs.push_back(calib::load_run(path, calib::CalibrationOptions{}));
  }
  const calib::CalibrationResult cal = calib::calibrate(runs, calib::CalibrationOptions{});
  REQUIRE(cal.ok);

  SimOptions six = test::rig_scene(Vec3(0.03, -0.025, 0.2), 999);  // not one of the calibration points
  simulate_to_file(six, tmp.file("six.h5"), Provenance::current("test"), false);
  const Truth t = RecordingReader(tmp.file("six.h5")).read_truth();
  const Outcome nominal = process_with(tmp.file("six.h5"), test::rig_nominal(), {}, t);
  const Outcome calibrated = process_with(tmp.file("six.h5"), cal.geometry.geometry, cal.geometry.receivers, t);
  INFO("nominal: " << nominal.speed_error_mps << " m/s, " << nominal.height_rmse_m << " m; calibrated: "
                   << calibrated.speed_error_mps << " m/s, " << calibrated.height_rmse_m << " m");
  CHECK(calibrated.speed_error_mps < 0.005 * t.impact_speed_mps);
  CHECK(calibrated.height_rmse_m < 0.5e-3);
  CHECK(calibrated.speed_error_mps < 0.5 * nominal.speed_error_mps);
  CHECK(calibrated.height_rmse_m < 0.5 * nominal.height_rmse_m);
}
