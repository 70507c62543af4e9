#include "libradar/iq/phase_sigma.h"

#include <cmath>

#include "libradar/iq/ellipse_fit.h"

namespace radar {

namespace {

constexpr double ReceiverCorrection::*kMember[kIqConstants] = {&ReceiverCorrection::dc_i_v, &ReceiverCorrection::dc_q_v,
                                                               &ReceiverCorrection::gain, &ReceiverCorrection::skew_rad};

}  // namespace

std::array<double, kIqConstants> constant_sigmas(const ReceiverCorrection& c) {
  return {c.dc_i_sigma_v, c.dc_q_sigma_v, c.gain_sigma, c.skew_sigma_rad};
}

std::array<double, kIqConstants> corrected_phase_gradient(const ReceiverCorrection& c, double i, double q) {
  const std::array<double, kIqConstants> sigma = constant_sigmas(c);
  std::array<double, kIqConstants> d{};
  for (std::size_t k = 0; k < kIqConstants; ++k) {
    // A step well inside the sigma: the phase is smooth in each constant on that scale.
    const double h = sigma[k] > 0 ? 1e-3 * sigma[k] : 1e-9;
    ReceiverCorrection up = c, down = c;
    up.*kMember[k] += h, down.*kMember[k] -= h;
    d[k] = std::arg(IqCorrector(up)(i, q) * std::conj(IqCorrector(down)(i, q))) / (2 * h);
  }
  return d;
}

std::complex<double> raw_sample(const ReceiverCorrection& c, double amplitude, double theta) {
  // IqCorrector: re = i - I0, im = ((q - Q0) / g - re sin psi) / cos psi, solved for (i, q).
  const double re = amplitude * std::cos(theta), im = amplitude * std::sin(theta);
  return {re + c.dc_i_v, c.dc_q_v + c.gain * (im * std::cos(c.skew_rad) + re * std::sin(c.skew_rad))};
}

}  // namespace radar
