#include "libradar/files/importer.h"

#include <fmt/format.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/base/json_walker.h"
#include "libradar/files/importer_text.h"
#include "libradar/files/scene_json.h"

namespace radar {
namespace {

using nlohmann::json;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

[[noreturn]] void bad_option(const std::string& field, const std::string& value, const std::string& constraint) {
  throw ConfigError(fmt::format("{} = \"{}\": must be {}", field, value, constraint));
}

// "I0,Q0,I1,Q1" -> for each position in a binary sample, its index (k * 2 + c) in a
// RecordingWriter sample; returns R. ConfigError unless a permutation of I0..Q(R-1).
std::size_t parse_channel_order(const std::string& order, std::vector<std::size_t>& dest) {
  const auto tokens = split_list(order);
  dest.clear();
  for (const auto& t : tokens) {
    int k = -1, c = -1;
    if (!parse_channel_name(t, k, c)) bad_option("channel_order", order, "a list like I0,Q0,I1,Q1 (unknown item '" + t + "')");
    dest.push_back(static_cast<std::size_t>(k) * 2 + c);
  }
  const std::size_t R = dest.size() / 2;
  std::vector<bool> seen(dest.size(), false);
  for (std::size_t i = 0; i < dest.size(); ++i) {
    if (dest.size() % 2 || dest[i] >= dest.size() || seen[dest[i]])
      bad_option("channel_order", order, "each of I0..I(R-1) and Q0..Q(R-1) exactly once");
    seen[dest[i]] = true;
  }
  return R;
}

// Little-endian decoding by bytes: right on any host, and compilers turn it into one load.
inline double le_int16(const unsigned char* b) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(b[0] | (b[1] << 8)));
}
inline float le_float32(const unsigned char* b) {
  const std::uint32_t u = b[0] | (b[1] << 8) | (b[2] << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

class BinarySource {
 public:
  BinarySource(const std::string& path, const ImportOptions& opt, std::size_t receivers)
      : path_(path), opt_(opt), in_(path, std::ios::binary) {
    if (!in_) throw DataError(path, fmt::format("cannot open: {}", std::strerror(errno)));
    std::string order = opt.channel_order;
    if (order.empty())
      for (std::size_t k = 0; k < receivers; ++k) order += fmt::format("{}I{},Q{}", k ? "," : "", k, k);
    const std::size_t R = parse_channel_order(order, dest_);
    if (R != receivers)
      bad_option("channel_order", order, fmt::format("{} receivers, as in the setup geometry (it names {})", receivers, R));
    value_bytes_ = opt.binary_type == BinarySample::Int16 ? 2 : 4;
    sample_bytes_ = value_bytes_ * dest_.size();
    layout_ = fmt::format("binary {}{}, {}, {} header bytes",
                          opt.binary_type == BinarySample::Int16 ? "int16 LE x " : "float32 LE",
                          opt.binary_type == BinarySample::Int16 ? fmt::format("{:g} V", opt.scale_v_per_count) : "",
                          order, opt.skip_bytes);
    in_.ignore(static_cast<std::streamsize>(opt.skip_bytes));
    offset_ = static_cast<std::uint64_t>(in_.gcount());
    if (offset_ < opt.skip_bytes)
      throw DataError(path, fmt::format("byte offset {}: the file ends inside the {}-byte header (skip_bytes)", offset_,
                                        opt.skip_bytes));
  }

  const std::string& layout() const { return layout_; }
  std::uint64_t dropped_bytes() const { return dropped_; }

  std::size_t read(double* iq, std::size_t max) {
    buf_.resize(max * sample_bytes_);
    in_.read(reinterpret_cast<char*>(buf_.data()), static_cast<std::streamsize>(buf_.size()));
    if (in_.bad()) throw DataError(path_, fmt::format("byte offset {}: read failed", offset_));
    const auto got = static_cast<std::size_t>(in_.gcount());
    const std::size_t count = got / sample_bytes_, rest = got % sample_bytes_, width = dest_.size();
    for (std::size_t n = 0; n < count; ++n) {
      const unsigned char* s = buf_.data() + n * sample_bytes_;
      double* out = iq + n * width;
      for (std::size_t j = 0; j < width; ++j) {
        const unsigned char* b = s + j * value_bytes_;
        if (value_bytes_ == 2) {
          out[dest_[j]] = le_int16(b) * opt_.scale_v_per_count;
        } else {
          const float f = le_float32(b);
          if (!std::isfinite(f))
            throw DataError(path_, fmt::format("byte offset {}: float32 value {} is not finite", offset_ + (b - buf_.data()), f));
          out[dest_[j]] = f;
        }
      }
    }
    // A short read happens only at the end of the file: the remainder is a cut-off sample.
    if (rest && !opt_.allow_truncated)
      throw DataError(path_, fmt::format("byte offset {}: truncated final sample ({} of {} bytes; allow_truncated "
                                         "drops it)", offset_ + count * sample_bytes_, rest, sample_bytes_));
    dropped_ += rest;
    offset_ += got;
    return count;
  }

 private:
  std::string path_;
  ImportOptions opt_;
  std::ifstream in_;
  std::vector<std::size_t> dest_;
  std::size_t value_bytes_ = 2, sample_bytes_ = 0;
  std::uint64_t offset_ = 0, dropped_ = 0;
  std::vector<unsigned char> buf_;
  std::string layout_;
};

// The lab rarely writes the start time down; the file's modification time is the best guess.
std::string mtime_iso8601(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return "";
  std::tm tm{};
  gmtime_r(&st.st_mtime, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

void ImportOptions::validate() const {
  require(sample_rate_hz == 0 || (sample_rate_hz > 0 && sample_rate_hz <= 1e7), "sample_rate_hz", sample_rate_hz,
          "0 (from the setup or the time column) or in (0, 1e7] Hz");
  require(carrier_frequency_hz == 0 || (carrier_frequency_hz > 0 && carrier_frequency_hz <= 1e12),
          "carrier_frequency_hz", carrier_frequency_hz, "0 (from the setup) or in (0, 1e12] Hz");
  require(block_samples >= 1 && block_samples <= 10000000, "block_samples", static_cast<double>(block_samples),
          "in [1, 1e7]");
  if (format == ImportFormat::Text) {
    if (delimiter != 0 && delimiter != ',' && delimiter != ';' && delimiter != '\t' && delimiter != ' ')
      bad_option("delimiter", std::string(1, delimiter), "auto, ',', ';', tab or whitespace");
    require(i_columns.size() == q_columns.size(), "q_columns count", static_cast<double>(q_columns.size()),
            fmt::format("the i_columns count ({}): one I and one Q per receiver", i_columns.size()));
    for (std::size_t k = 0; k < i_columns.size(); ++k) {
      if (i_columns[k].empty()) bad_option(fmt::format("i_columns[{}]", k), "", "a column name or 0-based index");
      if (q_columns[k].empty()) bad_option(fmt::format("q_columns[{}]", k), "", "a column name or 0-based index");
    }
    if (!channel_order.empty()) bad_option("channel_order", channel_order, "empty for text input (binary only)");
    require(scale_v_per_count == 0, "scale_v_per_count", scale_v_per_count, "0 for text input (values are volts)");
    require(skip_bytes == 0, "skip_bytes", static_cast<double>(skip_bytes), "0 for text input (binary only)");
  } else {
    if (delimiter != 0) bad_option("delimiter", std::string(1, delimiter), "unset for binary input (text only)");
    require(i_columns.empty() && q_columns.empty(), "i_columns count", static_cast<double>(i_columns.size()),
            "0 for binary input (use channel_order)");
    if (!time_column.empty()) bad_option("time_column", time_column, "empty for binary input (text only)");
    if (header != HeaderMode::Auto) bad_option("header", "set", "auto for binary input (use skip_bytes)");
    if (binary_type == BinarySample::Int16)
      require(std::isfinite(scale_v_per_count) && scale_v_per_count > 0, "scale_v_per_count", scale_v_per_count,
              "> 0 V/count for int16 samples");
    else
      require(scale_v_per_count == 0, "scale_v_per_count", scale_v_per_count, "0 for float32 samples (they are volts)");
    require(skip_bytes < (std::uint64_t{1} << 63), "skip_bytes", static_cast<double>(skip_bytes), "< 2^63");
    std::vector<std::size_t> dest;
    if (!channel_order.empty()) parse_channel_order(channel_order, dest);
  }
}

std::string ImportOptions::to_json() const {
  const char* hdr = header == HeaderMode::Auto ? "auto" : header == HeaderMode::Present ? "present" : "absent";
  return json{{"sample_rate_hz", sample_rate_hz}, {"carrier_frequency_hz", carrier_frequency_hz},
              {"format", format == ImportFormat::Text ? "text" : "binary"}, {"block_samples", block_samples},
              {"delimiter", delimiter ? std::string(1, delimiter) : "auto"}, {"header", hdr},
              {"i_columns", i_columns}, {"q_columns", q_columns}, {"time_column", time_column},
              {"binary_type", binary_type == BinarySample::Int16 ? "int16" : "float32"},
              {"channel_order", channel_order}, {"scale_v_per_count", scale_v_per_count},
              {"skip_bytes", skip_bytes}, {"allow_truncated", allow_truncated}}
      .dump();
}

ImportSetup parse_import_setup(const std::string& json_text, const std::string& source_name) {
  auto fail = [&](const std::string& m) -> void { throw DataError(source_name, m); };
  // The walker's parse: a number beyond a double's range (1e999) is json::out_of_range, not
  // a parse_error, and escaped as such (found by fuzz_import_setup).
  json j = JsonWalker(source_name).parse(json_text);
  if (!j.is_object()) fail("expected a JSON object with \"geometry\" and \"scene\"");
  if (j.contains("sample_type"))
    fail("key 'sample_type' is not the setup's: the recording stores the input's samples (--binary-type)");
  for (const char* key : {"sample_rate_hz", "carrier_frequency_hz"})
    if (j.contains(key) && !(j[key].is_number() && j[key].get<double>() > 0 && std::isfinite(j[key].get<double>())))
      fail(fmt::format("key '{}' must be a number > 0, got {}", key, j[key].dump()));
  ImportSetup s;
  if (j.contains("start_time")) {
    if (!j["start_time"].is_string()) fail(fmt::format("key 'start_time' must be a string, got {}", j["start_time"].type_name()));
    s.start_time = j["start_time"].get<std::string>();
    j.erase("start_time");
  }
  // The scene parser owns the set-up's keys: the same objects as in a scene file, the same
  // key-naming errors (unknown keys and the simulator's refused), no second list to keep in step.
  static_cast<Setup&>(s) = parse_setup(j.dump(), source_name, SimulationKeys::Refused);
  s.has_sample_rate = j.contains("sample_rate_hz");
  s.source = source_name;
  if (s.geometry.rx.empty()) fail("key 'geometry.rx' must list at least one receiver");
  try {
    s.validate();
  } catch (const ConfigError& e) {
    fail(e.what());
  }
  return s;
}

ImportSetup load_import_setup(const std::string& path) {
  return parse_import_setup(read_text_file(path), path);
}

ImportFormat format_from_extension(const std::string& path) {
  const std::size_t dot = path.find_last_of('.'), slash = path.find_last_of('/');
  const std::string ext = dot == std::string::npos || (slash != std::string::npos && dot < slash) ? "" : lower(path.substr(dot));
  if (ext == ".csv" || ext == ".txt" || ext == ".tsv") return ImportFormat::Text;
  if (ext == ".bin" || ext == ".dat" || ext == ".raw") return ImportFormat::Binary;
  bad_option("format", ext, "text or binary, given as such (--format): the extension is none of .csv .txt .tsv .bin .dat .raw");
}

char parse_delimiter(const std::string& text) {
  const std::string t = lower(text);
  if (t == "," || t == "comma") return ',';
  if (t == ";" || t == "semicolon") return ';';
  if (t == "\t" || t == "\\t" || t == "tab") return '\t';
  if (t == " " || t == "space" || t == "whitespace") return ' ';
  if (t.empty() || t == "auto") return 0;
  bad_option("delimiter", text, "auto, ',', ';', tab or whitespace");
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::size_t i = 0;
  for (;;) {
    const std::size_t j = text.find(',', i);
    std::string item = text.substr(i, j == std::string::npos ? std::string::npos : j - i);
    const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    out.push_back(b == std::string::npos ? "" : item.substr(b, e - b + 1));
    if (j == std::string::npos) return out;
    i = j + 1;
  }
}

std::string ImportSummary::brief() const {
  std::string s = fmt::format("{} samples x {} receivers at {:.9g} Hz ({}), {:.6g} s; {}", num_samples, num_receivers,
                              sample_rate_hz, rate_source, num_samples / sample_rate_hz, layout);
  if (dropped_bytes) s += fmt::format("; dropped a truncated final sample of {} bytes", dropped_bytes);
  return s;
}

ImportSummary import_recording(const std::string& input, const ImportSetup& setup, const ImportOptions& opt,
                               const std::string& output, const std::string& command_line, bool overwrite) {
  opt.validate();
  // The writer renames over `output` only at the end: importing a file onto itself would
  // replace the data with its own HDF5 copy.
  if (same_file(input, output)) throw ConfigError(fmt::format("output = \"{}\": must not be the input file", output));
  const std::size_t R = setup.geometry.num_receivers();
  ImportSummary sum;
  sum.num_receivers = R;
  sum.sample_rate_hz = opt.sample_rate_hz > 0 ? opt.sample_rate_hz : setup.has_sample_rate ? setup.sample_rate_hz : 0;
  sum.rate_source = opt.sample_rate_hz > 0 ? "option" : "setup";

  std::unique_ptr<TextSource> text;
  std::unique_ptr<BinarySource> binary;
  if (opt.format == ImportFormat::Text) {
    text = std::make_unique<TextSource>(input, opt, R);
    sum.layout = text->layout();
  } else {
    binary = std::make_unique<BinarySource>(input, opt, R);
    sum.layout = binary->layout();
  }
  auto read = [&](double* iq, std::size_t max) { return text ? text->read(iq, max) : binary->read(iq, max); };

  std::vector<double> block(opt.block_samples * R * 2);
  std::size_t n = read(block.data(), opt.block_samples);
  if (n == 0) throw DataError(input, "empty input: no samples");
  if (sum.sample_rate_hz == 0) {
    if (!text || !text->has_time())
      throw ConfigError("sample_rate_hz = 0: must be given (--sample-rate, \"sample_rate_hz\" in the setup, or a time column)");
    sum.sample_rate_hz = text->rate_from_first_block();
    sum.rate_source = "time column";
  }
  if (text) text->set_sample_rate(sum.sample_rate_hz);

  RecordingInfo info(setup);
  info.sample_rate_hz = sum.sample_rate_hz;
  if (opt.carrier_frequency_hz > 0) info.carrier_frequency_hz = opt.carrier_frequency_hz;
  info.start_time = setup.start_time.empty() ? mtime_iso8601(input) : setup.start_time;
  if (setup.description.empty()) info.description = "imported from " + input;
  info.sample_type = SampleType::Float32;
  if (binary && opt.binary_type == BinarySample::Int16) {
    info.sample_type = SampleType::Int16;  // the counts are kept exactly, with the same scale
    info.scale = opt.scale_v_per_count;
  }
  json effective = json::parse(opt.to_json());
  effective["effective_sample_rate_hz"] = info.sample_rate_hz;
  effective["effective_carrier_frequency_hz"] = info.carrier_frequency_hz;
  effective["input"] = input;
  effective["setup"] = setup.source;
  RecordingWriter writer(output, info, Provenance::current(command_line, effective.dump()), overwrite);
  for (; n > 0; n = read(block.data(), opt.block_samples)) {
    if (text) text->check_times();
    writer.append(block.data(), n);
    sum.num_samples += n;
  }
  writer.commit();
  if (binary) sum.dropped_bytes = binary->dropped_bytes();
  return sum;
}

}  // namespace radar
