// The DEM dump reader (`radar dem fields`, docs/dem.md "Reading dumps") on untrusted text. The
// first byte chooses the options (bit 0: a --timestep or none); the rest is the file. Every
// frame read has arrays of one length, positive radii (and masses where the dump has them),
// finite numbers and a finite time; anything else is a DataError naming "FILE:LINE".
#include <cmath>
#include <fstream>
#include <limits>

#include "libradar/base/errors.h"
#include "libradar/dem/dump_reader.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Bytes in(data, size);
  DumpReaderOptions opt;
  opt.timestep_s = in.u8() & 1 ? 2e-6 : std::numeric_limits<double>::quiet_NaN();
  static const std::string path = fuzz::scratch_path("dump.txt");
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(in.rest()), static_cast<std::streamsize>(in.left()));
  }
  try {
    DumpReader r(path, opt);
    DumpFrame f;
    while (r.next(f)) {
      const std::size_t n = f.size();
      FUZZ_CHECK(f.type.size() == n && f.x.size() == n && f.y.size() == n && f.z.size() == n && f.vx.size() == n &&
                     f.vy.size() == n && f.vz.size() == n && f.radius.size() == n,
                 "array lengths");
      FUZZ_CHECK(f.mass.size() == (f.has_mass ? n : 0), "mass column");
      FUZZ_CHECK(std::isfinite(f.time_s), "time");
      for (std::size_t i = 0; i < n; ++i) {
        FUZZ_CHECK(f.radius[i] > 0 && (!f.has_mass || f.mass[i] > 0), "radius and mass positive");
        // Scaled coordinates (xs) are lo + s (hi - lo): finite inputs may still overflow to inf.
        FUZZ_CHECK(!std::isnan(f.x[i]) && !std::isnan(f.y[i]) && !std::isnan(f.z[i]), "positions");
        FUZZ_CHECK(std::isfinite(f.vx[i]) && std::isfinite(f.vy[i]) && std::isfinite(f.vz[i]), "velocities");
      }
    }
    order_dump_files({path});
  } catch (const DataError& e) {
    FUZZ_CHECK(std::string(e.what()).rfind(path, 0) == 0, "the error names the file");
    return fuzz::note(e), 0;
  }
  return 0;
}
