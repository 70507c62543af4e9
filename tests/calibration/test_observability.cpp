// What a calibration design determines, said before and after the drops: a near-degenerate
// design (two drops released along one line) is called undetermined where the data alone
// cannot place an antenna, and every direction of the antennas known worse than the stated
// length (poorly_determined_m) is named in words, in the plan and in the result.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "calibration/calibrate.h"
#include "tests/calibration/rig.h"

using namespace radar;

namespace {

bool any_names(const std::vector<std::string>& texts, const std::string& what) {
  for (const std::string& t : texts)
    if (t.find(what) != std::string::npos) return true;
  return false;
}

// Two drops 5 cm apart along x at one height: nothing in them tells the antennas' y.
const std::vector<Vec3> kAlongOneLine = {Vec3(0, 0, 0.205), Vec3(0.05, 0, 0.205)};

}  // namespace

TEST_CASE("Calibrate: two drops along one line leave tx.y undetermined, and the plan says so before any drop") {
  const SimOptions rig = test::rig_scene(kAlongOneLine[0], 1);
  calib::CalibrationOptions data_only;
  data_only.prior_sigma_m = 0;
  const calib::CalibrationResult alone = calib::predict(calib::plan_runs(rig, kAlongOneLine, data_only), data_only);
  INFO(alone.report());
  // Unit-norm columns called this design "rank 56 of 56" with tx.y at 121 m (predicted): now a
  // direction the data fix to no better than the antenna's 1.4 m from the field is undetermined.
  CHECK(alone.rank < alone.parameters);
  CHECK(any_names(alone.undetermined, "tx.y"));
  CHECK(alone.report().find("not determined: tx.y") != std::string::npos);
  // With the tape measure's prior (1 cm) tx.y has the prior's sigma: named as poorly determined
  // (above the default 1 mm), and as what the runs alone leave undetermined.
  const calib::CalibrationOptions opt;
  const calib::CalibrationResult plan = calib::predict(calib::plan_runs(rig, kAlongOneLine, opt), opt);
  INFO(plan.report());
  REQUIRE_FALSE(plan.poorly_determined.empty());
  CHECK(any_names(plan.poorly_determined, "tx.y +1.00: 10 mm (the runs alone: undetermined)"));
  CHECK(plan.report().find("poorly determined") != std::string::npos);
}

TEST_CASE("Calibrate: two simulated drops along one line name tx.y as poorly determined in the result") {
  test::TempDir tmp("radar-test-observability");
  std::vector<calib::CalibrationRun> runs;
  for (std::size_t j = 0; j < kAlongOneLine.size(); ++j) {
    const std::string path = tmp.file("cal" + std::to_string(j) + ".h5");
    simulate_to_file(test::rig_scene(kAlongOneLine[j], 900 + j), path, Provenance::current("test"), false);
    runs.push_back(calib::load_run(path, calib::CalibrationOptions{}));
  }
  const calib::CalibrationResult r = calib::calibrate(runs, calib::CalibrationOptions{});
  INFO(r.report());
  CHECK(r.rank < r.parameters);
  CHECK(any_names(r.undetermined, "tx.y"));
  REQUIRE_FALSE(r.poorly_determined.empty());
  CHECK(any_names(r.poorly_determined, "tx.y +1.00"));
  CHECK(r.fit_json().find("\"poorly_determined\"") != std::string::npos);
}

TEST_CASE("Calibrate: five drops spread over the field determine every antenna direction, to a stated length") {
  const SimOptions rig = test::rig_scene(test::rig_points()[0], 1);
  calib::CalibrationOptions opt;
  opt.prior_sigma_m = 0;
  // The data alone fix the worst combination of the antennas (the rig's common range, seen
  // only through the wavefronts' curvature over +-5 cm from 1.4 m) to 82 mm (predicted):
  // under a stated 0.1 m, nothing is named, while two drops along one line leave tx.y
  // undetermined at any length.
  opt.poorly_determined_m = 0.1;
  const calib::CalibrationResult spread = calib::predict(calib::plan_runs(rig, test::rig_points(), opt), opt);
  INFO(spread.report());
  CHECK(spread.rank == spread.parameters);
  CHECK(spread.undetermined.empty());
  CHECK(spread.poorly_determined.empty());
  // At the default 1 mm the same design names the ranges it leaves to centimetres, each with a
  // sigma the runs alone give (none undetermined).
  opt.poorly_determined_m = calib::CalibrationOptions{}.poorly_determined_m;
  const calib::CalibrationResult strict = calib::predict(calib::plan_runs(rig, test::rig_points(), opt), opt);
  INFO(strict.report());
  CHECK_FALSE(strict.poorly_determined.empty());
  CHECK_FALSE(any_names(strict.poorly_determined, "undetermined"));
}
