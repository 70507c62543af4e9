#include "apps/resources.h"

#include <cstdlib>
#include <filesystem>

#include "libradar/base/errors.h"

namespace radar::app {

std::string share_path(const std::string& relative) {
  namespace fs = std::filesystem;
  const char* env = std::getenv("RADAR_DATA_DIR");
  std::error_code ec;
  const fs::path dir = env && *env ? fs::path(env) : fs::read_symlink("/proc/self/exe", ec).parent_path().parent_path() / "share" / "radar";
  const fs::path p = dir / relative;
  if (!fs::exists(p))
    throw DataError(p.string(), std::string("not found: the toolkit's data is installed in <prefix>/share/radar beside "
                                            "<prefix>/bin/radar (or set RADAR_DATA_DIR)"));
  return p.string();
}

}  // namespace radar::app
