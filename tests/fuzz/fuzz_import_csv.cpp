// The delimited-text importer (`radar import`, docs/import.md) on untrusted text. The first
// bytes choose the options (header mode, delimiter, time column, rate, receivers, column map,
// block size); the rest is the file. import_recording either throws DataError / ConfigError
// or writes a recording that reads back with as many samples as it reported, all finite.
#include <fstream>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/files/importer.h"
#include "libradar/recording/recording.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Bytes in(data, size);
  ImportOptions opt;
  opt.header = static_cast<HeaderMode>(in.u8() % 3);
  opt.delimiter = "\0,;\t "[in.u8() % 5];
  opt.time_column = std::vector<std::string>{"", "0", "t", "time"}[in.u8() % 4];
  opt.sample_rate_hz = std::vector<double>{0, 1000, 200e3}[in.u8() % 3];
  const std::size_t R = 1 + in.u8() % 3;
  switch (in.u8() % 3) {
    case 1:
      for (std::size_t k = 0; k < R; ++k)
        opt.i_columns.push_back(std::to_string(1 + 2 * k)), opt.q_columns.push_back(std::to_string(2 + 2 * k));
      break;
    case 2:
      for (std::size_t k = 0; k < R; ++k) opt.i_columns.push_back("I" + std::to_string(k)), opt.q_columns.push_back("q" + std::to_string(k));
      break;
    default: break;
  }
  opt.block_samples = 1 + in.u8() % 8;  // small blocks: the block boundaries are exercised

  ImportSetup setup;
  setup.geometry.tx = Vec3(1.4, 0, 0.9);
  for (std::size_t k = 0; k < R; ++k) setup.geometry.rx.push_back(Vec3(1.3 + 0.1 * k, 0.25, 1.0));
  setup.start_time = "2026-01-01T00:00:00Z";
  setup.source = "setup.json";

  static const std::string input = fuzz::scratch_path("import.csv"), output = fuzz::scratch_path("import.h5");
  {
    std::ofstream f(input, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(in.rest()), static_cast<std::streamsize>(in.left()));
  }
  ImportSummary sum;
  try {
    sum = import_recording(input, setup, opt, output, "fuzz", true);
  } catch (const DataError& e) {
    return fuzz::note(e), 0;
  } catch (const ConfigError& e) {
    return fuzz::note(e), 0;
  }
  RecordingReader r(output);
  FUZZ_CHECK(r.info().num_samples == sum.num_samples && sum.num_samples >= 1, "sample count");
  FUZZ_CHECK(r.info().num_receivers() == R, "receivers");
  FUZZ_CHECK(std::isfinite(sum.sample_rate_hz) && sum.sample_rate_hz > 0, "sample rate");
  std::vector<double> iq(sum.num_samples * R * 2);
  r.read(0, sum.num_samples, iq.data());
  for (double v : iq) FUZZ_CHECK(std::isfinite(v), "an imported sample is not finite");
  return 0;
}
