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


// The pulls of gamma, kappa and z_max over `runs` random runs (seeded as before), every
// fourth in accurate mode and the rest in the default fast mode, the joint vertical fit as
// `joint` says; the releases at the surface also apart (their errors are of another kind).
struct Coverage {
  Pulls gamma, kappa, z_max, surface_gamma, surface_kappa;
  int refused = 0;
};

Coverage coverage_runs(int runs, ProcessOptions::JointFit joint) {
  test::TempDir tmp("radar-test-drag-coverage");
  std::mt19937_64 rng(20261223);
  Coverage c;
  for (int run = 0; run < runs; ++run) {
    const SimOptions o = random_run(rng, 3000 + std::uint64_t(run));
    const MotionModel truth(o);
    simulate_to_file(o, tmp.file("run.h5"), Provenance::current("test"), true);
    ProcessOptions po = ProcessOptions::preset(run % 4 == 3 ? ProcessOptions::Mode::Accurate : ProcessOptions::Mode::Fast);
    po.joint_fit = joint;
    DragFitResult r;
    try {
      const ProcessResult pr = process_recording(tmp.file("run.h5"), po);
      write_result(tmp.file("result.h5"), pr, Provenance::current("test"), tmp.file("run.h5"), true);
      r = fit_drag(penetration_from_result(tmp.file("result.h5")), DragFitOptions{});
    } catch (const std::runtime_error& e) {
      ++c.refused;  // refused with a reason: no number, so no wrong one
      continue;
    }
    INFO("run " << run << ": " << r.message);
    REQUIRE(r.gamma_sigma > 0);
    c.gamma.add((r.gamma_kg_per_m - o.gamma_kg_per_m) / r.gamma_sigma);
    c.kappa.add((r.kappa_n_per_m - o.kappa_n_per_m) / r.kappa_sigma);
    c.z_max.add((r.z_max_m - truth.z_max_m()) / r.z_max_sigma_m);
    if (o.scene.initial_position_m.z() == o.scene.contact_z_m())
      c.surface_gamma.add(c.gamma.p.back()), c.surface_kappa.add(c.kappa.p.back());
  }
  return c;
}

// The criteria of tests/libradar/process/test_coverage.cpp: the pulls' RMS within 0.7 to 1.3,
// and the fractions within 2 and 3 sigma at least the Gaussian's (95.45 %, 99.73 %) less two
// binomial sigmas over the runs (200: 92.5 % and 99.0 %).
void check_coverage(const Coverage& c, int runs) {
  CHECK(c.refused <= runs / 50);
  const auto least = [&](double gaussian) { return gaussian - 2 * std::sqrt(gaussian * (1 - gaussian) / runs); };
  for (const auto& [name, p] : {std::pair<const char*, const Pulls&>{"gamma", c.gamma}, {"kappa", c.kappa}, {"z_max", c.z_max}}) {
    INFO(name << ": " << p.p.size() << " pulls, RMS " << p.rms() << ", within 2: " << p.within(2) << ", within 3: "
              << p.within(3));
    CHECK(p.within(2) >= least(0.9545));
    CHECK(p.within(3) >= least(0.9973));
    CHECK(p.rms() >= 0.7);
    CHECK(p.rms() <= 1.3);
    WARN(name << ": RMS " << p.rms() << ", within 2: " << p.within(2) << ", within 3: " << p.within(3));
  }
  WARN("at the surface (" << c.surface_gamma.p.size() << " runs): gamma's RMS " << c.surface_gamma.rms() << ", kappa's "
                          << c.surface_kappa.rms());
}

// The mean and its standard error.
std::pair<double, double> mean_and_error(const std::vector<double>& x) {
  double m = 0, s2 = 0;
  for (double v : x) m += v / double(x.size());
  for (double v : x) s2 += (v - m) * (v - m) / double(x.size() - 1);
  return {m, std::sqrt(s2 / double(x.size()))};
}

}  // namespace

// 35 s each. Measured (seed 20261223, 200 runs): the default mode gives gamma's pulls an RMS
// of 0.94 (96 % within 2, 100 % within 3), kappa's 0.92 (96 %, 99.5 %), z_max's 0.97 (96.5 %,
// 99 %); the joint fit in every run 0.92, 0.89, 0.96. Before the trajectory's error modes
// (each source's own height pattern, /trajectory/z_error_modes_m) were carried, one error of
// each depth's sigma and one sign gave kappa 1.35 (89.5 %, 96.5 %): a phase ripple moves kappa
// more than its envelope does; and the joint fit's depth scale on top made gamma's and z_max's
// sigmas three and six times their errors (RMS 0.36, 0.17).
TEST_CASE("DragFit: the sigmas of gamma, kappa and z_max cover the errors over 200 random runs") {
  constexpr int kRuns = 200;
  check_coverage(coverage_runs(kRuns, ProcessOptions::JointFit::Auto), kRuns);
}

TEST_CASE("DragFit: with the joint fit in every run, the sigmas cover the errors over 200 random runs") {
  constexpr int kRuns = 200;
  check_coverage(coverage_runs(kRuns, ProcessOptions::JointFit::Always), kRuns);
}

// The surface release's gamma bias (issue 20, item 16: under 2 %) and its cause, the
// receivers' own IQ fits on a fall of two turns: measured over 40 seeds at 33 dB, the joint
// fit (the default mode's below joint_fit_below_turns) -0.72 % (+-0.34 %); the receivers' own
// fits gave +1.97 % (+-0.22 %). 15 s.
TEST_CASE("DragFit: a release at the surface gives gamma within 2 % over 40 seeds") {
  constexpr int kSeeds = 40;
  test::TempDir tmp("radar-test-drag-surface");
  std::vector<double> error;
  for (int s = 0; s < kSeeds; ++s) {
    SimOptions o = test::sample_scene(0.0, 500 + std::uint64_t(s));
    o.snr_db = 33;
    o.duration_s = MotionModel(o).stop_time_s() + 0.1;
    simulate_to_file(o, tmp.file("run.h5"), Provenance::current("test"), true);
    const ProcessResult pr = process_recording(tmp.file("run.h5"), ProcessOptions::preset(ProcessOptions::Mode::Fast));
    write_result(tmp.file("result.h5"), pr, Provenance::current("test"), tmp.file("run.h5"), true);
    const DragFitResult r = fit_drag(penetration_from_result(tmp.file("result.h5")), DragFitOptions{});
    error.push_back(r.gamma_kg_per_m / o.gamma_kg_per_m - 1);
  }
  const auto [bias, se] = mean_and_error(error);
  INFO("gamma " << 100 * bias << " % +- " << 100 * se << " % over " << kSeeds << " seeds");
  // The bias is under 2 % when the mean is, by more than two of its standard errors (a 2 %
  // bias passes by chance once in 44).
  CHECK(std::abs(bias) + 2 * se < 0.02);
}
