#pragma once
// What the IQ correction's own error does to the phase. The constants (offsets, gain, skew)
// are estimated once per run, so their error distorts the corrected phase the same way for
// the whole run: a ripple of one or two cycles per turn, and, at the rest point, a shift of
// the phase every absolute path is referred to (process/stream_track: d(t) = d(rest) +
// lambda / 2 pi (phi(t) - phi(rest))): the whole fall moves by a constant no smoothing
// averages away. process/uncertainty carries both into the trajectory and the impact.
#include <array>
#include <complex>

#include "libradar/base/process_result.h"

namespace radar {

// The constants in the order of the arrays below: dc_i_v, dc_q_v, gain, skew_rad.
inline constexpr std::size_t kIqConstants = 4;

// d phi / d constant of the corrected phase of the raw sample (i, q) under c (central
// differences on a step of a thousandth of each sigma, or of 1e-9 where the sigma is 0).
std::array<double, kIqConstants> corrected_phase_gradient(const ReceiverCorrection& c, double i, double q);

// c's 1-sigmas in the same order (0: given, not estimated). The fits report no correlations:
// the constants are taken independent.
std::array<double, kIqConstants> constant_sigmas(const ReceiverCorrection& c);

// The raw sample c corrects into amplitude * exp(i theta): the correction's inverse.
std::complex<double> raw_sample(const ReceiverCorrection& c, double amplitude, double theta);

}  // namespace radar
