// The bed's index from the receivers' disagreement: a simulated drop into beads of n = 1.03,
// processed, then the index estimated from the paths with the scene's index forgotten.
#include <catch2/catch.hpp>

#include <cmath>

#include "libradar/locate/bed_index.h"
#include "libradar/phase/smoothing.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {
// The sample drop into beads of index n, simulated into tmp.
std::string drop_into(double n, std::uint64_t seed, const test::TempDir& tmp, SimOptions& o) {
  o = test::sample_scene(0.2, seed);
  o.scene.bed_refractive_index = n;
  const std::string rec = tmp.file("drop.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  return rec;
}
}  // namespace

TEST_CASE("BedIndex: the index of the beads is recovered from the paths, within its sigma") {
  test::TempDir tmp("radar-test-bed-index");
  SimOptions o;
  const std::string rec = drop_into(1.03, 401, tmp, o);
  const ProcessResult r = process_recording(rec, ProcessOptions{});
  const Trajectory& t = r.trajectory;
  Scene unknown = o.scene;
  unknown.bed_refractive_index = 1.0;
  LocateOptions lo;
  lo.vertical = true;
  // Smoothed path noise: lambda / (2 pi sqrt(2 SNR)) times the 2 ms window's gain, with 20
  // output samples per window between independent values.
  const double sigma = 0.03 / (2 * M_PI) / std::sqrt(2 * std::pow(10.0, o.snr_db / 10)) *
                       SavitzkyGolay(200, 2).noise_gain();
  const BedIndexResult b =
      estimate_bed_index(o.geometry, unknown, lo, t.path_m.data(), t.position_m.data(), t.size(), sigma, 20, {});
  INFO(b.message);
  REQUIRE(b.ok);
  CHECK(b.samples > 100);
  // Within 4 sigma of the truth (the IQ fit's systematic micrometres are not in sigma), and
  // the sigma itself says the index is determined to better than a percent.
  CHECK(std::abs(b.index - 1.03) < 4 * b.sigma + 1e-4);
  CHECK(b.sigma < 0.01);
}

TEST_CASE("BedIndex: too few samples in the bed and bad options are refused by name") {
  const Geometry g = test::bundled_geometry();
  Scene sc;
  std::vector<Vec3> p(50, Vec3(0, 0, 0.1));  // all above the surface
  std::vector<double> paths(150, 1.0);
  const BedIndexResult b = estimate_bed_index(g, sc, LocateOptions{}, paths.data(), p.data(), 50, 1e-5, 1, {});
  CHECK_FALSE(b.ok);
  CHECK_THAT(b.message, Catch::Contains("too few"));
  BedIndexOptions bad;
  bad.max_index = 0.9;
  CHECK_THROWS_WITH(estimate_bed_index(g, sc, LocateOptions{}, paths.data(), p.data(), 50, 1e-5, 1, bad),
                    Catch::Contains("bed_index.max_index"));
}

TEST_CASE("BedIndex: radar process --estimate-bed-index finds the beads' index and locates with it") {
  test::TempDir tmp("radar-test-bed-index");
  SimOptions o;
  const std::string rec = drop_into(1.05, 402, tmp, o);
  ProcessOptions po;
  po.estimate_bed_index = ProcessOptions::Declared::Yes;
  const ProcessResult r = process_recording(rec, po);
  CHECK(r.bed_index == Approx(1.05).margin(4 * r.bed_index_sigma + 1e-4));  // as above
  CHECK(r.bed_index_sigma > 0);
  CHECK(test::z_rmse_m(r.trajectory, RecordingReader(rec).read_truth()) < 5e-5);  // the default rung's bound
}

TEST_CASE("BedIndex: a scene declaring bed_index_model estimate has its index estimated by default") {
  test::TempDir tmp("radar-test-bed-index");
  SimOptions o;
  const std::string rec = drop_into(1.03, 403, tmp, o);
  // The lab knows the beads slow the wave but not by how much: the recording declares the
  // index to be estimated, with 1.0 (no bed) as its first guess, and the drop vertical (in auto,
  // the wrong first index's misfit would send it to the free 3-D model, where 3 receivers leave
  // no disagreement to estimate from).
  test::mutate(rec, [](h5::Node& f) {
    const h5::Node scene = h5::open_group(f, "scene");
    h5::write_double_attr(scene, "bed_refractive_index", 1.0);
    h5::write_string_attr(scene, "bed_index_model", "estimate");
    h5::write_string_attr(scene, "motion_model", "vertical");
  });
  REQUIRE(RecordingReader(rec).info().scene.bed_index_model == "estimate");
  const Truth truth = RecordingReader(rec).read_truth();
  const ProcessResult r = process_recording(rec, ProcessOptions{});
  CHECK(r.bed_index == Approx(1.03).margin(4 * r.bed_index_sigma + 1e-4));  // as above
  const double estimated = test::z_rmse_m(r.trajectory, truth);
  ProcessOptions known;  // the CLI's --bed-index known: the declared 1.0 as given
  known.estimate_bed_index = ProcessOptions::Declared::No;
  const ProcessResult k = process_recording(rec, known);
  CHECK(k.bed_index == 0);
  const double ignored = test::z_rmse_m(k.trajectory, truth);
  INFO("z RMSE: estimated " << estimated << " m, index ignored " << ignored << " m");
  CHECK(estimated < 5e-5);          // the default rung's bound
  CHECK(ignored > 20 * estimated);  // ~2 mm of false depth at 9 cm (DESIGN.md §3)
}
