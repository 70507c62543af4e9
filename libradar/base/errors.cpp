#include "libradar/base/errors.h"

#include <fmt/format.h>

namespace radar {

DataError::DataError(const std::string& source, const std::string& what)
    : std::runtime_error(source + ": " + what), source_(source) {}

void require(bool ok, const std::string& field, double value, const std::string& constraint) {
  if (!ok) throw ConfigError(fmt::format("{} = {}: must be {}", field, value, constraint));
}

}  // namespace radar
