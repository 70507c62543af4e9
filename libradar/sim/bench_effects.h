#pragma once
// What a real bench adds to the ideal signal of DESIGN.md §3 (docs/scene.md, `bench`):
// each effect is off by default, and a scene that declares none is synthesised exactly as
// before.
#include <cstddef>
#include <string>
#include <vector>

#include "libradar/base/scene.h"

namespace radar {

// A flat reflector beside the rig (a table, a cabinet, a wall): the sphere's echo reaches
// each receiver also by way of the plane. Image sources: mirroring the transmitter (or the
// receiver) in the plane gives the single-bounce paths tx -> plane -> sphere -> rx and
// tx -> sphere -> plane -> rx as straight legs; both mirrored gives the double bounce.
struct EchoPlane {
  Vec3 point_m = Vec3::Zero();        // any point of the plane [m]
  Vec3 normal = Vec3::UnitX();        // its normal (any length > 0; normalised)
  double reflection = 0.0;            // amplitude reflection coefficient, [0, 1]
  double phase_rad = 3.141592653589793;  // phase of the reflection (pi: a conductor), finite
};

// A receiver's own imperfections.
struct ReceiverBench {
  // The DC offsets drifting in time: dc(t) = dc + sum_j c_j u^j with u = t / duration_s
  // (j = 1, 2, ...; at most 8 coefficients, each in [-100, 100] x amplitude_v).
  std::vector<double> dc_drift_i, dc_drift_q;
  // And wandering: a random walk of I and Q each, this many amplitude_v per sqrt(s), [0, 100].
  double dc_walk_per_sqrt_s = 0.0;
  // Static clutter: a constant phasor of this amplitude (x amplitude_v, [0, 100]) and phase,
  // added before the demodulation, so the IQ imbalance shapes it as it shapes the target.
  double clutter = 0.0, clutter_phase_rad = 0.0;
  bool any() const { return !dc_drift_i.empty() || !dc_drift_q.empty() || dc_walk_per_sqrt_s > 0 || clutter > 0; }
};

struct BenchEffects {
  std::vector<ReceiverBench> receivers;  // [R] or empty (none)
  std::vector<EchoPlane> echo_planes;
  // Antenna gain pattern: every antenna (tx and rx) a Gaussian beam aimed at aim_m with this
  // full half-power beamwidth [deg], (0, 360]; 0 = isotropic. Normalised at the rest
  // position, so amplitude_v keeps its meaning.
  double beamwidth_deg = 0.0;
  Vec3 aim_m = Vec3::Zero();
  // The oscillator's frequency drifting linearly from the carrier: f(t) = f0 (1 + 1e-6 d t),
  // d in ppm per second, [-1000, 1000].
  double carrier_drift_ppm_per_s = 0.0;
  // A multiplexed ADC samples the channels in turn, I0 Q0 I1 Q1 ...: channel c of receiver k
  // is sampled (2k + c) intervals after the sample's time stamp, [0, 1 / (2 R fs)] s.
  double adc_channel_interval_s = 0.0;
  // Crosstalk: each receiver picks up this fraction of its neighbours' (k - 1, k + 1) signal
  // before its IQ demodulation, with this phase; [0, 0.5].
  double crosstalk = 0.0;
  double crosstalk_phase_rad = 0.0;

  bool any() const {
    for (const ReceiverBench& r : receivers)
      if (r.any()) return true;
    return !echo_planes.empty() || beamwidth_deg > 0 || carrier_drift_ppm_per_s != 0 ||
           adc_channel_interval_s > 0 || crosstalk > 0;
  }
  // ConfigError naming the bad field under "sim.bench.".
  void validate(std::size_t num_receivers, double sample_rate_hz) const;
};

// The image of x in the plane (for echo paths).
Vec3 mirror(const Vec3& x, const EchoPlane& plane);

}  // namespace radar
