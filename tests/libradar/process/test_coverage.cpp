// Uncertainty that covers the error (issue 19, item 8): over many simulated runs with random
// rigs, receivers, SNRs and drop heights, the reported sigmas of the impact speed and of the
// heights (/trajectory/position_sigma_m) must be as large as the errors they describe -
// neither a small sigma on a wrong number nor a sigma so large it says nothing.
#include <catch2/catch.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;
using test::Pulls;

namespace {

// A lab's rig: the bundled one, or the transmitter and 3 to 6 receivers on one side of the
// bed within +-17 degrees of one azimuth, 1.3 to 1.8 m from its axis, 0.5 to 1 m high (lower
// antennas see a 0.3 m fall end-on: docs/processing.md, "Locating through the bed").
Geometry random_rig(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  if (u(rng) < 0.4) return test::bundled_geometry();
  const double az0 = 2 * M_PI * u(rng);
  const auto antenna = [&] {
    const double az = az0 + 0.6 * (u(rng) - 0.5), r = 1.3 + 0.5 * u(rng), h = 0.5 + 0.5 * u(rng);
    return Vec3(r * std::cos(az), r * std::sin(az), h);
  };
  Geometry g;
  g.tx = antenna();
  const int receivers = 3 + int(4 * u(rng));
  for (int k = 0; k < receivers; ++k) g.rx.push_back(antenna());
  return g;
}

// One run: the rig, its receivers' IQ imbalance and offsets, the SNR and the height drawn.
SimOptions random_run(std::mt19937_64& rng, std::uint64_t seed) {
  std::uniform_real_distribution<double> u(0, 1);
  SimOptions o = test::sample_scene(0.05 + 0.25 * u(rng), seed);
  o.duration_s = o.release_time_s + std::sqrt(2 * (o.scene.initial_position_m.z() - o.scene.contact_z_m()) / 9.81) + 0.05;
  o.geometry = random_rig(rng);
  o.snr_db = 15 + 25 * u(rng);
  o.receivers.clear();
  for (std::size_t k = 0; k < o.geometry.rx.size(); ++k)
    o.receivers.push_back({0.8 + 0.45 * u(rng), 20 * (u(rng) - 0.5), 0.8 * (u(rng) - 0.5), 0.8 * (u(rng) - 0.5),
                           2 * M_PI * u(rng)});
  return o;
}

double interpolate_z(const Truth& truth, double t) {
  const auto it = std::lower_bound(truth.time_s.begin(), truth.time_s.end(), t);
  const std::size_t i = std::clamp<std::size_t>(std::size_t(it - truth.time_s.begin()), 1, truth.time_s.size() - 1);
  const double f = (t - truth.time_s[i - 1]) / (truth.time_s[i] - truth.time_s[i - 1]);
  return (1 - f) * truth.position_m[i - 1].z() + f * truth.position_m[i].z();
}


// One bench effect a scene might not declare, at a strength the issue names (docs/scene.md
// `bench`): 0 drifting offsets (5-20 % of the amplitude), 1 wandering ones, 2 an echo plane
// (<= 10 %), 3 crosstalk (<= 3 %), 4 carrier drift (<= 100 ppm/s).
const char* add_effect(std::mt19937_64& rng, SimOptions& o) {
  std::uniform_real_distribution<double> u(0, 1);
  const std::size_t R = o.geometry.rx.size();
  switch (int(5 * u(rng))) {
    case 0:
      o.bench.receivers.resize(R);
      for (auto& r : o.bench.receivers) {
        const double a = (0.05 + 0.15 * u(rng)) * (u(rng) < 0.5 ? -1 : 1);
        r.dc_drift_i = {a, -0.3 * a}, r.dc_drift_q = {0.5 * a * (2 * u(rng) - 1)};
      }
      return "drift";
    case 1:
      o.bench.receivers.resize(R);
      for (auto& r : o.bench.receivers) r.dc_walk_per_sqrt_s = 0.05 * u(rng);
      return "walk";
    case 2: {
      const double az = 2 * M_PI * u(rng);
      const Vec3 n(std::cos(az), std::sin(az), 0);
      o.bench.echo_planes.push_back({-(0.3 + 0.3 * u(rng)) * n, n, 0.1 * u(rng), 2 * M_PI * u(rng)});
      return "echo";
    }
    case 3:
      o.bench.crosstalk = 0.03 * u(rng), o.bench.crosstalk_phase_rad = 2 * M_PI * u(rng);
      return "crosstalk";
    default:
      o.bench.carrier_drift_ppm_per_s = 200 * (u(rng) - 0.5);
      return "carrier";
  }
}

struct Coverage {
  Pulls speed, height;
  int refused = 0;
  std::vector<std::string> beyond_3;  // runs with an error beyond 3 sigma
};

// kRuns random runs, every fourth in accurate mode, the rest in the default fast mode; heights
// at 8 times spread over each fall (release + 5 ms to 2 ms before contact). With effects, a
// third of the runs get one bench effect, and its pulls are counted under its name too.
std::map<std::string, Coverage> coverage(int runs, bool effects) {
  constexpr int kHeightsPerRun = 8;
  test::TempDir tmp("radar-test-coverage");
  std::mt19937_64 rng(effects ? 20261223 : 20261222);
  std::map<std::string, Coverage> out;
  for (int run = 0; run < runs; ++run) {
    SimOptions o = random_run(rng, 1000 + std::uint64_t(run));
    const char* effect = effects && run % 3 == 0 ? add_effect(rng, o) : "nominal";
    const std::string file = tmp.file("run.h5");
    simulate_to_file(o, file, Provenance::current("test"), true);
    const Truth truth = RecordingReader(file).read_truth();
    const auto mode = run % 4 == 3 ? ProcessOptions::Mode::Accurate : ProcessOptions::Mode::Fast;
    std::vector<Coverage*> into{&out["all"]};
    if (effects) into.push_back(&out[effect]);
    ProcessResult r;
    try {
      r = process_recording(file, ProcessOptions::preset(mode));
    } catch (const std::runtime_error& e) {
      for (Coverage* c : into) ++c->refused;  // refused with a reason: no number, so no wrong one
      continue;
    }
    const double dv = r.impact.speed_mps - truth.impact_speed_mps;
    INFO("run " << run << ": " << o.geometry.rx.size() << " receivers, " << o.snr_db << " dB, " << effect << ", model "
                << r.motion_model);
    REQUIRE(r.impact.speed_sigma_mps > 0);
    for (Coverage* c : into) c->speed.add(dv / r.impact.speed_sigma_mps);
    const Trajectory& tr = r.trajectory;
    REQUIRE(tr.position_sigma_m.size() == tr.size());
    double hp2 = 0;
    int hn = 0;
    const double t0 = truth.release_time_s + 5e-3, t1 = truth.contact_time_s - 2e-3;
    for (int h = 0; h < kHeightsPerRun; ++h) {
      const double t = t0 + (t1 - t0) * (h + 0.5) / kHeightsPerRun;
      const std::size_t j = std::size_t(std::lower_bound(tr.time_s.begin(), tr.time_s.end(), t) - tr.time_s.begin());
      if (j >= tr.size()) continue;
      const double pull = (tr.position_m[j].z() - interpolate_z(truth, tr.time_s[j])) / tr.position_sigma_m[j].z();
      for (Coverage* c : into) c->height.add(pull);
      hp2 += pull * pull, ++hn;
    }
    if (effects && (std::abs(dv / r.impact.speed_sigma_mps) > 3 || hp2 > 9 * hn))  // what to look at first
      out[effect].beyond_3.push_back(fmt::format(
          "run {}: {} receivers, {:.0f} dB, {:.2f} m, {}, {}: speed pull {:.1f}, heights' pull RMS {:.1f}", run,
          o.geometry.rx.size(), o.snr_db, o.scene.initial_position_m.z(),
          mode == ProcessOptions::Mode::Fast ? "fast" : "accurate", r.motion_model, dv / r.impact.speed_sigma_mps,
          std::sqrt(hp2 / std::max(hn, 1))));
  }
  return out;
}

// The criteria: |error| / sigma within 2 for at least 95 % and within 3 for at least
// 99.5 %, the pulls' RMS between 0.7 and 1.3 (1 when the sigma is right; a sigma 30 % too
// small or too large falls outside). A right sigma puts 95.45 % within 2 and 99.73 % within 3
// on average, and a finite number of runs scatters about that: the fractions are checked
// against the Gaussian's less two binomial sigmas over the runs (within 2: 93.4 % over 400
// runs; the heights, 8 per run and correlated within one, counted as one per run), which a
// sigma 10 % too small fails.
void check_coverage(const std::string& name, const Coverage& c, int runs) {
  // A refusal is honest, but a toolkit that refuses often is no instrument: at most 2 %.
  CHECK(c.refused <= runs / 50);
  const auto least = [&](double gaussian) { return gaussian - 2 * std::sqrt(gaussian * (1 - gaussian) / runs); };
  for (const auto& [what, p] : {std::pair<const char*, const Pulls&>{"speed", c.speed}, {"heights", c.height}}) {
    INFO(name << " " << what << ": " << p.p.size() << " pulls, RMS " << p.rms() << ", within 2: " << p.within(2)
              << ", within 3: " << p.within(3) << ", refused " << c.refused);
    CHECK(p.within(2) >= least(0.9545));
    CHECK(p.within(3) >= least(0.9973));
    CHECK(p.rms() >= 0.7);
    CHECK(p.rms() <= 1.3);
  }
}

}  // namespace

TEST_CASE("Uncertainty: the sigmas of the speed and the heights cover the errors over 400 random runs") {
  constexpr int kRuns = 400;
  const Coverage c = coverage(kRuns, false)["all"];
  WARN("speed RMS " << c.speed.rms() << " within 2 " << c.speed.within(2) << " within 3 " << c.speed.within(3)
                    << "; heights RMS " << c.height.rms() << " within 2 " << c.height.within(2) << " within 3 "
                    << c.height.within(3));
  check_coverage("nominal", c, kRuns);
}

// The same with a bench effect the scene does not declare in a third of the runs: each
// effect's runs checked by themselves (about 27 runs each, so the fractions' bounds are wide).
TEST_CASE("Uncertainty: the sigmas cover the errors with undeclared bench effects", "[.effects]") {
  constexpr int kRuns = 400;
  for (const auto& [name, c] : coverage(kRuns, true)) {
    const int runs = int(c.speed.p.size()) + c.refused;
    WARN(name << ": " << runs << " runs, speed RMS " << c.speed.rms() << " within 2 " << c.speed.within(2)
              << " within 3 " << c.speed.within(3) << "; heights RMS " << c.height.rms() << " within 2 "
              << c.height.within(2) << " within 3 " << c.height.within(3) << "; refused " << c.refused);
    for (const std::string& line : c.beyond_3) WARN(line);
    check_coverage(name, c, runs);
  }
}
