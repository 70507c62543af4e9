#pragma once
// Comedi cards (docs/daq.md, "Comedi cards"): 2R analog inputs streamed by a timed command,
// read from the device file, delivered as int16 counts. The options, the JSON config and
// the count conversion build without comedilib; the source itself needs it (RADAR_HAVE_COMEDI).
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "daq/stream.h"

namespace radar::daq {

enum class AnalogReference { Ground, Common, Differential, Other };  // Comedi's AREF_*

struct ComediOptions {
  int subdevice = -1;                    // analog-input subdevice, >= -1; -1 = the device's read subdevice
  // Receiver k's I and Q channel numbers, one pair per receiver (>= 1 pair), all distinct,
  // each >= 0 (the card's count is checked at open).
  std::vector<std::pair<int, int>> channels;
  // [V], min < max, within [-1000, 1000]: every channel uses the card's smallest range that
  // holds it. One range for all channels: the stream has one volts-per-count scale.
  double range_min_v = -10.0, range_max_v = 10.0;
  AnalogReference aref = AnalogReference::Ground;
  double sample_rate_hz = 200e3;         // [Hz] per channel, (0, 1e7]; the card's timer may round it
  std::size_t block_samples = 2000;      // samples per channel per block, [1, 1e6]
  std::size_t buffer_bytes = 0;          // kernel buffer, 0 = the driver's, else [4096, 2^31)
  // The hello's setup: geometry (one rx per channel pair), scene, carrier, description. Its
  // sample_rate_hz and sample_type are not read: the card's rate and int16 counts replace them.
  Setup setup;

  void validate() const;  // ConfigError naming the bad field ("comedi.<key> = ...")
};

// The config file's JSON (docs/daq.md); DataError naming the file and the key for syntax,
// unknown keys and wrong types, ConfigError (validate) for values out of range.
ComediOptions parse_comedi_options(const std::string& json_text, const std::string& source_name);
ComediOptions load_comedi_options(const std::string& path);

// Raw card samples (0 .. maxdata, as lsampl_t or sampl_t) to int16 counts centred on the
// range midpoint: count = (raw >> shift) - midpoint, volts = range midpoint + count * scale_v.
// Cards wider than 16 bits lose their low bits (shift > 0) so the counts fit int16.
struct CountConversion {
  unsigned shift = 0;
  std::int32_t midpoint = 0;
  double scale_v = 0.0;  // [V/count] = (max - min) / maxdata * 2^shift, comedi_to_phys's slope
};
// ConfigError unless maxdata >= 1 and min_v < max_v.
CountConversion count_conversion(std::uint32_t maxdata, double min_v, double max_v);
inline std::int16_t to_count(std::uint32_t raw, const CountConversion& c) {
  return static_cast<std::int16_t>(static_cast<std::int32_t>(raw >> c.shift) - c.midpoint);
}

// Opens DEVICE (e.g. /dev/comedi0) with the config at `config_path` and tests the command;
// acquisition starts at the first next(). ConfigError("built without Comedi") when comedilib
// was not found at build time; DataError naming the device when it cannot be opened or set up.
std::unique_ptr<Source> open_comedi(const std::string& device, const std::string& config_path);

}  // namespace radar::daq
