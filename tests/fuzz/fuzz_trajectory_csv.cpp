// The trajectory CSV reader (`radar analyze drag X.csv`, the campaign's .csv runs;
// docs/analysis.md "Intruder trajectories from CSV") on untrusted text. The first byte chooses
// the contact height (bit 0: 0.105 m, or none given); the rest is the file. A trajectory read
// has at least 2 rows, columns of one length, finite numbers, strictly increasing time, depth
// = contact z - z where the file gave z, and its contact index at the first depth >= 0;
// anything else is a DataError naming the file (or, for z without a contact height, the
// ConfigError naming trajectory_csv.contact_z_m).
#include <cmath>
#include <fstream>
#include <limits>

#include "libradar/base/errors.h"
#include "libradar/files/trajectory_csv.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;

namespace {

bool all_finite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Bytes in(data, size);
  TrajectoryCsvOptions opt;
  opt.contact_z_m = in.u8() & 1 ? 0.105 : std::numeric_limits<double>::quiet_NaN();
  static const std::string path = fuzz::scratch_path("trajectory.csv");
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(in.rest()), static_cast<std::streamsize>(in.left()));
  }
  IntruderTrajectory t;
  try {
    t = read_trajectory_csv(path, opt);
  } catch (const DataError& e) {
    FUZZ_CHECK(std::string(e.what()).rfind(path, 0) == 0, "the error names the file");
    return fuzz::note(e), 0;
  } catch (const ConfigError& e) {
    FUZZ_CHECK(std::isnan(opt.contact_z_m) && std::string(e.what()).find("contact_z_m") != std::string::npos,
               "only a z column without a contact height is a ConfigError");
    return fuzz::note(e), 0;
  }
  const std::size_t n = t.size();
  FUZZ_CHECK(n >= 2 && t.depth_m.size() == n, "at least 2 rows, a depth per row");
  for (const auto* v : {&t.z_m, &t.x_m, &t.y_m, &t.speed_down_mps})
    FUZZ_CHECK(v->empty() || v->size() == n, "an optional column has a value per row");
  for (const auto* v : {&t.time_s, &t.depth_m, &t.z_m, &t.x_m, &t.y_m, &t.speed_down_mps})
    FUZZ_CHECK(all_finite(*v), "a number read is not finite");
  for (std::size_t i = 1; i < n; ++i) FUZZ_CHECK(t.time_s[i] > t.time_s[i - 1], "time increases");
  for (std::size_t i = 0; i < t.z_m.size(); ++i)
    FUZZ_CHECK(t.depth_m[i] == opt.contact_z_m - t.z_m[i], "depth from z");
  FUZZ_CHECK(t.contact_index <= n, "contact index");
  for (std::size_t i = 0; i < t.contact_index && i < n; ++i) FUZZ_CHECK(t.depth_m[i] < 0, "contact is the first depth >= 0");
  FUZZ_CHECK(t.contact_index == n || t.depth_m[t.contact_index] >= 0, "contact is the first depth >= 0");
  return 0;
}
