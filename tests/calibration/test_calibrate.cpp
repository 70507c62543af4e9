// Calibration end to end: simulated drops of a rig with known truth, calibrated from a
// nominal geometry off by up to 2 cm; judged by chi-squares against the reported covariance.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>

#include "calibration/calibrate.h"
#include "libradar/base/errors.h"
#include "tests/calibration/rig.h"

using namespace radar;

namespace {

struct CalibrationSet {
  Geometry truth;
  std::vector<SimReceiver> receivers;
  double release_time_s = 0;
  std::vector<calib::CalibrationRun> runs;
};

CalibrationSet make_set(const std::vector<Vec3>& points, std::uint64_t seed) {
  test::TempDir tmp("radar-test-calibrate");
  CalibrationSet set;
  for (std::size_t j = 0; j < points.size(); ++j) {
    const SimOptions o = test::rig_scene(points[j], seed + j);
    set.truth = o.geometry;
    set.receivers = o.receivers;
    set.release_time_s = o.release_time_s;
    const std::string path = tmp.file("cal" + std::to_string(j) + ".h5");
    simulate_to_file(o, path, Provenance::current("test"), false);
    set.runs.push_back(calib::load_run(path, calib::CalibrationOptions{}));
  }
  return set;
}

const CalibrationSet& five_drops() {
  static const CalibrationSet set = make_set(test::rig_points(), 500);
  return set;
}

// (estimate - truth)^T C^-1 (estimate - truth) over the antenna coordinates.
double geometry_chi2(const CalibratedGeometry& g, const Geometry& truth) {
  const std::size_t R = truth.rx.size();
  Eigen::VectorXd err(3 + 3 * R);
  err.head<3>() = g.geometry.tx - truth.tx;
  for (std::size_t k = 0; k < R; ++k) err.segment<3>(Eigen::Index(3 + 3 * k)) = g.geometry.rx[k] - truth.rx[k];
  return err.dot(g.covariance_m2.ldlt().solve(err));
}

}  // namespace

TEST_CASE("Calibrate: five drops recover the true geometry and receiver constants within the reported uncertainty") {
  const CalibrationSet& set = five_drops();
  const calib::CalibrationResult r = calib::calibrate(set.runs, calib::CalibrationOptions{});
  INFO(r.report());
  REQUIRE(r.ok);
  REQUIRE(r.rank == r.parameters);
  // 12 antenna coordinates: chi-square(12) exceeds 32.9 with probability 0.1 % (one fixed seed).
  CHECK(geometry_chi2(r.geometry, set.truth) < 32.9);
  // 6 receiver constants, jointly: chi-square(6) exceeds 22.5 with probability 0.1 %.
  double chi2 = 0;
  for (std::size_t k = 0; k < set.truth.rx.size(); ++k) {
    const CalibratedReceiver& c = r.geometry.receivers[k];
    chi2 += std::pow((c.gain - set.receivers[k].gain) / c.gain_sigma, 2) +
            std::pow((c.skew_rad - set.receivers[k].skew_deg * M_PI / 180) / c.skew_sigma_rad, 2);
  }
  CHECK(chi2 < 22.5);
  // 20 um of path moves a located height by ~10 um, 50 x below the lab's 0.5 mm.
  CHECK(calib::worst_drop_path_error_m(r.geometry.geometry, set.truth) < 20e-6);
  // The noise alone is left: the model is the simulator's (reduced chi-square 1 +- a few 1e-3).
  CHECK(r.reduced_chi2 == Approx(1.0).margin(0.05));
  for (const auto& run : r.runs) {
    CHECK(std::abs(run.release_time_s - set.release_time_s) < 5 * run.release_time_sigma_s + 1e-7);
    CHECK(run.outliers < run.points / 100);  // Huber at 4 sigma: Gaussian noise alone passes 99.97 %
  }
}

TEST_CASE("Calibrate: without the tape measure's prior the data alone still bound every antenna, loosely") {
  calib::CalibrationOptions opt;
  opt.prior_sigma_m = 0;
  const calib::CalibrationResult r = calib::calibrate(five_drops().runs, opt);
  INFO(r.report());
  REQUIRE(r.rank == r.parameters);
  // A 10 cm field seen from 1.4 m: ranges and the tx/rx split of the bisectors are known to
  // centimetres only, and the report says so.
  bool loose = false;
  for (const auto& p : r.precision) loose |= p.across_max_m > 5e-3 || p.along_sight_m > 5e-3;
  CHECK(loose);
  // Along that curved valley the linearised sigmas are optimistic (the antennas land several
  // centimetres from the truth, beyond them): what the data do fix is every drop's path change
  // across the field. 50 um of path moves a located height by ~25 um, 20 x below the lab's
  // 0.5 mm (with the prior it is under 20 um, above); the nominal geometry is millimetres off.
  CHECK(calib::worst_drop_path_error_m(r.geometry.geometry, five_drops().truth) < 50e-6);
  CHECK(calib::worst_drop_path_error_m(test::rig_nominal(), five_drops().truth) > 1e-3);
}

TEST_CASE("Calibrate: a burst of interference in one run is down-weighted by the robust loss, not followed") {
  std::vector<calib::CalibrationRun> runs = five_drops().runs;
  calib::CalibrationRun& hit = runs[2];
  const std::size_t R = hit.num_receivers(), n = hit.time_s.size();
  // 2 % of the run's blocks, receiver 1's I, pushed by 30 noise sigmas: a spike train.
  std::size_t spiked = 0;
  for (std::size_t b = n / 3; b < n; b += 50, ++spiked) hit.iq[(b * R + 1) * 2] += 30 * hit.noise_sigma_v[1];
  const calib::CalibrationResult r = calib::calibrate(runs, calib::CalibrationOptions{});
  INFO(r.report());
  // The fit sees every third spike (1500 of the run's blocks are fitted, one in ~3).
  CHECK(r.runs[2].outliers >= spiked / 4);
  CHECK(geometry_chi2(r.geometry, five_drops().truth) < 32.9);  // chi-square(12), 0.1 %
  CHECK(calib::worst_drop_path_error_m(r.geometry.geometry, five_drops().truth) < 20e-6);
}

TEST_CASE("Calibrate: a single drop cannot fix the rotation about its own vertical, and says so") {
  std::vector<calib::CalibrationRun> one{five_drops().runs[0]};
  calib::CalibrationOptions opt;
  opt.prior_sigma_m = 0;
  const calib::CalibrationResult r = calib::calibrate(one, opt);
  INFO(r.report());
  CHECK(r.rank < r.parameters);
  REQUIRE_FALSE(r.undetermined.empty());
  // No antenna coordinate that moves in the null direction gets a confident sigma.
  CHECK_FALSE(std::isfinite(r.geometry.tx_sigma_m.x()));
  CHECK(r.report().find("not determined") != std::string::npos);
  // With the tape measure's prior the same run is determined, no better than the prior.
  const calib::CalibrationResult p = calib::calibrate(one, calib::CalibrationOptions{});
  CHECK(p.rank < p.parameters);  // the rank is the data's
  CHECK(std::isfinite(p.geometry.tx_sigma_m.x()));
  CHECK(p.geometry.tx_sigma_m.norm() > 0.5 * 0.01);
}

TEST_CASE("Calibrate: the plan predicts the precision the calibration reports") {
  const SimOptions rig = test::rig_scene(test::rig_points()[0], 1);
  const calib::CalibrationOptions opt;
  const calib::CalibrationResult plan = calib::predict(calib::plan_runs(rig, test::rig_points(), opt), opt);
  const calib::CalibrationResult real = calib::calibrate(five_drops().runs, opt);
  INFO(plan.report());
  REQUIRE(plan.precision.size() == real.precision.size());
  // Same design, same noise: the sigmas agree to the int16 quantisation's extra noise and the
  // point-sample versus block-mean model (both well under 30 %).
  for (std::size_t a = 0; a < plan.precision.size(); ++a) {
    CHECK(plan.precision[a].along_sight_m == Approx(real.precision[a].along_sight_m).epsilon(0.3));
    CHECK(plan.precision[a].across_max_m == Approx(real.precision[a].across_max_m).epsilon(0.3));
  }
  // Release points clustered within a centimetre determine less than ones spread over +-5 cm.
  std::vector<Vec3> clustered;
  for (const Vec3& p : test::rig_points()) clustered.push_back(Vec3(0.1 * p.x(), 0.1 * p.y(), p.z()));
  calib::CalibrationOptions data_only = opt;
  data_only.prior_sigma_m = 0;
  const auto spread = calib::predict(calib::plan_runs(rig, test::rig_points(), data_only), data_only);
  const auto tight = calib::predict(calib::plan_runs(rig, clustered, data_only), data_only);
  CHECK(tight.precision[0].across_max_m > 2 * spread.precision[0].across_max_m);
}

TEST_CASE("Calibrate: a target moved through known stage positions recovers the geometry and the clock offset") {
  test::TempDir tmp("radar-test-calibrate-stage");
  const calib::StagePath stage = test::rig_stage_path();
  test::write_stage_recording(tmp.file("stage.h5"), stage, 0.002, 700);
  const calib::CalibrationRun run = calib::load_stage_run(tmp.file("stage.h5"), stage, calib::CalibrationOptions{});
  const Geometry truth = test::rig_truth();
  const calib::CalibrationResult r = calib::calibrate({run}, calib::CalibrationOptions{});
  INFO(r.report());
  REQUIRE(r.rank == r.parameters);
  CHECK(geometry_chi2(r.geometry, truth) < 32.9);  // chi-square(12), 0.1 %
  CHECK(std::abs(r.runs[0].release_time_s - 0.002) < 5 * r.runs[0].release_time_sigma_s);
  CHECK(calib::worst_drop_path_error_m(r.geometry.geometry, truth) < 20e-6);
}

TEST_CASE("Calibrate: stage files are read, and bad ones refused naming the line") {
  test::TempDir tmp("radar-test-stage-file");
  auto write = [&](const std::string& text) {
    std::ofstream(tmp.file("s.csv")) << text;
    return tmp.file("s.csv");
  };
  const calib::StagePath s = calib::read_stage_file(write("t_s,x_m,y_m,z_m\n0.1,0,0,0.2\n0.2,0.01,0,0.2\n"));
  REQUIRE(s.time_s.size() == 2);
  CHECK(s.at(0.15).x() == Approx(0.005));
  CHECK(s.at(0.0) == s.position_m.front());
  CHECK_THROWS_WITH(calib::read_stage_file(write("t_s,x_m,y_m,z_m\n0.1,0,0,0.2\n0.1,0,0,0.3\n")),
                    Catch::Contains("line 3") && Catch::Contains("does not increase"));
  CHECK_THROWS_WITH(calib::read_stage_file(write("t_s,x_m,y_m,z_m\n0.1,0,zero,0.2\n")), Catch::Contains("line 2"));
  CHECK_THROWS_WITH(calib::read_stage_file(write("t_s,x_m,y_m,z_m\n0.1,0,0,0.2\n")), Catch::Contains("two rows"));
}

TEST_CASE("Calibrate: bad sets are refused with the run named") {
  std::vector<calib::CalibrationRun> runs{five_drops().runs[0], five_drops().runs[1]};
  runs[1].nominal.rx.pop_back();
  runs[1].iq_start.pop_back();
  CHECK_THROWS_WITH(calib::calibrate(runs, calib::CalibrationOptions{}), Catch::Contains("one rig"));
  runs[1] = five_drops().runs[1];
  runs[1].nominal.tx.x() += 0.01;
  CHECK_THROWS_WITH(calib::calibrate(runs, calib::CalibrationOptions{}),
                    Catch::Contains(runs[1].name) && Catch::Contains("one nominal geometry"));
  CHECK_THROWS_AS(calib::calibrate({}, calib::CalibrationOptions{}), ConfigError);
  CHECK_THROWS_WITH(calib::calibrate({}, calib::CalibrationOptions{}), Catch::Contains("no runs given"));
  calib::CalibrationOptions bad;
  bad.prior_sigma_m = -1;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("calibrate.prior_sigma_m"));
  // A release point below contact: no free fall to calibrate with.
  test::TempDir tmp("radar-test-calibrate-bad");
  SimOptions o = test::rig_scene(Vec3(0, 0, 0.2), 3);
  o.scene.initial_position_m.z() = o.scene.contact_z_m() + 0.002;
  o.duration_s = 0.3;
  simulate_to_file(o, tmp.file("low.h5"), Provenance::current("test"), false);
  CHECK_THROWS_WITH(calib::load_run(tmp.file("low.h5"), calib::CalibrationOptions{}),
                    Catch::Contains("low.h5") && Catch::Contains("free fall"));
}
