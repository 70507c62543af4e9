#include "libradar/sim/bench_effects.h"

#include <cmath>
#include <string>

#include "libradar/base/errors.h"

namespace radar {

Vec3 mirror(const Vec3& x, const EchoPlane& plane) {
  const Vec3 n = plane.normal.normalized();
  return x - 2 * (x - plane.point_m).dot(n) * n;
}

namespace {

void validate_receiver(const ReceiverBench& r, const std::string& name) {
  for (const auto* drift : {&r.dc_drift_i, &r.dc_drift_q}) {
    const std::string key = name + (drift == &r.dc_drift_i ? "dc_drift_i" : "dc_drift_q");
    require(drift->size() <= 8, key + " count", static_cast<double>(drift->size()), "<= 8 coefficients");
    for (std::size_t j = 0; j < drift->size(); ++j)
      require(std::isfinite((*drift)[j]) && std::abs((*drift)[j]) <= 100, key + "[" + std::to_string(j) + "]",
              (*drift)[j], "in [-100, 100] (x amplitude_v)");
  }
  require(r.dc_walk_per_sqrt_s >= 0 && r.dc_walk_per_sqrt_s <= 100, name + "dc_walk_per_sqrt_s", r.dc_walk_per_sqrt_s,
          "in [0, 100] (x amplitude_v per sqrt(s))");
  require(r.clutter >= 0 && r.clutter <= 100, name + "clutter", r.clutter, "in [0, 100] (x amplitude_v)");
  require(std::isfinite(r.clutter_phase_rad), name + "clutter_phase_rad", r.clutter_phase_rad, "finite");
}

}  // namespace

void BenchEffects::validate(std::size_t num_receivers, double sample_rate_hz) const {
  auto finite = [](double x) { return std::isfinite(x); };
  require(receivers.empty() || receivers.size() == num_receivers, "sim.bench.receivers count",
          static_cast<double>(receivers.size()), "0 or the number of geometry.rx (" + std::to_string(num_receivers) + ")");
  for (std::size_t k = 0; k < receivers.size(); ++k)
    validate_receiver(receivers[k], "sim.bench.receivers[" + std::to_string(k) + "].");
  for (std::size_t j = 0; j < echo_planes.size(); ++j) {
    const EchoPlane& e = echo_planes[j];
    const std::string name = "sim.bench.echo_planes[" + std::to_string(j) + "].";
    for (int i = 0; i < 3; ++i) {
      require(finite(e.point_m[i]), name + "point_m[" + std::to_string(i) + "]", e.point_m[i], "finite [m]");
      require(finite(e.normal[i]), name + "normal[" + std::to_string(i) + "]", e.normal[i], "finite");
    }
    require(e.normal.norm() > 0, name + "normal", e.normal.norm(), "of length > 0");
    require(e.reflection >= 0 && e.reflection <= 1, name + "reflection", e.reflection, "in [0, 1]");
    require(finite(e.phase_rad), name + "phase_rad", e.phase_rad, "finite");
  }
  require(beamwidth_deg >= 0 && beamwidth_deg <= 360, "sim.bench.beamwidth_deg", beamwidth_deg,
          "in [0, 360] deg (0 = isotropic)");
  for (int i = 0; i < 3; ++i)
    require(finite(aim_m[i]), "sim.bench.aim_m[" + std::to_string(i) + "]", aim_m[i], "finite [m]");
  require(std::abs(carrier_drift_ppm_per_s) <= 1000, "sim.bench.carrier_drift_ppm_per_s", carrier_drift_ppm_per_s,
          "in [-1000, 1000] ppm/s");
  // Every channel sampled within its sample period: 2 R channels, one interval apart.
  const double max_interval = 1 / (2.0 * std::max<std::size_t>(num_receivers, 1) * sample_rate_hz);
  require(adc_channel_interval_s >= 0 && adc_channel_interval_s <= max_interval, "sim.bench.adc_channel_interval_s",
          adc_channel_interval_s, "in [0, 1 / (2 R sample_rate_hz)] s");
  require(crosstalk >= 0 && crosstalk <= 0.5, "sim.bench.crosstalk", crosstalk, "in [0, 0.5]");
  require(finite(crosstalk_phase_rad), "sim.bench.crosstalk_phase_rad", crosstalk_phase_rad, "finite");
}

}  // namespace radar
