// The bench's effects (libradar/sim/bench_synth.h, docs/scene.md "The bench"), each checked
// against a closed form of its physics, not against the synthesis' own formulas.
#include <catch2/catch.hpp>
#include <cmath>
#include <complex>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/files/scene_json.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

constexpr double kNoiseFreeSnrDb = 400;  // noise below double rounding
// Double rounding over a few-metre path of ~100 wavelengths: the phase is exact to ~1e-13
// rad, the amplitudes to ~1e-15 relative; 1e-10 V on 0.5 V leaves three orders of headroom.
constexpr double kRoundingV = 1e-10;

SimOptions rest_options() {
  SimOptions o = test::bundled_sim();
  o.snr_db = kNoiseFreeSnrDb;
  return o;
}

// One sample of every receiver at p (velocity v), as I + iQ per receiver.
std::vector<std::complex<double>> one_sample(SignalSynth& synth, std::size_t R, const Vec3& p,
                                             const Vec3& v = Vec3::Zero()) {
  std::vector<double> iq(2 * R);
  synth.generate(&p, 1, iq.data(), nullptr, &v);
  std::vector<std::complex<double>> z;
  for (std::size_t k = 0; k < R; ++k) z.emplace_back(iq[2 * k], iq[2 * k + 1]);
  return z;
}

}  // namespace

TEST_CASE("Simulator: a declared bench of zero strength is the ideal bench") {
  SimOptions ideal = rest_options();
  SimOptions bench = ideal;
  bench.bench.echo_planes.push_back(EchoPlane{Vec3(0, 0, -1), Vec3::UnitZ(), 0.0, 1.0});  // declared, r = 0
  REQUIRE(bench.bench.any());
  SignalSynth a(ideal), b(bench);
  const std::size_t R = ideal.geometry.rx.size();
  const Vec3 p = ideal.scene.initial_position_m + Vec3(0.01, -0.02, -0.05);
  const auto za = one_sample(a, R, p), zb = one_sample(b, R, p);
  for (std::size_t k = 0; k < R; ++k) CHECK(std::abs(za[k] - zb[k]) < kRoundingV);
}

TEST_CASE("Simulator: a plane through the sphere doubles every leg's echo") {
  // The sphere on the mirror plane is its own image: the two single bounces and the double
  // bounce all have the direct path, so the received signal is the direct one times
  // (1 + r e^(i a))^2, whatever the geometry.
  SimOptions ideal = rest_options();
  ideal.receivers.assign(ideal.geometry.rx.size(), SimReceiver{});  // ideal IQ: I + iQ is the phasor
  const double r = 0.1, a = 0.7;
  SimOptions bench = ideal;
  const Vec3 p = ideal.scene.initial_position_m;
  bench.bench.echo_planes.push_back(EchoPlane{p, Vec3(1, 0.3, 0), r, a});
  SignalSynth plain(ideal), echoed(bench);
  const std::size_t R = ideal.geometry.rx.size();
  const auto z0 = one_sample(plain, R, p), z1 = one_sample(echoed, R, p);
  const std::complex<double> factor = std::pow(1.0 + std::polar(r, a), 2);
  for (std::size_t k = 0; k < R; ++k) CHECK(std::abs(z1[k] - z0[k] * factor) < kRoundingV);
}

TEST_CASE("Simulator: a far plane's echo fades as its legs grow") {
  SimOptions ideal = rest_options();
  SimOptions bench = ideal;
  // 1 km away, r = 1: each single bounce is the direct amplitude times the legs' ratio,
  // |p - tx| / |p - tx'| < 2 m / 2 km, two of them (and a negligible double bounce): < 2e-3 of it.
  bench.bench.echo_planes.push_back(EchoPlane{Vec3(1000, 0, 0), Vec3::UnitX(), 1.0, 0.0});
  SignalSynth plain(ideal), echoed(bench);
  const std::size_t R = ideal.geometry.rx.size();
  const Vec3 p = ideal.scene.initial_position_m;
  const auto z0 = one_sample(plain, R, p), z1 = one_sample(echoed, R, p);
  for (std::size_t k = 0; k < R; ++k) {
    CHECK(std::abs(z1[k] - z0[k]) < 2e-3 * ideal.amplitude_v);
    CHECK(std::abs(z1[k] - z0[k]) > 1e-6 * ideal.amplitude_v);  // but modelled
  }
}

TEST_CASE("Simulator: a DC drift adds its polynomial and nothing else") {
  SimOptions ideal = test::bundled_sim();  // with noise: the noise is the same draw
  ideal.duration_s = 0.01;
  ideal.release_time_s = 0.005;
  SimOptions bench = ideal;
  const std::size_t R = ideal.geometry.rx.size();
  bench.receivers.assign(R, SimReceiver{});
  ideal.receivers = bench.receivers;
  bench.bench.receivers.resize(R);
  bench.bench.receivers[1].dc_drift_i = {0.2, -0.1};  // 0.2 u - 0.1 u^2 amplitudes, u = t / duration
  bench.bench.receivers[1].dc_drift_q = {0.0, 0.0, 0.3};
  SignalSynth a(ideal), b(bench);
  const std::size_t N = static_cast<std::size_t>(ideal.duration_s * ideal.sample_rate_hz);
  std::vector<Vec3> pos(N, ideal.scene.initial_position_m);
  std::vector<double> ia(N * R * 2), ib(N * R * 2);
  a.generate(pos.data(), N, ia.data());
  b.generate(pos.data(), N, ib.data());
  double worst = 0;
  for (std::size_t n = 0; n < N; ++n) {
    const double u = n / ideal.sample_rate_hz / ideal.duration_s, A = ideal.amplitude_v;
    for (std::size_t k = 0; k < R; ++k) {
      const double di = k == 1 ? A * (0.2 * u - 0.1 * u * u) : 0, dq = k == 1 ? A * 0.3 * u * u * u : 0;
      worst = std::max({worst, std::abs(ib[(n * R + k) * 2] - ia[(n * R + k) * 2] - di),
                        std::abs(ib[(n * R + k) * 2 + 1] - ia[(n * R + k) * 2 + 1] - dq)});
    }
  }
  CHECK(worst < kRoundingV);
}

TEST_CASE("Simulator: the DC random walk spreads as sigma sqrt(t)") {
  SimOptions o = rest_options();
  o.duration_s = 2.0;
  o.sample_rate_hz = 2000;
  const std::size_t R = o.geometry.rx.size();
  o.receivers.assign(R, SimReceiver{});
  const double sigma = 0.05;  // amplitudes per sqrt(s)
  SimOptions still = o;
  o.bench.receivers.resize(R);
  for (ReceiverBench& r : o.bench.receivers) r.dc_walk_per_sqrt_s = sigma;
  SignalSynth walk(o), ref(still);
  const std::size_t N = 4000;
  std::vector<Vec3> pos(N, o.scene.initial_position_m);
  std::vector<double> iw(N * R * 2), ir(N * R * 2);
  walk.generate(pos.data(), N, iw.data());
  ref.generate(pos.data(), N, ir.data());
  // Increments over tau = 0.1 s, 20 disjoint windows x 2R channels: their variance is
  // (sigma A)^2 tau; with M = 20 * 2R samples the estimate's relative sd is sqrt(2/M).
  const std::size_t lag = 200;
  double sum2 = 0;
  std::size_t M = 0;
  for (std::size_t n = 0; n + lag < N; n += lag)
    for (std::size_t c = 0; c < 2 * R; ++c) {
      const double d = (iw[(n + lag) * 2 * R + c] - ir[(n + lag) * 2 * R + c]) - (iw[n * 2 * R + c] - ir[n * 2 * R + c]);
      sum2 += d * d;
      ++M;
    }
  const double expected = std::pow(sigma * o.amplitude_v, 2) * (lag / o.sample_rate_hz);
  CHECK(sum2 / M == Approx(expected).epsilon(4 * std::sqrt(2.0 / M)));
}

TEST_CASE("Simulator: clutter goes through the IQ imbalance, a DC offset does not") {
  SimOptions o = rest_options();
  const std::size_t R = o.geometry.rx.size();
  o.receivers.assign(R, SimReceiver{1.3, 10.0, 0, 0, 0});
  SimOptions cluttered = o;
  cluttered.bench.receivers.resize(R);
  cluttered.bench.receivers[0].clutter = 0.5;
  cluttered.bench.receivers[0].clutter_phase_rad = 0.4;
  SignalSynth a(o), b(cluttered);
  const Vec3 p = o.scene.initial_position_m;
  const auto z0 = one_sample(a, R, p), z1 = one_sample(b, R, p);
  const double c = 0.5 * o.amplitude_v, skew = 10 * M_PI / 180;
  CHECK(std::abs(z1[0].real() - z0[0].real() - c * std::cos(0.4)) < kRoundingV);
  CHECK(std::abs(z1[0].imag() - z0[0].imag() - 1.3 * c * std::sin(0.4 + skew)) < kRoundingV);
  CHECK(std::abs(z1[1] - z0[1]) < kRoundingV);
}

TEST_CASE("Simulator: a multiplexed ADC samples each channel where the sphere has moved on") {
  SimOptions ideal = rest_options();
  const std::size_t R = ideal.geometry.rx.size();
  SimOptions mux = ideal;
  mux.bench.adc_channel_interval_s = 1.0 / (2 * R * ideal.sample_rate_hz);  // the ADC's whole period
  SignalSynth skewed(mux);
  const Vec3 p = ideal.scene.initial_position_m - Vec3(0, 0, 0.05), v(0.1, 0, -2.0);
  const auto z = one_sample(skewed, R, p, v);
  for (std::size_t k = 0; k < R; ++k)
    for (int c = 0; c < 2; ++c) {
      // The ideal synthesis at the channel's own instant (a fresh one: its clock at 0).
      SignalSynth at_instant(ideal);
      const Vec3 pc = p + v * ((2.0 * k + c) * mux.bench.adc_channel_interval_s);
      const auto zi = one_sample(at_instant, R, pc);
      CHECK(std::abs((c == 0 ? z[k].real() : z[k].imag()) - (c == 0 ? zi[k].real() : zi[k].imag())) < kRoundingV);
    }
  SignalSynth no_velocity(mux);
  std::vector<double> iq(2 * R);
  CHECK_THROWS_AS(no_velocity.generate(&p, 1, iq.data()), ConfigError);
  CHECK_THROWS_WITH(no_velocity.generate(&p, 1, iq.data()), Catch::Contains("sim.bench.adc_channel_interval_s"));
}

TEST_CASE("Simulator: a drifting carrier turns a still sphere's phase") {
  SimOptions o = rest_options();
  const std::size_t R = o.geometry.rx.size();
  o.receivers.assign(R, SimReceiver{});
  o.bench.carrier_drift_ppm_per_s = 50;
  o.duration_s = 1.0;
  o.sample_rate_hz = 1000;
  SignalSynth synth(o);
  const std::size_t N = 1000;
  std::vector<Vec3> pos(N, o.scene.initial_position_m);
  std::vector<double> iq(N * R * 2), paths(N * R);
  synth.generate(pos.data(), N, iq.data(), paths.data());
  const double lambda = wavelength_m(o.carrier_frequency_hz, o.scene);
  for (std::size_t k = 0; k < R; ++k) {
    const std::complex<double> first(iq[2 * k], iq[2 * k + 1]), last(iq[((N - 1) * R + k) * 2], iq[((N - 1) * R + k) * 2 + 1]);
    // The phase 2 pi d f(t) / c grows by 2 pi d / lambda x 1e-6 x 50 x t.
    const double expected = 2 * M_PI * paths[k] / lambda * 50e-6 * ((N - 1) / o.sample_rate_hz);
    CHECK(std::remainder(std::arg(last / first) - expected, 2 * M_PI) == Approx(0).margin(1e-9));
  }
}

TEST_CASE("Simulator: crosstalk mixes the neighbours' signals") {
  SimOptions ideal = rest_options();
  const std::size_t R = ideal.geometry.rx.size();
  ideal.receivers.assign(R, SimReceiver{});
  SimOptions mixed = ideal;
  const std::complex<double> c = std::polar(0.05, 1.2);
  mixed.bench.crosstalk = std::abs(c);
  mixed.bench.crosstalk_phase_rad = std::arg(c);
  SignalSynth a(ideal), b(mixed);
  const Vec3 p = ideal.scene.initial_position_m - Vec3(0, 0, 0.03);
  const auto z0 = one_sample(a, R, p), z1 = one_sample(b, R, p);
  for (std::size_t k = 0; k < R; ++k) {
    std::complex<double> expected = z0[k];
    if (k > 0) expected += c * z0[k - 1];
    if (k + 1 < R) expected += c * z0[k + 1];
    CHECK(std::abs(z1[k] - expected) < kRoundingV);
  }
}

TEST_CASE("Simulator: antenna patterns dim a sphere off the beams' axis") {
  SimOptions ideal = rest_options();
  const std::size_t R = ideal.geometry.rx.size();
  ideal.receivers.assign(R, SimReceiver{});  // ideal IQ: |I + iQ| is the amplitude
  SimOptions beamed = ideal;
  beamed.bench.beamwidth_deg = 30;
  beamed.bench.aim_m = ideal.scene.initial_position_m;  // aimed at the rest position: no change at rest
  SignalSynth a(ideal), b(beamed);
  const Vec3 p0 = ideal.scene.initial_position_m, p = p0 - Vec3(0, 0, 0.15);
  const auto r0 = one_sample(a, R, p0), r1 = one_sample(b, R, p0);
  const auto z0 = one_sample(a, R, p), z1 = one_sample(b, R, p);
  auto gain = [&](const Vec3& antenna) {  // half power at 15 deg off the aim, from acos
    const double off = std::acos((p0 - antenna).normalized().dot((p - antenna).normalized()));
    return std::pow(0.5, 0.5 * std::pow(off / (15 * M_PI / 180), 2));
  };
  for (std::size_t k = 0; k < R; ++k) {
    CHECK(std::abs(r1[k] - r0[k]) < kRoundingV);
    CHECK(std::abs(z1[k]) / std::abs(z0[k]) == Approx(gain(ideal.geometry.tx) * gain(ideal.geometry.rx[k])).epsilon(1e-9));
  }
}

TEST_CASE("Simulator: a bench's samples do not depend on the blocks they are made in") {
  SimOptions o = test::bundled_sim();
  const std::size_t R = o.geometry.rx.size();
  o.receivers.assign(R, SimReceiver{});
  o.bench.receivers.resize(R);
  o.bench.receivers[0].dc_walk_per_sqrt_s = 0.1;
  o.bench.receivers[2].dc_drift_q = {0.1};
  o.bench.carrier_drift_ppm_per_s = 5;
  const std::size_t N = 1000;
  std::vector<Vec3> pos(N);
  for (std::size_t n = 0; n < N; ++n) pos[n] = o.scene.initial_position_m - Vec3(0, 0, 1e-4 * n);
  std::vector<double> whole(N * R * 2), pieces(N * R * 2);
  SignalSynth a(o), b(o);
  a.generate(pos.data(), N, whole.data());
  b.generate(pos.data(), 333, pieces.data());
  b.generate(pos.data() + 333, N - 333, pieces.data() + 333 * R * 2);
  CHECK(whole == pieces);
}

TEST_CASE("Scene: the bench's keys round-trip and name a bad field") {
  SimOptions o = test::bundled_sim();
  const std::size_t R = o.geometry.rx.size();
  o.receivers.assign(R, SimReceiver{});
  o.bench.receivers.resize(R);
  o.bench.receivers[1].dc_drift_i = {0.1, 0.02};
  o.bench.receivers[1].clutter = 0.2;
  o.bench.echo_planes.push_back(EchoPlane{Vec3(0, -0.6, 0), Vec3::UnitY(), 0.08, 3.0});
  o.bench.beamwidth_deg = 40;
  o.bench.crosstalk = 0.01;
  const SimOptions back = parse_sim_scene(to_scene_json(o), "round trip");
  CHECK(to_scene_json(back) == to_scene_json(o));
  CHECK(back.bench.echo_planes.size() == 1);
  CHECK(back.bench.receivers[1].dc_drift_i == o.bench.receivers[1].dc_drift_i);
  SimOptions bad = o;
  bad.bench.echo_planes[0].reflection = 1.5;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("sim.bench.echo_planes[0].reflection"));
  bad = o;
  bad.bench.receivers[1].dc_walk_per_sqrt_s = -1;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("sim.bench.receivers[1].dc_walk_per_sqrt_s"));
  CHECK_THROWS_WITH(parse_sim_scene(R"({"geometry": {"tx": [0,0,1], "rx": [[1,0,1]]}, "bench": {"echo": 1}})", "s.json"),
                    Catch::Contains("bench.echo"));
}
