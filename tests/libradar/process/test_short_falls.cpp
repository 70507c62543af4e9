// Short falls (issue 19, item 7): the impact speed is measured (the free fall's fit) when the
// fall is long enough to fit, else derived from the declared release height, said so in the
// result (/impact speed_source) and in the run's warnings, its sigma the declared height's.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/process/pipeline.h"
#include "tests/support.h"

using namespace radar;

namespace {

struct Run {
  ImpactResult impact;
  std::vector<std::string> diagnostics;
  double truth_mps = 0;  // the simulated impact speed
  double pull() const { return (impact.speed_mps - truth_mps) / impact.speed_sigma_mps; }
  bool warned() const {
    for (const auto& d : diagnostics)
      if (d.find("speed not measured, derived from the declared release height") != std::string::npos) return true;
    return false;
  }
};

// The bundled drop released h_true above contact, 0.1 s of penetration recorded; the
// recording's scene declares h_declared (the height the lab measured).
Run drop(double h_declared, double h_true, std::uint64_t seed, const ProcessOptions& po) {
  SimOptions o = test::bundled_sim();
  const double zc = o.scene.contact_z_m();
  o.scene.initial_position_m.z() = zc + h_true;
  o.seed = seed;
  o.duration_s = o.release_time_s + std::sqrt(2 * h_true / o.scene.gravity_mps2) + 0.1;
  test::TempDir tmp("radar-test-short");
  const std::string rec = tmp.file("run.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  if (h_declared != h_true)
    test::mutate(rec, [&](h5::Node& f) {
      H5Adelete_by_name(f.id(), "scene", "initial_position_m", H5P_DEFAULT);
      const Vec3 p(o.scene.initial_position_m.x(), o.scene.initial_position_m.y(), zc + h_declared);
      h5::write_doubles_attr(h5::open_group(f, "scene"), "initial_position_m", p.data(), 3);
    });
  Run r;
  ProcessResult res = process_recording(rec, po);
  r.impact = res.impact, r.diagnostics = std::move(res.diagnostics);
  r.truth_mps = RecordingReader(rec).read_truth().impact_speed_mps;
  return r;
}

struct Pulls {
  int outside_3sigma = 0, runs = 0;
  double rms = 0;
};

// Pulls of `seeds` drops of height h, each measured ("fit", no warning).
Pulls measured_pulls(double h, int seeds, std::uint64_t first_seed, const ProcessOptions& po) {
  Pulls p;
  for (int s = 0; s < seeds; ++s) {
    const Run r = drop(h, h, first_seed + std::uint64_t(s), po);
    INFO("height " << h << " seed " << first_seed + s << ": " << r.impact.method);
    REQUIRE(r.impact.found);
    CHECK(r.impact.speed_source == "fit");
    CHECK_FALSE(r.warned());
    p.outside_3sigma += std::abs(r.pull()) > 3;
    p.rms += r.pull() * r.pull() / seeds;
    ++p.runs;
  }
  p.rms = std::sqrt(p.rms);
  return p;
}

}  // namespace

TEST_CASE("Pipeline: short falls of 1 mm to 1 cm are measured, their sigma covers the error over 50 seeds") {
  const ProcessOptions fast = ProcessOptions::preset(ProcessOptions::Mode::Fast);
  for (double h : {0.001, 0.002, 0.005, 0.01}) {
    const Pulls p = measured_pulls(h, 50, 7001, fast);
    INFO("height " << h << ": pull RMS " << p.rms << ", " << p.outside_3sigma << " of 50 beyond 3 sigma");
    // An honest sigma leaves 0.27 % of the runs beyond 3 sigma: more than 2 of 50 has a
    // probability of 3e-4. Before the rest's noise floor the 1 mm falls (3 points, 1 degree of
    // freedom) had 9 of 40 beyond, pulls up to 36.
    CHECK(p.outside_3sigma <= 2);
    // Measured (these seeds): pull RMS 0.82 at 1 mm, 0.92 at 2 mm, 1.29 at 5 mm (1 beyond 3
    // sigma), 1.11 at 1 cm; other seeds up to 1.45 at 5 mm. Above 1 (1 +- 0.1 for 50 honest
    // pulls) by a bias of up to about 1 sigma common to all seeds: the fast mode's
    // per-receiver IQ fits (the joint fit leaves none: RMS 1.0-1.15). sqrt(1 + 1.3^2) = 1.64;
    // 2 bounds it.
    CHECK(p.rms < 2.0);
  }
}

TEST_CASE("Pipeline: a 2 cm fall is measured, its sigma covers the error with the joint IQ fit") {
  // The fast mode's per-receiver IQ fits bias a 2 cm fall's speed by about 1.5 sigma (pull RMS
  // 1.9, 3 of these 50 beyond 3 sigma; with the true gains and skews known, the circle fits
  // alone, still 1.7): the joint fit of all receivers with the motion, which the accurate mode
  // runs and --joint-fit always adds to the fast one, leaves none (RMS 1.15 on these seeds).
  ProcessOptions fast = ProcessOptions::preset(ProcessOptions::Mode::Fast);
  for (int s = 0; s < 50; ++s) {  // the fast mode's: measured, not declared
    const Run r = drop(0.02, 0.02, 7001 + std::uint64_t(s), fast);
    CHECK(r.impact.speed_source == "fit");
    CHECK_FALSE(r.warned());
  }
  fast.joint_fit = ProcessOptions::JointFit::Always;
  const Pulls p = measured_pulls(0.02, 50, 7001, fast);
  INFO("pull RMS " << p.rms << ", " << p.outside_3sigma << " of 50 beyond 3 sigma");
  CHECK(p.outside_3sigma <= 2);  // as above
  CHECK(p.rms < 1.3);            // 1 +- 0.1 for 50 honest pulls: 3 of those
}

TEST_CASE("Pipeline: short falls in accurate mode, a few seeds, inside 3 sigma") {
  const ProcessOptions accurate = ProcessOptions::preset(ProcessOptions::Mode::Accurate);
  for (double h : {0.001, 0.005, 0.01, 0.02})
    for (int s = 1; s <= 3; ++s) {
      const Run r = drop(h, h, 7100 + s, accurate);
      INFO("height " << h << " seed " << s << ": pull " << r.pull());
      CHECK(r.impact.speed_source == "fit");
      // 3 sigma of an honest sigma: each of these 12 runs inside with probability 99.7 %.
      CHECK(std::abs(r.pull()) < 3);
    }
}

TEST_CASE("Pipeline: a release at or just above the surface: the speed from the declared height, said so") {
  const ProcessOptions fast = ProcessOptions::preset(ProcessOptions::Mode::Fast);
  const double g = test::bundled_sim().scene.gravity_mps2;
  const double sigma_h = Scene::kDefaultInitialPositionSigma_m;
  {  // released exactly as declared, at the surface
    const Run r = drop(0.0, 0.0, 7201, fast);
    REQUIRE(r.impact.found);
    CHECK(r.impact.speed_source == "declared_height");
    CHECK(r.warned());
    // Against the simulated truth, not only the declared 0: a speed taken from the rest's
    // jitter or a fit of no flight would pass a check of the declared height's formula.
    CHECK(r.truth_mps == Approx(0.0).margin(1e-12));
    CHECK(std::abs(r.impact.speed_mps - r.truth_mps) < 1e-12);
    // Not 0 and not g sigma_h / v (infinite at v = 0): the speed of a fall of one sigma_h.
    CHECK(r.impact.speed_sigma_mps == Approx(std::sqrt(2 * g * sigma_h)).epsilon(1e-12));
    CHECK(r.impact.speed_sigma_from_height_mps == r.impact.speed_sigma_mps);
  }
  // The lab's height is off by its own uncertainty: the true release height drawn from the
  // declared one's distribution (not below the surface, where the sphere would rest on the
  // bed). 0.3 mm lies below the fit's threshold (0.8-0.9 mm here: a 13 ms fall, the detected
  // start ~3 ms late, two guards of 2 ms and three independent 2 ms points).
  std::mt19937_64 rng(7300);
  std::normal_distribution<double> off(0.0, sigma_h);
  for (double h : {0.0, 0.0003}) {
    int outside = 0;
    for (int s = 1; s <= 50; ++s) {
      const double h_true = std::max(h + off(rng), 0.0);
      const Run r = drop(h, h_true, 7400 + s, fast);
      INFO("declared " << h << ", true " << h_true << ": " << r.impact.speed_mps << " +- " << r.impact.speed_sigma_mps);
      REQUIRE(r.impact.found);
      CHECK(r.impact.speed_source == "declared_height");
      CHECK(r.warned());
      CHECK(r.impact.speed_mps == Approx(std::sqrt(2 * g * h)).epsilon(1e-12));
      outside += std::abs(r.pull()) > 3;
    }
    // The error is sqrt(2 g h_true) - sqrt(2 g h): within 3 sigma while |h_true - h| is within
    // about 3 sigma_h (the half-width of the interval over h -+ sigma_h, a concave function:
    // a little less on the low side near 0), so as often as 3 sigma_h holds a Gaussian: more
    // than 2 of 50 beyond has a probability below 1e-3. The old sigma (the rest's velocity
    // scatter, 0.0055 m/s) had most of them beyond.
    INFO("declared " << h << ": " << outside << " of 50 beyond 3 sigma");
    CHECK(outside <= 2);
  }
}

TEST_CASE("Pipeline: the batch mode measures falls down to 0.1 mm, the declared height below its shortest flight") {
  const ProcessOptions batch = ProcessOptions::preset(ProcessOptions::Mode::Batch);
  const Run fit = drop(0.0001, 0.0001, 7501, batch);
  CHECK(fit.impact.speed_source == "fit");
  CHECK(fit.impact.method == "batch trajectory fit (g known)");
  CHECK_FALSE(fit.warned());
  CHECK(std::abs(fit.pull()) < 3);  // measured 0.4 (0.0441 +- 0.0006 m/s against 0.0443)
  const Run surface = drop(0.0, 0.0, 7502, batch);  // no flight to fit: the per-sample impact stands
  CHECK(surface.impact.speed_source == "declared_height");
  CHECK(surface.warned());
  // Its speed against the truth (0 here) within 3 of its sigma, sqrt(2 g sigma_h) (above).
  CHECK(std::abs(surface.pull()) < 3);
}
