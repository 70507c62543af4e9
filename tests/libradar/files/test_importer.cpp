// `radar import`: text and binary layouts read back as the same volts, every bad input a
// DataError naming the file and the line or byte offset, and nothing left behind on failure.
#include <catch2/catch.hpp>
#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/files/importer.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using namespace radar;

namespace {

struct TempDir : radar::test::TempDir {
  TempDir() : radar::test::TempDir("radar-test-import") {}
  std::string operator/(const std::string& name) const { return file(name); }
  std::size_t files() const { return std::distance(fs::directory_iterator(dir), fs::directory_iterator()); }
};

void write_file(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

// The bundled rig's transmitter and first `receivers` receivers, its scene and carrier.
ImportSetup setup(std::size_t receivers = 3) {
  const SimOptions bundled = test::bundled_sim();
  ImportSetup s;
  s.source = "setup.json";
  s.geometry = bundled.geometry;
  s.geometry.rx.resize(receivers);
  s.scene = bundled.scene;
  s.carrier_frequency_hz = bundled.carrier_frequency_hz;
  s.start_time = "2024-05-01T12:00:00Z";
  return s;
}

std::vector<double> read_all(const std::string& path, RecordingInfo* info = nullptr) {
  RecordingReader rec(path);
  std::vector<double> v(rec.info().num_samples * rec.info().num_receivers() * 2);
  rec.read(0, rec.info().num_samples, v.data());
  if (info) *info = rec.info();
  return v;
}

// Values k/8 are exact in float32 and in text: any mismatch is the importer's.
std::vector<double> eighths(std::size_t n, std::size_t width) {
  std::vector<double> v(n * width);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<double>(static_cast<int>(i % 37) - 18) / 8;
  return v;
}

std::string rows(const std::vector<double>& v, std::size_t width, const std::string& sep, const std::string& lead = "") {
  std::string s;
  for (std::size_t n = 0; n < v.size() / width; ++n) {
    s += lead;
    for (std::size_t j = 0; j < width; ++j) s += fmt::format("{}{}", j ? sep : "", v[n * width + j]);
    s += "\n";
  }
  return s;
}

ImportSummary run(const std::string& in, const std::string& out, const ImportOptions& opt, std::size_t receivers = 3) {
  return import_recording(in, setup(receivers), opt, out, "radar import test", true);
}

std::vector<double> imported(const std::string& in, const std::string& out, const ImportOptions& opt,
                             std::size_t receivers = 3) {
  run(in, out, opt, receivers);
  return read_all(out);
}

template <typename E>
std::string error_of(const std::function<void()>& f) {
  try { f(); } catch (const E& e) { return e.what(); }
  return "(no exception)";
}

ImportOptions text_options(double rate = 1000) {
  ImportOptions o;
  o.sample_rate_hz = rate;
  return o;
}

ImportOptions binary_options(BinarySample type, double rate, double scale = 0) {
  ImportOptions o;
  o.format = ImportFormat::Binary;
  o.binary_type = type;
  o.sample_rate_hz = rate;
  o.scale_v_per_count = scale;
  return o;
}

}  // namespace

TEST_CASE("Importer: CSV with a header and a time column round-trips to the same volts") {
  TempDir tmp;
  const std::size_t N = 2500, W = 6;
  const double fs = 20000;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  std::vector<double> v(N * W);
  for (double& x : v) x = u(rng);
  std::string csv = "# exported by the lab's DAQ\r\nt,I0,Q0,I1,Q1,I2,Q2\r\n";
  for (std::size_t n = 0; n < N; ++n) {
    csv += fmt::format("{:.17g}", n / fs);
    for (std::size_t j = 0; j < W; ++j) csv += fmt::format(",{:.17g}", v[n * W + j]);
    csv += n == 1000 ? "\n# a comment between blocks\n" : "\r\n";
  }
  write_file(tmp / "run.csv", csv);
  ImportOptions o = text_options(0);
  o.time_column = "t";
  o.block_samples = 1000;  // several blocks, the time check spanning their boundaries
  const ImportSummary s = run(tmp / "run.csv", tmp / "run.h5", o);
  CHECK(s.num_samples == N);
  CHECK(s.rate_source == "time column");
  RecordingInfo info;
  const auto back = read_all(tmp / "run.h5", &info);
  // The rate is (n - 1) / (t_last - t_first) over the first block, stamps printed to 17
  // digits: rounding of ~1e-16 s on a 0.05 s span, far inside 1e-12 relative.
  CHECK(info.sample_rate_hz == Approx(fs).epsilon(1e-12));
  CHECK(info.sample_type == SampleType::Float32);
  CHECK(info.start_time == "2024-05-01T12:00:00Z");
  REQUIRE(back.size() == v.size());
  std::size_t exact = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    // Float32 rounds to nearest: the error is at most half an ulp, 2^-24 relative.
    CHECK(std::abs(back[i] - v[i]) <= std::ldexp(std::abs(v[i]), -24));
    exact += back[i] == static_cast<double>(static_cast<float>(v[i]));
  }
  CHECK(exact == v.size());  // and it is exactly the float nearest to the text

  // A stated rate is checked against the time column: 0.5 % off fails on the first step.
  o.sample_rate_hz = fs * 1.005;
  CHECK_THAT(error_of<DataError>([&] { run(tmp / "run.csv", tmp / "bad.h5", o); }),
             Contains(tmp / "run.csv") && Contains("line 4: time step"));
  o.sample_rate_hz = fs * (1 + 2e-4);  // within 1e-3 relative
  CHECK(run(tmp / "run.csv", tmp / "ok.h5", o).rate_source == "option");
}

TEST_CASE("Importer: semicolon, tab and whitespace delimiters") {
  TempDir tmp;
  const auto v = eighths(50, 6);
  struct Case { const char* name; std::string text; char delim; };
  const Case cases[] = {{"semicolon", "I0;Q0;I1;Q1;I2;Q2\n" + rows(v, 6, ";"), ';'},
                        {"tab", rows(v, 6, "\t"), '\t'},
                        {"whitespace", "  i0 q0  i1 q1 i2 q2\n" + rows(v, 6, "   ", "  "), ' '},
                        {"comma with blanks", rows(v, 6, " , "), ','}};
  for (const auto& c : cases) {
    INFO(c.name);
    write_file(tmp / "in.txt", c.text);
    ImportOptions o = text_options();
    CHECK(imported(tmp / "in.txt", tmp / "auto.h5", o) == v);
    o.delimiter = c.delim;
    CHECK(imported(tmp / "in.txt", tmp / "given.h5", o) == v);
  }
  CHECK(parse_delimiter("tab") == '\t');
  CHECK(parse_delimiter("whitespace") == ' ');
  CHECK_THROWS_AS(parse_delimiter("|"), ConfigError);
  CHECK_THROWS_WITH(parse_delimiter("|"), Catch::Contains("delimiter") && Catch::Contains("|"));
}

TEST_CASE("Importer: columns mapped by name and by index") {
  TempDir tmp;
  const auto v = eighths(20, 4);
  // Receivers in reverse order, Q before I, with unrelated columns in between.
  std::string csv = "sample,Q_b,I_b,label,Q_a,I_a\n";
  for (std::size_t n = 0; n < 20; ++n)
    csv += fmt::format("{},{},{},x{},{},{}\n", n, v[n * 4 + 3], v[n * 4 + 2], n, v[n * 4 + 1], v[n * 4]);
  write_file(tmp / "map.csv", csv);
  ImportOptions o = text_options();
  o.i_columns = {"I_a", "i_b"};  // exact, then case-insensitive
  o.q_columns = {"Q_a", "Q_b"};
  CHECK(imported(tmp / "map.csv", tmp / "names.h5", o, 2) == v);
  o.i_columns = {"5", "2"};
  o.q_columns = {"4", "1"};
  CHECK(imported(tmp / "map.csv", tmp / "index.h5", o, 2) == v);

  o.i_columns = {"I_a", "I_c"};
  CHECK_THAT(error_of<DataError>([&] { run(tmp / "map.csv", tmp / "x.h5", o, 2); }),
             Contains(tmp / "map.csv") && Contains("line 1: unknown column name 'I_c' for I1"));
  o.i_columns = {"I_a", "4"};
  CHECK_THAT(error_of<ConfigError>([&] { run(tmp / "map.csv", tmp / "x.h5", o, 2); }), Contains("both Q0 and I1"));

  // Default map: names I1/Q1, I2/Q2 (numbered from 1) in any order; other columns ignored.
  std::string one_based = "Q2,note,I1,Q1,I2\n";
  for (std::size_t n = 0; n < 20; ++n)
    one_based += fmt::format("{},n,{},{},{}\n", v[n * 4 + 3], v[n * 4], v[n * 4 + 1], v[n * 4 + 2]);
  write_file(tmp / "named.csv", one_based);
  CHECK(imported(tmp / "named.csv", tmp / "named.h5", text_options(), 2) == v);
}

TEST_CASE("Importer: header-less file with a leading time column") {
  TempDir tmp;
  const auto v = eighths(30, 6);
  std::string text;
  for (std::size_t n = 0; n < 30; ++n) {
    text += fmt::format("{}", n * 0.25e-3);  // 4 kHz
    for (std::size_t j = 0; j < 6; ++j) text += fmt::format(" {}", v[n * 6 + j]);
    text += "\n";
  }
  write_file(tmp / "plain.dat.txt", text);
  ImportOptions o = text_options(0);
  o.time_column = "0";
  const ImportSummary s = run(tmp / "plain.dat.txt", tmp / "plain.h5", o);
  CHECK(s.sample_rate_hz == Approx(4000).epsilon(1e-12));  // printed stamps are exact to ~1e-16
  CHECK(read_all(tmp / "plain.h5") == v);
  o.time_column = "t";  // a name, but there is no header to find it in
  CHECK_THAT(error_of<DataError>([&] { run(tmp / "plain.dat.txt", tmp / "x.h5", o); }),
             Contains("line 1: time column 't' is a name, but the file has no header"));
}

namespace {

// One sample of R receivers in `order`, little-endian whatever the host.
std::string binary_samples(const std::vector<std::int16_t>& counts, const std::vector<std::size_t>& order) {
  std::string out;
  for (std::size_t n = 0; n < counts.size() / order.size(); ++n)
    for (std::size_t slot : order) {
      const auto u = static_cast<std::uint16_t>(counts[n * order.size() + slot]);
      out += static_cast<char>(u & 0xff);
      out += static_cast<char>(u >> 8);
    }
  return out;
}

}  // namespace

TEST_CASE("Importer: binary int16 in both channel orders, with a scale and a header") {
  TempDir tmp;
  const std::size_t N = 3000;
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> u(-32768, 32767);
  std::vector<std::int16_t> counts(N * 6);
  for (auto& c : counts) c = static_cast<std::int16_t>(u(rng));
  const std::string header(16, '\x7f');
  write_file(tmp / "a.bin", header + binary_samples(counts, {0, 1, 2, 3, 4, 5}));  // I0,Q0,I1,Q1,...
  write_file(tmp / "b.bin", header + binary_samples(counts, {0, 2, 4, 1, 3, 5}));  // I0,I1,I2,Q0,...
  ImportOptions o = binary_options(BinarySample::Int16, 200e3, 1e-4);
  o.skip_bytes = header.size();
  o.block_samples = 1024;
  run(tmp / "a.bin", tmp / "a.h5", o);
  o.channel_order = "I0, I1, I2, Q0, Q1, Q2";
  run(tmp / "b.bin", tmp / "b.h5", o);
  RecordingInfo info;
  const auto a = read_all(tmp / "a.h5", &info), b = read_all(tmp / "b.h5");
  CHECK(info.sample_type == SampleType::Int16);  // the counts are kept, not re-rounded
  CHECK(info.scale == 1e-4);
  REQUIRE(a.size() == counts.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < a.size(); ++i) same += a[i] == counts[i] * 1e-4 && b[i] == a[i];
  CHECK(same == a.size());  // both evaluate count * scale in double: equal, not just close
}

TEST_CASE("Importer: float32 binary") {
  TempDir tmp;
  std::mt19937 rng(5);
  std::normal_distribution<float> g(0.0f, 0.3f);
  std::vector<float> v(500 * 4);
  for (float& x : v) x = g(rng);
  std::string bytes;
  for (float f : v) {
    std::uint32_t w;
    std::memcpy(&w, &f, 4);
    for (int b = 0; b < 4; ++b) bytes += static_cast<char>((w >> (8 * b)) & 0xff);
  }
  write_file(tmp / "f.raw", bytes);
  ImportOptions o = binary_options(BinarySample::Float32, 50e3);
  const ImportSummary s = run(tmp / "f.raw", tmp / "f.h5", o, 2);
  CHECK(s.num_samples == 500);
  const auto back = read_all(tmp / "f.h5");
  REQUIRE(back.size() == v.size());
  for (std::size_t i = 0; i < v.size(); ++i) CHECK(back[i] == v[i]);  // float32 in, float32 out: exact
}

TEST_CASE("Importer: bad input names the file and the line or byte offset, and leaves no output") {
  TempDir tmp;
  const std::string out = tmp / "out.h5";
  auto fails = [&](const std::string& in, const ImportOptions& o, std::size_t receivers = 3) {
    const std::string msg = error_of<DataError>([&] { run(in, out, o, receivers); });
    CHECK_FALSE(fs::exists(out));
    return msg;
  };
  const std::string good = "1,2,3,4,5,6\n";
  write_file(tmp / "num.csv", "I0,Q0,I1,Q1,I2,Q2\n" + good + good + "# note\n1,2,3,4,abc,6\n" + good);
  CHECK_THAT(fails(tmp / "num.csv", text_options()),
             Contains(tmp / "num.csv") && Contains("line 5, column 4 (I2): \"abc\" is not a finite number"));
  write_file(tmp / "cols.csv", good + good + good + "1,2,3,4,5\n");
  CHECK_THAT(fails(tmp / "cols.csv", text_options()), Contains(tmp / "cols.csv") && Contains("line 4: 5 fields, expected 6"));
  write_file(tmp / "rx.csv", "1,2,3,4\n");
  CHECK_THAT(fails(tmp / "rx.csv", text_options()),
             Contains("line 1: the data has 2 receivers, but the setup geometry has 3 rx"));
  for (const char* empty : {"", "# only a comment\n\n", "I0,Q0,I1,Q1,I2,Q2\n"}) {
    write_file(tmp / "empty.csv", empty);
    CHECK_THAT(fails(tmp / "empty.csv", text_options()), Contains(tmp / "empty.csv") && Contains("empty input"));
  }

  ImportOptions b = binary_options(BinarySample::Int16, 1000, 1e-3);
  b.skip_bytes = 8;
  write_file(tmp / "cut.bin", std::string(8 + 10 * 12 + 5, '\0'));  // 10 samples of 12 bytes, then 5
  CHECK_THAT(fails(tmp / "cut.bin", b),
             Contains(tmp / "cut.bin") && Contains("byte offset 128: truncated final sample (5 of 12 bytes"));
  write_file(tmp / "empty.bin", std::string(8, '\0'));
  CHECK_THAT(fails(tmp / "empty.bin", b), Contains("empty input"));
  write_file(tmp / "short.bin", std::string(5, '\0'));
  CHECK_THAT(fails(tmp / "short.bin", b), Contains("byte offset 5: the file ends inside the 8-byte header"));
  CHECK(tmp.files() == 7);  // the inputs only: no output, no temporary

  b.allow_truncated = true;
  const ImportSummary s = run(tmp / "cut.bin", out, b);
  CHECK(s.num_samples == 10);
  CHECK(s.dropped_bytes == 5);
  b.channel_order = "I0,Q0,I1,Q1";
  CHECK_THAT(error_of<ConfigError>([&] { run(tmp / "cut.bin", tmp / "x.h5", b); }),
             Contains("channel_order") && Contains("3 receivers, as in the setup geometry (it names 2)"));
}

TEST_CASE("Importer: setup JSON errors name the file and the key") {
  auto err = [](const std::string& text) { return error_of<DataError>([&] { parse_import_setup(text, "lab.json"); }); };
  const std::string geometry = R"("geometry": {"tx": [0, 0, 1], "rx": [[1, 0, 1]]})";
  CHECK(parse_import_setup("{" + geometry + R"(, "sample_rate_hz": 5e4, "description": "old run"})", "lab.json")
            .sample_rate_hz == 5e4);
  CHECK_THAT(err("{" + geometry + R"(, "samplerate": 5e4})"), StartsWith("lab.json: unknown key 'samplerate'"));
  CHECK_THAT(err("{" + geometry + R"(, "scene": {"bed_radius": 0.1}})"), Contains("unknown key 'scene.bed_radius'"));
  CHECK_THAT(err(R"({"geometry": {"tx": [0, 0, 1], "rx": [[1, 0]]}})"), Contains("geometry.rx[0]"));
  CHECK_THAT(err("{" + geometry + R"(, "sample_rate_hz": -1})"), Contains("'sample_rate_hz' must be a number > 0"));
  CHECK_THAT(err("{" + geometry + R"(, "scene": {"gravity_mps2": 0}})"), Contains("scene.gravity_mps2"));
  CHECK_THAT(err(R"({"scene": {}})"), Contains("missing key 'geometry'"));
  // A set-up, not a scene file: the simulator's keys would be silently meaningless here.
  CHECK_THAT(err("{" + geometry + R"(, "snr_db": 30})"), StartsWith("lab.json: unknown key 'snr_db'"));
  CHECK_THAT(err("{" + geometry + R"(, "sample_type": "int16"})"), Contains("'sample_type' is not the setup's"));
  CHECK_THAT(err("{" + geometry + R"(, "start_time": 5})"), Contains("'start_time' must be a string"));
  CHECK_THAT(err("{" + geometry), Contains("JSON syntax error at byte"));
}

// Found by fuzz_import_csv (tests/fuzz/corpus/import_csv/regress-beyond-float32): 1e300 is
// a finite number, and was stored in the float32 recording as inf.
TEST_CASE("Importer: a text value beyond float32's range names the line, and leaves no output") {
  TempDir tmp;
  write_file(tmp / "big.csv", "I0,Q0,I1,Q1,I2,Q2\n1,2,3,4,5,6\n1,2,3,-1e300,5,6\n");
  CHECK_THAT(error_of<DataError>([&] { run(tmp / "big.csv", tmp / "out.h5", text_options()); }),
             Contains(tmp / "big.csv") && Contains("line 3, column 3 (Q1): -1e300 V is beyond float32's range"));
  CHECK_FALSE(fs::exists(tmp / "out.h5"));
}

// Found by fuzz_import_setup (tests/fuzz/corpus/import_setup/regress-number-overflow): the
// overflow was nlohmann's out_of_range, not a parse_error, and escaped uncaught.
TEST_CASE("Importer: a setup number beyond a double's range is a DataError naming the file") {
  const std::string text = R"({"geometry": {"tx": [0, 0, -1e999], "rx": [[1, 0, 1]]}})";
  CHECK_THAT(error_of<DataError>([&] { parse_import_setup(text, "lab.json"); }),
             StartsWith("lab.json: ") && Contains("number overflow parsing '-1e999'"));
}

TEST_CASE("Importer: options name the bad field") {
  using Set = std::function<void(ImportOptions&)>;
  const Set int16 = [](ImportOptions& o) { o = binary_options(BinarySample::Int16, 0, 1); };
  const std::pair<const char*, Set> cases[] = {
      {"sample_rate_hz", [](ImportOptions& o) { o.sample_rate_hz = -5; }},
      {"carrier_frequency_hz", [](ImportOptions& o) { o.carrier_frequency_hz = 1e13; }},
      {"block_samples", [](ImportOptions& o) { o.block_samples = 0; }},
      {"delimiter", [](ImportOptions& o) { o.delimiter = '|'; }},
      {"q_columns count", [](ImportOptions& o) { o.i_columns = {"a"}; }},
      {"i_columns[0]", [](ImportOptions& o) { o.i_columns = {""}, o.q_columns = {"b"}; }},
      {"skip_bytes", [](ImportOptions& o) { o.skip_bytes = 4; }},
      {"scale_v_per_count", [](ImportOptions& o) { o = binary_options(BinarySample::Int16, 0); }},
      {"scale_v_per_count", [](ImportOptions& o) { o = binary_options(BinarySample::Float32, 0, 1); }},
      {"channel_order", [&](ImportOptions& o) { int16(o), o.channel_order = "I0,I0"; }},
      {"time_column", [&](ImportOptions& o) { int16(o), o.time_column = "t"; }}};
  for (const auto& [field, set] : cases) {
    ImportOptions o;
    set(o);
    INFO(field);
    CHECK_THAT(error_of<ConfigError>([&] { o.validate(); }), StartsWith(field));
  }
  CHECK_NOTHROW(ImportOptions{}.validate());
  CHECK(format_from_extension("/data/run.TSV") == ImportFormat::Text);
  CHECK(format_from_extension("run.dat") == ImportFormat::Binary);
  CHECK_THROWS_AS(format_from_extension("run.h5"), ConfigError);
  CHECK_THROWS_WITH(format_from_extension("run.h5"), Catch::Contains("format") && Catch::Contains(".h5"));
}

TEST_CASE("Importer: a simulated drop exported as CSV gives the same impact speed") {
  TempDir tmp;
  // The bundled drop, shortened (0.2 m fall, contact at 0.24 s) and at 20 kHz to stay quick.
  SimOptions sim = test::bundled_sim();
  sim.sample_rate_hz = 20e3;
  sim.duration_s = 0.3;
  simulate_to_file(sim, tmp / "sim.h5", Provenance::current("test"), true);

  // Exported as a lab's script would; 9 significant digits print a float32 exactly.
  const auto x = read_all(tmp / "sim.h5");
  std::string csv = "time_s,I0,Q0,I1,Q1,I2,Q2\n";
  for (std::size_t n = 0; n < x.size() / 6; ++n) {
    csv += fmt::format("{:.17g}", n / sim.sample_rate_hz);
    for (std::size_t j = 0; j < 6; ++j) csv += fmt::format(",{:.9g}", x[n * 6 + j]);
    csv += '\n';
  }
  write_file(tmp / "sim.csv", csv);
  ImportSetup s;
  s.geometry = sim.geometry;
  s.scene = sim.scene;
  s.carrier_frequency_hz = sim.carrier_frequency_hz;
  ImportOptions o;
  o.time_column = "time_s";
  import_recording(tmp / "sim.csv", s, o, tmp / "imported.h5", "radar import test", false);
  CHECK(read_all(tmp / "imported.h5") == x);

  ProcessOptions p;
  const ProcessResult a = process_recording(tmp / "sim.h5", p), b = process_recording(tmp / "imported.h5", p);
  REQUIRE(a.impact.found);
  REQUIRE(b.impact.found);
  // Same float32 samples, and a rate derived from 17-digit stamps (~1e-15 relative): the
  // speeds can differ only through that rate's rounding, far below 1e-6.
  CHECK(b.impact.speed_mps == Approx(a.impact.speed_mps).epsilon(1e-6));
}
