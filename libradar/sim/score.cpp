#include "libradar/sim/score.h"

#include <cmath>

namespace radar {

double height_rmse_m(const Trajectory& tr, const Truth& truth) {
  double s2 = 0;
  std::size_t n = 0, j = 0;
  for (std::size_t i = 0; i < truth.time_s.size(); ++i) {
    const double t = truth.time_s[i];
    if (t < truth.release_time_s || (truth.stop_time_s >= 0 && t > truth.stop_time_s)) continue;
    while (j + 2 < tr.size() && tr.time_s[j + 1] <= t) ++j;
    const double w = (t - tr.time_s[j]) / (tr.time_s[j + 1] - tr.time_s[j]);
    const double z = (1 - w) * tr.position_m[j].z() + w * tr.position_m[j + 1].z();
    s2 += std::pow(z - truth.position_m[i].z(), 2);
    ++n;
  }
  return n ? std::sqrt(s2 / double(n)) : 0.0;
}

}  // namespace radar
