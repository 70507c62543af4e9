// The scene JSON (docs/scene.md) read by `radar sim`, the hello of the stream protocol and the
// import set-up. The parser either throws DataError naming the key or returns options that
// either validate or throw ConfigError; what it returns is written back by to_scene_json and
// must parse again to the same options (the provenance attribute reproduces the run).
#include "libradar/base/errors.h"
#include "libradar/files/scene_json.h"
#include "libradar/sim/simulator.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  SimOptions opt;
  try {
    opt = parse_sim_scene(text, "scene.json");
  } catch (const DataError&) {
    return 0;
  }
  bool valid = true;
  try {
    opt.validate();
  } catch (const ConfigError&) {
    valid = false;
  }
  const std::string once = to_scene_json(opt);
  SimOptions back;
  try {
    back = parse_sim_scene(once, "written");
  } catch (const DataError& e) {
    FUZZ_CHECK(false, std::string("to_scene_json wrote what parse_sim_scene refuses: ") + e.what() + "\n" + once);
  }
  const std::string twice = to_scene_json(back);
  FUZZ_CHECK(fuzz::near_json(nlohmann::json::parse(once), nlohmann::json::parse(twice)), once + "\n" + twice);
  if (valid) {
    try {
      back.validate();
      sim_recording_info(back).validate();
    } catch (const ConfigError& e) {
      FUZZ_CHECK(false, std::string("valid options are not valid once written and read: ") + e.what());
    }
  }
  return 0;
}
