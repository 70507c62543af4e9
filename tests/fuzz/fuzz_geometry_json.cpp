// The calibrated geometry file (docs/format.md, "Geometry file") read by `radar process
// --geometry`. The parser throws DataError naming the key, or returns a geometry that
// validates and writes back (to_geometry_json) into a file that parses to the same geometry.
#include "libradar/base/errors.h"
#include "libradar/files/geometry_file.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  CalibratedGeometry g;
  try {
    g = parse_geometry_json(text, "geometry.json");
  } catch (const DataError&) {
    return 0;
  }
  std::string once;
  try {
    g.validate();
    once = to_geometry_json(g);
  } catch (const ConfigError& e) {
    FUZZ_CHECK(false, std::string("parse_geometry_json returned an invalid geometry: ") + e.what());
  }
  // What processing asks of it, on everything the parser accepts.
  const auto constants = g.receiver_constants();
  FUZZ_CHECK(constants.size() == g.receivers.size(), "receiver_constants size");
  (void)undetermined_warnings(g, "geometry.json", true);
  CalibratedGeometry back;
  try {
    back = parse_geometry_json(once, "written");
  } catch (const DataError& e) {
    FUZZ_CHECK(false, std::string("to_geometry_json wrote what the parser refuses: ") + e.what() + "\n" + once);
  }
  FUZZ_CHECK(fuzz::near_json(nlohmann::json::parse(once), nlohmann::json::parse(to_geometry_json(back))), once);
  return 0;
}
