#include "daq/comedi_source.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <set>

#include "libradar/base/errors.h"
#include "libradar/files/scene_json.h"

namespace radar::daq {

namespace {
using json = nlohmann::json;
}  // namespace

void ComediOptions::validate() const {
  require(subdevice >= -1, "comedi.subdevice", subdevice, ">= -1 (-1: the device's read subdevice)");
  require(!channels.empty(), "comedi.channels count", double(channels.size()), ">= 1 [I, Q] pair");
  std::set<int> seen;
  for (const auto& [i, q] : channels)
    for (int c : {i, q}) {
      require(c >= 0, "comedi.channels entry", c, ">= 0");
      require(seen.insert(c).second, "comedi.channels entry", c, "named once (it appears twice)");
    }
  require(range_min_v >= -1000 && range_min_v < range_max_v, "comedi.range_v min", range_min_v, "in [-1000, max) V");
  require(range_max_v <= 1000, "comedi.range_v max", range_max_v, "<= 1000 V");
  require(sample_rate_hz > 0 && sample_rate_hz <= 10e6, "comedi.sample_rate_hz", sample_rate_hz, "in (0, 1e7] Hz");
  require(block_samples >= 1 && block_samples <= 1000000, "comedi.block_samples", double(block_samples), "in [1, 1e6]");
  require(buffer_bytes == 0 || (buffer_bytes >= 4096 && buffer_bytes < (std::size_t(1) << 31)), "comedi.buffer_bytes",
          double(buffer_bytes), "0 (the driver's) or in [4096, 2^31) bytes");
  require(setup.geometry.rx.size() == channels.size(), "comedi.setup.geometry.rx count", double(setup.geometry.rx.size()),
          fmt::format("one antenna per channel pair ({})", channels.size()));
  setup.validate("comedi.setup.");
}

ComediOptions parse_comedi_options(const std::string& json_text, const std::string& source_name) {
  auto fail = [&](const std::string& m) { throw DataError(source_name, m); };
  const json j = json::parse(json_text, nullptr, false);
  if (j.is_discarded()) fail("not valid JSON");
  if (!j.is_object()) fail("expected a JSON object with \"channels\" and \"setup\"");
  for (const auto& item : j.items())
    if (!std::set<std::string>{"subdevice", "channels", "range_v", "aref", "sample_rate_hz", "block_samples",
                               "buffer_bytes", "setup"}.count(item.key()))
      fail(fmt::format("unknown key '{}'", item.key()));
  auto integer = [&](const json& v, const std::string& key) {
    if (!v.is_number_integer()) fail(fmt::format("key '{}' must be an integer, got {}", key, v.dump()));
    return v.get<std::int64_t>();
  };
  auto number = [&](const json& v, const std::string& key) {
    if (!v.is_number()) fail(fmt::format("key '{}' must be a number, got {}", key, v.dump()));
    return v.get<double>();
  };
  ComediOptions o;
  if (!j.contains("channels") || !j["channels"].is_array())
    fail("key 'channels' must list one [I, Q] pair of channel numbers per receiver, e.g. [[0, 1], [2, 3]]");
  for (std::size_t k = 0; k < j["channels"].size(); ++k) {
    const json& p = j["channels"][k];
    const std::string key = fmt::format("channels[{}]", k);
    if (!p.is_array() || p.size() != 2) fail(fmt::format("key '{}' must be an [I, Q] pair, got {}", key, p.dump()));
    o.channels.emplace_back(int(integer(p[0], key)), int(integer(p[1], key)));
  }
  if (j.contains("subdevice")) o.subdevice = int(integer(j["subdevice"], "subdevice"));
  if (j.contains("range_v")) {
    const json& r = j["range_v"];
    if (!r.is_array() || r.size() != 2) fail(fmt::format("key 'range_v' must be [min, max] in volts, got {}", r.dump()));
    o.range_min_v = number(r[0], "range_v");
    o.range_max_v = number(r[1], "range_v");
  }
  if (j.contains("aref")) {
    const std::string a = j["aref"].is_string() ? j["aref"].get<std::string>() : "";
    if (a == "ground") o.aref = AnalogReference::Ground;
    else if (a == "common") o.aref = AnalogReference::Common;
    else if (a == "diff") o.aref = AnalogReference::Differential;
    else if (a == "other") o.aref = AnalogReference::Other;
    else fail(fmt::format("key 'aref' must be \"ground\", \"common\", \"diff\" or \"other\", got {}", j["aref"].dump()));
  }
  if (j.contains("sample_rate_hz")) o.sample_rate_hz = number(j["sample_rate_hz"], "sample_rate_hz");
  for (auto [key, out] : {std::pair{"block_samples", &o.block_samples}, std::pair{"buffer_bytes", &o.buffer_bytes}})
    if (j.contains(key)) {
      const std::int64_t v = integer(j[key], key);
      if (v < 0) fail(fmt::format("key '{}' must be >= 0, got {}", key, v));
      *out = std::size_t(v);
    }
  if (!j.contains("setup") || !j["setup"].is_object()) fail("key 'setup' must be a scene-file object with 'geometry' (docs/scene.md)");
  for (const char* key : {"sample_rate_hz", "sample_type"})
    if (j["setup"].contains(key)) fail(fmt::format("key 'setup.{}' is set by the source (the config's own keys)", key));
  // The scene parser owns the setup's keys: the same names and errors as a scene file, whose
  // simulation keys the setup may hold (docs/daq.md) and nothing reads.
  o.setup = parse_setup(j["setup"].dump(), source_name + ": setup", SimulationKeys::Ignored);
  o.validate();
  return o;
}

ComediOptions load_comedi_options(const std::string& path) {
  return parse_comedi_options(read_text_file(path), path);
}

CountConversion count_conversion(std::uint32_t maxdata, double min_v, double max_v) {
  require(maxdata >= 1, "comedi maxdata", maxdata, ">= 1");
  require(min_v < max_v, "comedi range min", min_v, fmt::format("< max ({} V)", max_v));
  CountConversion c;
  while ((maxdata >> c.shift) > 0xFFFF) ++c.shift;  // wider than 16 bits: drop low bits
  c.midpoint = std::int32_t(((maxdata >> c.shift) + 1) / 2);
  c.scale_v = (max_v - min_v) / maxdata * double(std::uint32_t(1) << c.shift);
  return c;
}

}  // namespace radar::daq

#ifndef RADAR_HAVE_COMEDI
std::unique_ptr<radar::daq::Source> radar::daq::open_comedi(const std::string&, const std::string&) {
  throw ConfigError("--comedi: built without Comedi (install libcomedi-dev and rebuild)");
}
#endif
