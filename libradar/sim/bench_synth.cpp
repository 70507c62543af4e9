#include "libradar/sim/bench_synth.h"

#include <algorithm>
#include <cmath>

namespace radar {
namespace {

// The random walks' own stream: the noise's stays the ideal bench's, sample for sample.
constexpr std::uint64_t kWalkSeedSalt = 0x9e3779b97f4a7c15ULL;

}  // namespace

BenchSynth::BenchSynth(const SimOptions& opt, const std::vector<SimReceiver>& receivers)
    : opt_(opt),
      rx_(receivers),
      bed_(BedModel::from_scene(opt.scene)),
      lambda_(wavelength_m(opt.carrier_frequency_hz, opt.scene)),
      walk_(2 * receivers.size(), 0.0),
      walk_rng_(opt.seed ^ kWalkSeedSalt),
      z_(receivers.size()) {
  const Geometry& g = opt_.geometry;
  for (const EchoPlane& plane : opt_.bench.echo_planes) {
    tx_image_.push_back(mirror(g.tx, plane));
    std::vector<Vec3> images;
    for (const Vec3& r : g.rx) images.push_back(mirror(r, plane));
    rx_image_.push_back(images);
  }
  const Vec3& p0 = opt_.scene.initial_position_m;
  for (std::size_t k = 0; k < rx_.size(); ++k) {
    skew_rad_.push_back(rx_[k].skew_deg * M_PI / 180);
    const double direct = pattern(g.tx, p0) * pattern(g.rx[k], p0) / ((p0 - g.tx).norm() * (p0 - g.rx[k]).norm());
    rest_gain_.push_back(opt_.amplitude_v / direct);
  }
}

double BenchSynth::pattern(const Vec3& antenna, const Vec3& toward) const {
  const double width = opt_.bench.beamwidth_deg;
  if (width <= 0) return 1.0;
  const Vec3 aim = (opt_.bench.aim_m - antenna).normalized(), ray = (toward - antenna).normalized();
  const double off = 2 * std::atan2((aim - ray).norm(), (aim + ray).norm());  // off boresight, stable at 0 and pi
  // Gaussian beam: the power is half at off = width / 2, so the amplitude is 2^(-(2 off/width)^2 / 2).
  const double x = 2 * off / (width * M_PI / 180);
  return std::exp(-0.5 * M_LN2 * x * x);
}

BenchSynth::Complex BenchSynth::received(std::size_t k, const Vec3& p, double t) const {
  const Geometry& g = opt_.geometry;
  const BenchEffects& b = opt_.bench;
  // The carrier's drift scales every path's phase: f(t) / f0 cycles per wavelength of path.
  const double scale = 1 + 1e-6 * b.carrier_drift_ppm_per_s * t;
  auto phasor = [&](double path, double amplitude, double extra_phase) {
    const double cycles = path / lambda_ * scale;
    const double phi = 2 * M_PI * (cycles - std::floor(cycles)) + rx_[k].phase0_rad + extra_phase;
    return std::polar(amplitude, phi);
  };
  const double direct_path = bistatic_path(p, g.tx, g.rx[k], bed_);
  const double direct_gain = pattern(g.tx, p) * pattern(g.rx[k], p) / ((p - g.tx).norm() * (p - g.rx[k]).norm());
  Complex z = phasor(direct_path, rest_gain_[k] * direct_gain, 0.0);
  for (std::size_t j = 0; j < b.echo_planes.size(); ++j) {
    // The echo legs are straight: the bed's optical excess is left out of them.
    const EchoPlane& plane = b.echo_planes[j];
    const Vec3& txi = tx_image_[j];
    const Vec3& rxi = rx_image_[j][k];
    const Vec3 pi = mirror(p, plane);  // where the real antennas look for a bounced leg
    const double rho = plane.reflection, lt = (p - g.tx).norm(), lr = (p - g.rx[k]).norm();
    const double lti = (p - txi).norm(), lri = (p - rxi).norm();
    const double gt = pattern(g.tx, p), gr = pattern(g.rx[k], p), gti = pattern(g.tx, pi), gri = pattern(g.rx[k], pi);
    z += phasor(lti + lr, rest_gain_[k] * rho * gti * gr / (lti * lr), plane.phase_rad);
    z += phasor(lt + lri, rest_gain_[k] * rho * gt * gri / (lt * lri), plane.phase_rad);
    z += phasor(lti + lri, rest_gain_[k] * rho * rho * gti * gri / (lti * lri), 2 * plane.phase_rad);
  }
  return z;
}

const ReceiverBench& BenchSynth::own(std::size_t k) const {
  static const ReceiverBench none;
  return opt_.bench.receivers.empty() ? none : opt_.bench.receivers[k];
}

double BenchSynth::drift(const std::vector<double>& coefficients, double t) const {
  const double u = t / opt_.duration_s;
  double sum = 0, power = u;
  for (double c : coefficients) {
    sum += c * power;
    power *= u;
  }
  return sum * opt_.amplitude_v;
}

void BenchSynth::sample(const Vec3& p, const Vec3& v, double t, double* iq, double* paths) {
  const std::size_t R = rx_.size();
  const BenchEffects& b = opt_.bench;
  const double A = opt_.amplitude_v, walk_step = std::sqrt(1 / opt_.sample_rate_hz);
  const Complex xt = std::polar(b.crosstalk, b.crosstalk_phase_rad);
  for (std::size_t k = 0; k < R; ++k) {
    const SimReceiver& r = rx_[k];
    const ReceiverBench& e = own(k);
    if (paths) paths[k] = bistatic_path(p, opt_.geometry.tx, opt_.geometry.rx[k], bed_);
    for (int c = 0; c < 2; ++c) {
      // The channel's own instant: the multiplexer reaches it (2k + c) intervals late.
      const double delay = (2.0 * k + c) * b.adc_channel_interval_s;
      const Vec3 pc = p + v * delay;
      const double tc = t + delay;
      Complex z = received(k, pc, tc);
      if (b.crosstalk > 0) {
        if (k > 0) z += xt * received(k - 1, pc, tc);
        if (k + 1 < R) z += xt * received(k + 1, pc, tc);
      }
      z += std::polar(e.clutter * A, e.clutter_phase_rad);
      // The demodulator of DESIGN.md §3: I = Re z, Q = g |z| sin(arg z + psi).
      const double s = c == 0 ? z.real() : r.gain * (z.imag() * std::cos(skew_rad_[k]) + z.real() * std::sin(skew_rad_[k]));
      if (e.dc_walk_per_sqrt_s > 0) walk_[2 * k + c] += e.dc_walk_per_sqrt_s * A * walk_step * unit_(walk_rng_);
      const double dc = (c == 0 ? r.dc_i : r.dc_q) * A + drift(c == 0 ? e.dc_drift_i : e.dc_drift_q, tc);
      iq[2 * k + c] = s + dc + walk_[2 * k + c];
    }
  }
}

double BenchSynth::peak_v(const Vec3& p) const {
  double peak = 0;
  const double A = opt_.amplitude_v;
  for (std::size_t k = 0; k < rx_.size(); ++k) {
    const SimReceiver& r = rx_[k];
    const ReceiverBench& e = own(k);
    double amplitude = std::abs(received(k, p, 0.0)) * (1 + 2 * opt_.bench.crosstalk) + e.clutter * A;
    double dc_i = std::abs(r.dc_i) * A, dc_q = std::abs(r.dc_q) * A;
    for (double c : e.dc_drift_i) dc_i += std::abs(c) * A;  // |u| <= 1 within the recording
    for (double c : e.dc_drift_q) dc_q += std::abs(c) * A;
    const double walk = 5 * e.dc_walk_per_sqrt_s * A * std::sqrt(opt_.duration_s);
    peak = std::max({peak, amplitude + dc_i + walk, r.gain * amplitude + dc_q + walk});
  }
  return peak;
}

}  // namespace radar
