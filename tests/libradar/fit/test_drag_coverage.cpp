// The drag law's sigmas cover its errors (issue 20, item 16): over many simulated runs with
// random drag laws, heights (a quarter released at the surface), SNRs and receivers, the
// reported sigmas of gamma, kappa and z_max must be as large as the errors they describe, in
// the default mode (whose result has no joint fit's depth scale) as in the accurate one.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "libradar/files/drag_io.h"
#include "libradar/files/result_file.h"
#include "libradar/fit/drag_fit.h"
#include "libradar/process/pipeline.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;
using test::Pulls;

namespace {

// One run of the bundled rig: its drag law, height, SNR and receivers drawn; long enough to
// rest 0.1 s after the stop (the fit takes 20 ms of it).
SimOptions random_run(std::mt19937_64& rng, std::uint64_t seed) {
  std::uniform_real_distribution<double> u(0, 1);
  const double height = u(rng) < 0.25 ? 0.0 : 0.02 + 0.28 * u(rng);
  SimOptions o = test::sample_scene(height, seed);
  o.gamma_kg_per_m = 0.003 * std::pow(10.0, u(rng));  // 0.003 to 0.03 kg/m
  o.kappa_n_per_m = std::pow(6.0, u(rng));            // 1 to 6 N/m
  o.snr_db = 20 + 20 * u(rng);
  o.receivers.clear();
  for (std::size_t k = 0; k < o.geometry.rx.size(); ++k)
    o.receivers.push_back({0.8 + 0.45 * u(rng), 20 * (u(rng) - 0.5), 0.8 * (u(rng) - 0.5), 0.8 * (u(rng) - 0.5),
                           2 * M_PI * u(rng)});
  o.duration_s = 3;
  const double stop = MotionModel(o).stop_time_s();
  o.duration_s = (stop > 0 ? stop : 0.6) + 0.1;
  return o;
}


}  // namespace

// Hidden ([.coverage], run it with `test_libradar "[coverage]"`, 45 s): it fails today, and
// says by how much (docs/reliability.md, "Honest numbers"): kappa's sigma misses a bias of
// 1e-4 to 6e-4 of kappa (low, with gamma high) in dropped runs that is not the smoothing's
// (the same with a 0.5 ms window), and z_max's sigma is twice its error.
TEST_CASE("DragFit: the sigmas of gamma, kappa and z_max cover the errors over 200 random runs", "[.coverage]") {
  // The criteria of tests/libradar/process/test_coverage.cpp: the pulls' RMS within 0.7 to
  // 1.3, and the fractions within 2 and 3 sigma at least the Gaussian's (95.45 %, 99.73 %) less
  // two binomial sigmas over the runs (200: 92.5 % and 99.0 %). Every fourth run in accurate
  // mode, the rest in the default fast mode.
  constexpr int kRuns = 200;
  test::TempDir tmp("radar-test-drag-coverage");
  std::mt19937_64 rng(20261223);
  Pulls gamma, kappa, z_max;
  int refused = 0;
  for (int run = 0; run < kRuns; ++run) {
    const SimOptions o = random_run(rng, 3000 + std::uint64_t(run));
    const MotionModel truth(o);
    simulate_to_file(o, tmp.file("run.h5"), Provenance::current("test"), true);
    const auto mode = run % 4 == 3 ? ProcessOptions::Mode::Accurate : ProcessOptions::Mode::Fast;
    DragFitResult r;
    try {
      const ProcessResult pr = process_recording(tmp.file("run.h5"), ProcessOptions::preset(mode));
      write_result(tmp.file("result.h5"), pr, Provenance::current("test"), tmp.file("run.h5"), true);
      r = fit_drag(penetration_from_result(tmp.file("result.h5")), DragFitOptions{});
    } catch (const std::runtime_error& e) {
      ++refused;  // refused with a reason: no number, so no wrong one
      continue;
    }
    INFO("run " << run << ": " << r.message);
    REQUIRE(r.gamma_sigma > 0);
    gamma.p.push_back((r.gamma_kg_per_m - o.gamma_kg_per_m) / r.gamma_sigma);
    kappa.p.push_back((r.kappa_n_per_m - o.kappa_n_per_m) / r.kappa_sigma);
    z_max.p.push_back((r.z_max_m - truth.z_max_m()) / r.z_max_sigma_m);
  }
  CHECK(refused <= kRuns / 50);
  const auto least = [&](double gaussian) { return gaussian - 2 * std::sqrt(gaussian * (1 - gaussian) / kRuns); };
  for (const auto& [name, p] : {std::pair<const char*, const Pulls&>{"gamma", gamma}, {"kappa", kappa}, {"z_max", z_max}}) {
    INFO(name << ": " << p.p.size() << " pulls, RMS " << p.rms() << ", within 2: " << p.within(2) << ", within 3: "
              << p.within(3));
    CHECK(p.within(2) >= least(0.9545));
    CHECK(p.within(3) >= least(0.9973));
    CHECK(p.rms() >= 0.7);
    CHECK(p.rms() <= 1.3);
    WARN(name << ": RMS " << p.rms() << ", within 2: " << p.within(2) << ", within 3: " << p.within(3));
  }
}
