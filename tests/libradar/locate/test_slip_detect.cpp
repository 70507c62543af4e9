#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/locate/locate.h"
#include "libradar/locate/slip_detect.h"
#include "tests/support.h"

using namespace radar;

namespace {
constexpr double kLambda = 0.03;  // slip size [m]
constexpr double kSigma = 1e-4;   // path noise [m]

// Four (or five) receivers above the bed, none symmetric to another: every receiver's share
// of the redundant direction is distinct, so slips are identifiable.
Geometry asymmetric(std::size_t r = 4) {
  Geometry g;
  g.tx = Vec3(0.0, 0.0, 0.5);
  // The null vector of H^T along the trajectory is about (-0.17, 0.36, -0.73, 0.55): the
  // receivers' shares differ by >= 0.18, a step difference of 5 mm, 150 noise sigmas.
  const Vec3 rx[] = {{-0.154, 0.059, 0.598}, {0.180, -0.175, 0.522}, {0.256, 0.030, 0.540}, {0.191, 0.183, 0.591},
                     {-0.200, -0.250, 0.450}};
  for (std::size_t k = 0; k < r; ++k) g.rx.push_back(rx[k]);
  return g;
}

// The sphere wanders a few centimetres about (0.01, 0.02, 0.1): slow, smooth path changes.
Vec3 trajectory(std::size_t n, double fs) {
  const double t = n / fs;
  return Vec3(0.01 + 0.03 * std::sin(1.3 * t), 0.02 + 0.02 * std::cos(0.7 * t), 0.1 - 0.05 * std::sin(2.1 * t));
}

// Noisy paths [n * R] of the trajectory.
std::vector<double> paths(const Geometry& g, std::size_t n, double fs, std::uint64_t seed, const BedModel& bed = {}) {
  const std::size_t R = g.rx.size();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, kSigma);
  std::vector<double> d(n * R);
  for (std::size_t i = 0; i < n; ++i) {
    model_paths(g, bed, trajectory(i, fs), &d[i * R]);
    for (std::size_t k = 0; k < R; ++k) d[i * R + k] += noise(rng);
  }
  return d;
}

struct Slip {
  std::size_t sample;
  int receiver, cycles;
};

void inject(std::vector<double>& d, std::size_t R, const std::vector<Slip>& slips) {
  for (const auto& s : slips)
    for (std::size_t i = s.sample; i < d.size() / R; ++i) d[i * R + s.receiver] += s.cycles * kLambda;
}

SlipDetectOptions options() {
  SlipDetectOptions o;
  o.wavelength_m = kLambda;
  o.noise_sigma_m = kSigma;
  return o;
}
}  // namespace

TEST_CASE("SlipDetect: injected slips are found, attributed and corrected") {
  const Geometry g = asymmetric();
  const double fs = 200e3;
  const std::size_t n = 40000;
  // In air every sample is one chord step; in a bed (its top above the sphere, the legs
  // crossing 0.1-0.15 m of beads of index 1.1) every sample is a full locate.
  BedModel bed;
  SECTION("in air") {}
  SECTION("in a refractive bed") {
    bed.surface_z_m = 0.2;
    bed.excess_index = 0.1;
  }
  const std::vector<double> clean = paths(g, n, fs, 5, bed);
  std::vector<double> d = clean;
  // Both signs, every receiver, two slips 10 samples apart (inside one window).
  const std::vector<Slip> slips = {{3000, 0, +1}, {9000, 2, -1}, {9010, 1, +1}, {17000, 3, -1},
                                   {25000, 0, -1}, {31000, 1, -1}, {36000, 2, +1}};
  inject(d, 4, slips);
  const SlipSummary s = correct_slips(g, bed, trajectory(0, fs), d.data(), n, options());
  INFO(s.message);
  CHECK(s.ok);
  CHECK(s.samples == n);
  REQUIRE(s.slips.size() == slips.size());
  CHECK(s.corrected == slips.size());
  for (std::size_t k = 0; k < slips.size(); ++k) {
    CHECK(s.slips[k].sample == slips[k].sample);
    CHECK(s.slips[k].receiver == slips[k].receiver);
    CHECK(s.slips[k].cycles == slips[k].cycles);
    CHECK(s.slips[k].corrected);
  }
  // The correction is whole wavelengths: the paths come back to the clean ones to rounding
  // (a few ulps of 1 m after adding and removing 0.03 m).
  double worst = 0;
  for (std::size_t i = 0; i < d.size(); ++i) worst = std::max(worst, std::abs(d[i] - clean[i]));
  CHECK(worst < 1e-12);
  // The residual of the corrected paths is the noise projected on the R - 3 = 1 redundant
  // direction: sigma sqrt((R - 3) / R) = 5e-5 m, within 5 % (40000 samples: 0.4 % scatter,
  // plus the linearisation).
  CHECK(s.residual_rms_m == Approx(kSigma * std::sqrt(1.0 / 4)).epsilon(0.05));
}

TEST_CASE("SlipDetect: the one-step residuals are the converged locate's") {
  const Geometry g = asymmetric();
  const double fs = 200e3;
  const std::size_t n = 20000, R = 4;
  std::vector<double> d = paths(g, n, fs, 17);
  double exact2 = 0;
  Locator loc(g, BedModel{}, LocateOptions{});
  Vec3 p = trajectory(0, fs);
  for (std::size_t i = 0; i < n; ++i) {
    double res2, model[R];
    int iterations;
    loc.solve(&d[i * R], p, res2, iterations);
    model_paths(g, BedModel{}, p, model);
    for (std::size_t k = 0; k < R; ++k) exact2 += (d[i * R + k] - model[k]) * (d[i * R + k] - model[k]);
  }
  const SlipSummary s = correct_slips(g, BedModel{}, trajectory(0, fs), d.data(), n, options());
  // slip_detect.cpp bounds each sample's |P r - r*| by (rho kappa)^2 |G| |dp|: with legs of
  // 0.45 m (kappa 4.4 / m), rho <= 5 mm, |G| ~ 10 and steps of ~1 mm, at most 5 um; the RMS
  // differs by at most the RMS of the differences (triangle inequality).
  CHECK(s.residual_rms_m == Approx(std::sqrt(exact2 / double(n * R))).margin(5e-6));
}

TEST_CASE("SlipDetect: blocks equal the batch") {
  const Geometry g = asymmetric(5);
  const double fs = 200e3;
  const std::size_t n = 12000, R = 5;
  std::vector<double> d = paths(g, n, fs, 8);
  inject(d, R, {{2000, 4, +1}, {5000, 1, -1}, {11990, 0, +1}});  // the last is too near the end to test
  std::vector<double> batch = d;
  const SlipSummary sb = correct_slips(g, BedModel{}, trajectory(0, fs), batch.data(), n, options());
  SlipDetector det(g, BedModel{}, options());
  det.reset(trajectory(0, fs));
  std::vector<double> out(n * R), buf;
  std::mt19937 rng(3);
  std::size_t in = 0, written = 0;
  while (in < n) {
    const std::size_t m = std::min<std::size_t>(n - in, 1 + rng() % 700);
    buf.assign(d.begin() + in * R, d.begin() + (in + m) * R);  // a caller-owned block
    const std::size_t w = det.process(buf.data(), m, buf.data());
    std::copy(buf.begin(), buf.begin() + w * R, out.begin() + written * R);
    written += w, in += m;
  }
  written += det.flush(out.data() + written * R);
  REQUIRE(written == n);
  CHECK(out == batch);  // bit for bit: the same samples pass the same arithmetic
  CHECK(det.summary().corrected == sb.corrected);
  CHECK(sb.corrected == 2);  // the slip 10 samples before the end is within W of it: untestable
  CHECK(det.summary().message == sb.message);
}

TEST_CASE("SlipDetect: no false alarm on a long clean record") {
  const Geometry g = asymmetric();
  const double fs = 200e3;
  const std::size_t n = 1000000;
  std::vector<double> d = paths(g, n, fs, 11);
  const SlipSummary s = correct_slips(g, BedModel{}, trajectory(0, fs), d.data(), n, options());
  // false_alarm_per_sample = 1e-9 bounds P(any false alarm in 1e6 samples) by 1e-3 (union
  // bound); the threshold is Q^-1(1e-9 / (2 R)) = 6.33 sigma.
  INFO(s.message);
  CHECK(s.threshold_sigma == Approx(6.33).margin(0.01));
  CHECK(s.slips.empty());
  CHECK(s.ok);
  CHECK(s.samples == n);
}

TEST_CASE("SlipDetect: three receivers are refused") {
  Geometry g = asymmetric(3);
  const std::string m = test::thrown_message<ConfigError>([&] { SlipDetector(g, BedModel{}, options()); });
  CHECK_THAT(m, Catch::Contains("at least 4 receivers") && Catch::Contains("cannot be detected"));
}

TEST_CASE("SlipDetect: a symmetric geometry leaves the slip unidentified") {
  // Four receivers on a square about the transmitter, the sphere on the axis: the redundant
  // direction is (1, -1, 1, -1) / 2, so every receiver's slip makes the same step (up to sign).
  Geometry g;
  g.tx = Vec3(0, 0, 0.5);
  g.rx = {{0.3, 0, 0.5}, {0, 0.3, 0.5}, {-0.3, 0, 0.5}, {0, -0.3, 0.5}};
  const std::size_t n = 4000, R = 4;
  std::vector<double> d(n * R);
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0, kSigma);
  for (std::size_t i = 0; i < n; ++i) {
    model_paths(g, BedModel{}, Vec3(0, 0, 0.1 - 1e-6 * i), &d[i * R]);  // straight down the axis
    for (std::size_t k = 0; k < R; ++k) d[i * R + k] += noise(rng);
  }
  inject(d, R, {{2000, 2, +1}});
  const std::vector<double> before = d;
  const SlipSummary s = correct_slips(g, BedModel{}, Vec3(0, 0, 0.1), d.data(), n, options());
  INFO(s.message);
  CHECK_FALSE(s.ok);
  REQUIRE(s.slips.size() == 1);
  CHECK(s.slips[0].sample == 2000);
  CHECK_FALSE(s.slips[0].corrected);
  CHECK(s.slips[0].receiver == -1);
  CHECK_THAT(s.slips[0].note, Catch::Contains("not identified"));
  CHECK(s.unidentified == 1);
  CHECK(d == before);  // nothing corrected on a guess
}

TEST_CASE("SlipDetect: a receiver without redundancy is reported undetectable") {
  // Receivers 0, 1 on one ray from the sphere, 2, 3 on another: their Jacobian rows span a
  // plane, so receiver 4 alone fixes the third coordinate and P_44 = 0.
  const Vec3 p(0, 0, 0.1);
  Geometry g;
  g.tx = Vec3(0, 0, 0.5);
  const Vec3 a = Vec3(1, 0, 1).normalized(), b = Vec3(0, 1, 1).normalized();
  g.rx = {p + 0.4 * a, p + 0.6 * a, p + 0.4 * b, p + 0.6 * b, Vec3(-0.2, -0.25, 0.45)};
  SlipDetector det(g, BedModel{}, options());
  det.reset(p);
  const auto& u = det.summary().undetectable_receivers;
  REQUIRE(u.size() == 1);
  CHECK(u[0] == 4);
  CHECK_THAT(det.summary().message, Catch::Contains("cannot be detected"));
}

TEST_CASE("SlipDetect: options name the bad field") {
  const Geometry g = asymmetric();
  auto bad = [&](auto set) {
    SlipDetectOptions o = options();
    set(o);
    return test::thrown_message<ConfigError>([&] { SlipDetector(g, BedModel{}, o); });
  };
  CHECK_THAT(bad([](auto& o) { o.wavelength_m = 0; }), Catch::Contains("slip.wavelength_m"));
  CHECK_THAT(bad([](auto& o) { o.noise_sigma_m = 0.01; }), Catch::Contains("slip.noise_sigma_m"));
  CHECK_THAT(bad([](auto& o) { o.window = 1; }), Catch::Contains("slip.window"));
  CHECK_THAT(bad([](auto& o) { o.false_alarm_per_sample = 0.1; }), Catch::Contains("slip.false_alarm_per_sample"));
  CHECK_THAT(bad([](auto& o) { o.min_redundancy = 1; }), Catch::Contains("slip.min_redundancy"));
  CHECK_THAT(bad([](auto& o) { o.max_iterations = 0; }), Catch::Contains("slip.max_iterations"));
}
