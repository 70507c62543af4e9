// The set-up JSON of `radar import` (docs/import.md): DataError naming the file and the key,
// or a set-up whose geometry and scene validate.
#include "libradar/base/errors.h"
#include "libradar/files/importer.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ImportSetup s;
  try {
    s = parse_import_setup(text, "setup.json");
  } catch (const DataError&) {
    return 0;
  }
  try {
    s.geometry.validate();
    s.scene.validate(s.geometry.num_receivers());
  } catch (const ConfigError& e) {
    FUZZ_CHECK(false, std::string("parse_import_setup returned an invalid set-up: ") + e.what());
  }
  FUZZ_CHECK(s.geometry.num_receivers() >= 1, "no receivers");
  FUZZ_CHECK(s.sample_rate_hz == 0 || (std::isfinite(s.sample_rate_hz) && s.sample_rate_hz > 0), "sample rate");
  return 0;
}
