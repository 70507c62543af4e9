#include "libradar/recording/setup.h"

#include <cmath>

#include "libradar/base/errors.h"

namespace radar {

void Setup::validate(const std::string& prefix) const {
  // No upper bound on the rate: a recording at any rate is readable. Who synthesises or
  // acquires the samples (the simulator, a card) caps it at what it can do.
  require(std::isfinite(sample_rate_hz) && sample_rate_hz > 0, prefix + "sample_rate_hz", sample_rate_hz, "> 0 Hz");
  require(std::isfinite(carrier_frequency_hz) && carrier_frequency_hz > 0, prefix + "carrier_frequency_hz",
          carrier_frequency_hz, "> 0 Hz");
  require(num_receivers() >= 1, "geometry.rx count", static_cast<double>(num_receivers()), ">= 1 receiver");
  geometry.validate();
  scene.validate(num_receivers());
}

}  // namespace radar
