#pragma once
// The signal of a real bench (bench_effects.h, docs/scene.md "The bench"): the received
// complex signal of each receiver is the direct echo plus its images in the declared planes,
// shaped by the antennas' patterns, mixed with the neighbours' by crosstalk, joined by static
// clutter, demodulated with the receiver's IQ imbalance at its multiplexed channel's instant
// and offset by a drifting DC. SignalSynth adds the noise, in the same order as for an ideal
// bench, so a scene with and without an effect differs by the effect alone.
#include <complex>
#include <cstdint>
#include <random>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/sim/simulator.h"

namespace radar {

class BenchSynth {
 public:
  // receivers: the true ones ([R], SignalSynth's); opt validated.
  BenchSynth(const SimOptions& opt, const std::vector<SimReceiver>& receivers);
  // Noise-free volts of one sample at time t (position p, velocity v): iq[2k + c].
  // paths[k], when not null, the direct bistatic path. Advances the DC random walks.
  void sample(const Vec3& p, const Vec3& v, double t, double* iq, double* paths);
  // The largest |I| or |Q| the noise-free signal reaches at p (int16 scaling), with five
  // standard deviations of the random walks over the whole recording.
  double peak_v(const Vec3& p) const;

 private:
  using Complex = std::complex<double>;
  Complex received(std::size_t k, const Vec3& p, double t) const;  // before crosstalk
  double pattern(const Vec3& antenna, const Vec3& toward) const;  // one-way amplitude gain
  double drift(const std::vector<double>& coefficients, double t) const;
  const ReceiverBench& own(std::size_t k) const;  // receiver k's own effects

  SimOptions opt_;
  std::vector<SimReceiver> rx_;
  BedModel bed_;
  double lambda_;
  std::vector<double> rest_gain_;  // amplitude_v / (1 / legs x patterns) at rest, per receiver
  std::vector<double> skew_rad_;
  std::vector<Vec3> tx_image_;                // [plane]
  std::vector<std::vector<Vec3>> rx_image_;   // [plane][receiver]
  std::vector<double> walk_;                  // [2R] the random walks' values [V]
  std::mt19937_64 walk_rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
  std::vector<Complex> z_;                    // [R] scratch: each receiver's received signal
};

}  // namespace radar
