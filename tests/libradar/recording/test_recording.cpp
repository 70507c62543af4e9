// The radar-iq v1 recording: round trips, files written by h5py, and every way a file can be
// bad (each must be a DataError naming the file, never a crash).
#include <catch2/catch.hpp>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/inspect.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording.h"
#include "tests/support.h"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using namespace radar;

namespace {

struct TempDir : test::TempDir {
  TempDir() : test::TempDir("radar-test-recording") {}
  std::string operator/(const std::string& name) const { return file(name); }
};

using test::make_info;

// A slowly rotating phasor per receiver, in volts, laid out as RecordingReader::read.
std::vector<double> make_samples(std::size_t n, std::size_t receivers) {
  std::vector<double> v(n * receivers * 2);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = 0; k < receivers; ++k) {
      v[(i * receivers + k) * 2] = 0.5 * std::cos(1e-3 * i + k) + 0.01 * k;
      v[(i * receivers + k) * 2 + 1] = 0.45 * std::sin(1e-3 * i + k + 0.05) - 0.02;
    }
  return v;
}

void write_recording(const std::string& path, const RecordingInfo& info, const std::vector<double>& v,
                     const Truth* truth = nullptr) {
  RecordingWriter w(path, info, Provenance::current("radar test", "{\"x\":1}"));
  const std::size_t per_sample = info.num_receivers() * 2, n = v.size() / per_sample;
  for (std::size_t first = 0; first < n; first += 1234)  // appends that straddle chunks
    w.append(v.data() + first * per_sample, std::min<std::size_t>(1234, n - first));
  if (truth) w.write_truth(*truth);
  w.commit();
}

std::string data_error(const std::function<void()>& f) { return test::thrown_message<DataError>(f); }

using test::mutate;

bool have_h5py() { return std::system("/usr/bin/python3 -c 'import h5py' >/dev/null 2>&1") == 0; }

}  // namespace

TEST_CASE("Recording: float32 round trip keeps samples, metadata and truth") {
  TempDir tmp;
  const std::string path = tmp / "run.h5";
  const RecordingInfo info = make_info(SampleType::Float32);
  const auto v = make_samples(5000, 3);
  Truth truth;
  truth.time_s = {0.0, 0.1};
  truth.position_m = {Vec3(0, 0, 0.4), Vec3(0, 0, 0.35)};
  truth.velocity_mps = {Vec3::Zero(), Vec3(0, 0, -0.98)};
  truth.path_m = {1, 2, 3, 4, 5, 6};
  truth.contact_time_s = 0.2;
  truth.gain = {1.0, 1.1, 0.9};
  write_recording(path, info, v, &truth);

  RecordingReader rd(path);
  const RecordingInfo& got = rd.info();
  CHECK(got.num_samples == 5000);
  CHECK(got.num_receivers() == 3);
  CHECK(got.sample_type == SampleType::Float32);
  CHECK(got.sample_rate_hz == info.sample_rate_hz);
  CHECK(got.carrier_frequency_hz == info.carrier_frequency_hz);
  CHECK(got.start_time == info.start_time);
  CHECK(got.description == info.description);
  CHECK(got.chunk_samples == 1000);
  CHECK(got.geometry.rx[2] == info.geometry.rx[2]);
  CHECK(got.scene.bed_refractive_index == 1.03);
  CHECK(got.scene.projectile_mass_kg < 0);  // not written: the steel-sphere default remains
  CHECK(got.writer_command_line == "radar test");
  CHECK_FALSE(got.writer_version.empty());
  REQUIRE(got.has_truth);

  std::vector<double> out(v.size());
  rd.read(0, 5000, out.data());
  for (std::size_t i = 0; i < v.size(); ++i)  // float32 storage: exactly the rounded value
    REQUIRE(out[i] == static_cast<double>(static_cast<float>(v[i])));

  const Truth t = rd.read_truth();
  CHECK(t.time_s == truth.time_s);
  CHECK(t.position_m[1] == truth.position_m[1]);
  CHECK(t.path_m == truth.path_m);
  CHECK(t.contact_time_s == 0.2);
  CHECK(t.gain == truth.gain);
  CHECK(t.snr_db.empty());  // not written, so absent
  CHECK_FALSE(t.geometry);   // as in files written before the truth kept its geometry
}

TEST_CASE("Recording: the truth's geometry round-trips, and half of it is a DataError") {
  TempDir tmp;
  const std::string path = tmp / "truth.h5";
  const RecordingInfo info = make_info(SampleType::Float32);
  Truth truth;
  truth.time_s = {0.0};
  truth.position_m = {Vec3(0, 0, 0.4)};
  truth.velocity_mps = {Vec3::Zero()};
  truth.path_m = {1, 2, 3};
  truth.phase0_rad = {0.3, 1.2, -2.0};
  Geometry g = info.geometry;
  g.rx[1].y() += 0.013;  // not the file's /geometry: what a calibration set's truth holds
  truth.geometry = g;
  write_recording(path, info, make_samples(10, 3), &truth);
  {
    RecordingReader rd(path);
    const Truth t = rd.read_truth();
    REQUIRE(t.geometry);
    CHECK(t.geometry->tx == g.tx);
    CHECK(t.geometry->rx == g.rx);
    CHECK(rd.info().geometry.rx[1] == info.geometry.rx[1]);
    CHECK(t.phase0_rad == truth.phase0_rad);
  }
  mutate(path, [](h5::Node& f) { H5Ldelete(f.id(), "truth/rx_m", H5P_DEFAULT); });
  CHECK_THAT(data_error([&] { RecordingReader(path).read_truth(); }),
             Contains(path) && Contains("/truth/rx_m: missing (needed with tx_m)"));

  truth.geometry->rx.pop_back();
  CHECK_THAT(test::thrown_message<ConfigError>([&] { write_recording(tmp / "short.h5", info, make_samples(10, 3), &truth); }),
             Contains("truth.geometry.rx count"));
}

TEST_CASE("Recording: int16 round trip is within half a count, saturating out of range") {
  TempDir tmp;
  const std::string path = tmp / "run16.h5";
  const RecordingInfo info = make_info(SampleType::Int16);
  auto v = make_samples(3000, 3);
  v[0] = 100.0;   // far above full scale (32767 * 1e-4 = 3.28 V)
  v[1] = -100.0;  // far below
  write_recording(path, info, v);

  RecordingReader rd(path);
  REQUIRE(rd.info().sample_type == SampleType::Int16);
  CHECK(rd.info().scale == info.scale);
  std::vector<double> out(v.size());
  rd.read(0, 3000, out.data());
  CHECK(out[0] == 32767 * info.scale);
  CHECK(out[1] == -32768 * info.scale);
  // Rounding to the nearest count errs by at most half a count; 1e-12 V covers the double
  // arithmetic of v / scale and q * scale.
  for (std::size_t i = 2; i < v.size(); ++i) REQUIRE(std::abs(out[i] - v[i]) <= 0.5 * info.scale + 1e-12);
}

TEST_CASE("Recording: chunked reads equal one whole read") {
  TempDir tmp;
  const std::string path = tmp / "run.h5";
  const auto v = make_samples(7001, 3);
  write_recording(path, make_info(SampleType::Int16, 512), v);
  RecordingReader rd(path);
  std::vector<double> whole(v.size()), pieces(v.size());
  rd.read(0, 7001, whole.data());
  for (std::size_t first = 0; first < 7001; first += 777)  // not a multiple of the chunk
    rd.read(first, std::min<std::size_t>(777, 7001 - first), pieces.data() + first * 6);
  CHECK(whole == pieces);
  rd.read(7001, 0, pieces.data());  // an empty read at the end is allowed
  CHECK_THROWS_AS(rd.read(7000, 2, pieces.data()), std::out_of_range);
}

TEST_CASE("Recording: reads files written by h5py") {
  if (!have_h5py()) {
    WARN("skipped: /usr/bin/python3 cannot import h5py (apt-get install python3-h5py)");
    return;
  }
  TempDir tmp;
  const std::string script = tmp / "write.py";
  // What a lab script typically does: str attributes (variable-length UTF-8), Python ints
  // (int64), 1-element arrays and float32 where scalars are meant, a fixed-length byte
  // string, gzip compression, numpy's own chunking choices.
  std::ofstream(script) << R"PY(
import sys, h5py, numpy as np
path, kind = sys.argv[1], sys.argv[2]
N, R = 5000, 3
n = np.arange(N)
iq = np.zeros((N, R, 2))
for k in range(R):
    iq[:, k, 0] = 0.3 * np.cos(0.002 * n + k)
    iq[:, k, 1] = 0.2 * np.sin(0.002 * n + k) + 0.01
with h5py.File(path, 'w') as f:
    f.attrs['format'] = 'radar-iq'
    f.attrs['format_version'] = 1
    f.attrs['sample_rate_hz'] = np.array([100000.0])
    f.attrs['carrier_frequency_hz'] = np.float32(9.5e9)
    f.attrs['start_time'] = np.bytes_(b'2024-05-01T12:00:00Z')
    f.attrs['description'] = 'bench \u00b5 test'
    if kind == 'int16':
        d = f.create_dataset('iq', data=np.round(iq / 1e-4).astype('<i2'), chunks=(1000, R, 2), compression='gzip')
        d.attrs['scale'] = np.array([1e-4])
    else:
        f.create_dataset('iq', data=iq.astype(np.float32), compression='gzip')
    f['geometry/tx'] = np.array([0.0, -0.3, 0.6])
    f['geometry/rx'] = np.array([[0.3, 0, 0.6], [-0.3, 0, 0.6], [0, 0.3, 0.6]], dtype=np.float32)
    s = f.create_group('scene')
    s.attrs['initial_position_m'] = [0.0, 0.0, 0.4]
    s.attrs['bed_surface_z_m'] = np.array([0.05])
    s.attrs['projectile_radius_m'] = np.float32(0.005)
    s.attrs['gravity_mps2'] = 10
)PY";
  for (const std::string kind : {"float32", "int16"}) {
    const std::string path = tmp / ("h5py-" + kind + ".h5");
    REQUIRE(std::system(("/usr/bin/python3 " + script + " " + path + " " + kind).c_str()) == 0);
    RecordingReader rd(path);
    const RecordingInfo& info = rd.info();
    CHECK(info.sample_rate_hz == 100000.0);
    CHECK(info.carrier_frequency_hz == static_cast<double>(9.5e9f));
    CHECK(info.start_time == "2024-05-01T12:00:00Z");
    CHECK(info.description == "bench \xc2\xb5 test");
    CHECK(info.writer_version.empty());  // provenance is optional for other tools
    CHECK(info.scene.gravity_mps2 == 10.0);
    CHECK(info.scene.projectile_radius_m == static_cast<double>(0.005f));
    CHECK(info.geometry.rx[1].x() == -0.3f);
    REQUIRE(info.num_samples == 5000);
    std::vector<double> out(5000 * 6);
    rd.read(0, 5000, out.data());
    // float32: numpy's and glibc's cos may differ in the last bit, 1e-6 V is ten float32
    // ulps at 0.3 V; int16: half a count of 1e-4 V.
    const double tol = kind == "int16" ? 0.5e-4 + 1e-12 : 1e-6;
    for (std::size_t i = 0; i < 5000; i += 7)
      for (std::size_t k = 0; k < 3; ++k) {
        REQUIRE(std::abs(out[(i * 3 + k) * 2] - 0.3 * std::cos(0.002 * i + k)) <= tol);
        REQUIRE(std::abs(out[(i * 3 + k) * 2 + 1] - (0.2 * std::sin(0.002 * i + k) + 0.01)) <= tol);
      }
  }
}

TEST_CASE("Recording: bad layouts are DataErrors naming the file and the object") {
  TempDir tmp;
  const std::string path = tmp / "bad.h5";
  write_recording(path, make_info(SampleType::Int16), make_samples(100, 3));
  const auto message = [&] { return data_error([&] { RecordingReader rd(path); }); };

  SECTION("unknown format_version") {
    mutate(path, [](h5::Node& f) { h5::write_int_attr(f, "format_version", 2); });
    CHECK_THAT(message(), Contains(path) && Contains("unsupported format_version 2 (this reader knows 1)"));
  }
  SECTION("not a radar-iq file") {
    mutate(path, [](h5::Node& f) { h5::write_string_attr(f, "format", "radar-result"); });
    CHECK_THAT(message(), Contains(path) && Contains("root attribute format"));
  }
  SECTION("missing /iq") {
    mutate(path, [](h5::Node& f) { H5Ldelete(f.id(), "iq", H5P_DEFAULT); });
    CHECK_THAT(message(), Contains(path) && Contains("/iq: missing"));
  }
  SECTION("/iq of the wrong shape") {
    mutate(path, [](h5::Node& f) {
      H5Ldelete(f.id(), "iq", H5P_DEFAULT);
      const std::vector<double> zeros(100 * 3 * 3);
      h5::write_doubles(f, "iq", zeros.data(), {100, 3, 3});
    });
    CHECK_THAT(message(), Contains(path) && Contains("/iq: shape [100, 3, 3]"));
  }
  SECTION("/iq as float64") {
    mutate(path, [](h5::Node& f) {
      H5Ldelete(f.id(), "iq", H5P_DEFAULT);
      const std::vector<double> zeros(100 * 3 * 2);
      h5::write_doubles(f, "iq", zeros.data(), {100, 3, 2});
    });
    CHECK_THAT(message(), Contains(path) && Contains("/iq: sample type") && Contains("float32 or int16"));
  }
  SECTION("geometry with fewer receivers than /iq") {
    mutate(path, [](h5::Node& f) {
      H5Ldelete(f.id(), "geometry/rx", H5P_DEFAULT);
      const h5::Node g = h5::open_group(f, "geometry");
      const double rx[6] = {0.3, 0, 0.6, -0.3, 0, 0.6};
      h5::write_doubles(g, "rx", rx, {2, 3});
    });
    CHECK_THAT(message(), Contains(path) && Contains("/geometry/rx: 2 receivers, but /iq has 3"));
  }
  SECTION("int16 without scale") {
    mutate(path, [](h5::Node& f) { H5Adelete_by_name(f.id(), "iq", "scale", H5P_DEFAULT); });
    CHECK_THAT(message(), Contains(path) && Contains("/iq attribute scale: missing"));
  }
  SECTION("missing required scene attribute") {
    mutate(path, [](h5::Node& f) { H5Adelete_by_name(f.id(), "scene", "bed_surface_z_m", H5P_DEFAULT); });
    CHECK_THAT(message(), Contains(path) && Contains("/scene attribute bed_surface_z_m: missing"));
  }
  SECTION("scene value out of range (a ConfigError from Scene::validate, rewrapped)") {
    mutate(path, [](h5::Node& f) { h5::write_double_attr(h5::open_group(f, "scene"), "gravity_mps2", -9.81); });
    CHECK_THAT(message(), Contains(path) && Contains("scene.gravity_mps2"));
  }
  SECTION("string where a number is expected") {
    mutate(path, [](h5::Node& f) { h5::write_string_attr(f, "sample_rate_hz", "200 kHz"); });
    CHECK_THAT(message(), Contains(path) && Contains("root attribute sample_rate_hz: expected a number"));
  }
}

// Found by fuzz_recording (tests/fuzz/corpus/recording/regress-*): values and sizes that no
// writer of ours produces, but a file can hold.
TEST_CASE("Recording: out-of-range integers, gaps and declared sizes are DataErrors, not undefined behaviour") {
  TempDir tmp;
  const std::string path = tmp / "hostile.h5";
  write_recording(path, make_info(SampleType::Float32), make_samples(100, 3));
  const auto message = [&] { return data_error([&] { RecordingReader rd(path); }); };

  SECTION("a uint64 format_version of 2^64 - 1 (no long long holds it)") {
    mutate(path, [](h5::Node& f) {
      H5Adelete(f.id(), "format_version");
      const h5::Handle s(H5Screate(H5S_SCALAR), H5Sclose);
      const h5::Handle a(H5Acreate2(f.id(), "format_version", H5T_STD_U64LE, s.id(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
      const unsigned long long v = ~0ull;
      H5Awrite(a.id(), H5T_NATIVE_ULLONG, &v);
    });
    CHECK_THAT(message(), Contains(path) && Contains("root attribute format_version") && Contains("64-bit integer"));
  }
  SECTION("an interrupted file's gap at sample 1e30 (no uint64 holds it)") {
    mutate(path, [](h5::Node& f) {
      h5::write_int_attr(f, "recording_complete", 0);
      const double gap[2] = {1e30, 1};
      h5::write_doubles(f, "gaps", gap, {1, 2});
    });
    CHECK_THAT(message(), Contains(path) && Contains("/gaps: row 0") && Contains("below 2^53"));
  }
  SECTION("/geometry/rx declaring 2^40 rows in chunks never written") {
    mutate(path, [](h5::Node& f) {
      H5Ldelete(f.id(), "geometry/rx", H5P_DEFAULT);
      const hsize_t dims[2] = {hsize_t(1) << 40, 3}, maxdims[2] = {H5S_UNLIMITED, 3}, chunk[2] = {64, 3};
      const h5::Handle s(H5Screate_simple(2, dims, maxdims), H5Sclose);
      const h5::Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
      H5Pset_chunk(dcpl.id(), 2, chunk);
      const h5::Node g = h5::open_group(f, "geometry");
      h5::Handle(H5Dcreate2(g.id(), "rx", H5T_IEEE_F64LE, s.id(), H5P_DEFAULT, dcpl.id(), H5P_DEFAULT), H5Dclose);
    });
    CHECK_THAT(message(), Contains(path) && Contains("/geometry/rx: declares 3298534883328 values but stores 0 bytes"));
  }
}

TEST_CASE("Recording: files that are not HDF5, empty or truncated are DataErrors") {
  TempDir tmp;
  const std::string good = tmp / "good.h5";
  write_recording(good, make_info(SampleType::Float32), make_samples(20000, 3));
  const std::string text = tmp / "text.h5", empty = tmp / "empty.h5", cut = tmp / "cut.h5";
  std::ofstream(text) << "time,i,q\n0,1,2\n";
  std::ofstream(empty).flush();
  fs::copy_file(good, cut);
  fs::resize_file(cut, fs::file_size(good) / 2);

  CHECK_THAT(data_error([&] { RecordingReader rd(text); }), Contains(text) && Contains("not an HDF5 file"));
  CHECK_THAT(data_error([&] { RecordingReader rd(empty); }), Contains(empty) && Contains("empty"));
  CHECK_THAT(data_error([&] { RecordingReader rd(cut); }), Contains(cut) && Contains("truncated"));
  CHECK_THAT(data_error([&] { RecordingReader rd(tmp / "absent.h5"); }), Contains("no such file"));
  CHECK_THAT(data_error([&] { describe_file(cut); }), Contains(cut));
}

TEST_CASE("Recording: a writer never leaves a file unless committed, and never overwrites by accident") {
  TempDir tmp;
  const std::string path = tmp / "out.h5";
  const auto v = make_samples(100, 3);
  {
    RecordingWriter w(path, make_info(SampleType::Float32), Provenance::current("radar test"));
    w.append(v.data(), 100);
  }  // destroyed without commit(), as when an exception unwinds
  CHECK(fs::is_empty(tmp.dir));  // neither the final name nor the temporary

  write_recording(path, make_info(SampleType::Float32), v);
  CHECK_THAT(data_error([&] { RecordingWriter w(path, make_info(SampleType::Float32), Provenance{}); }),
             Contains(path) && Contains("exists (use --force to overwrite)"));
  RecordingWriter forced(path, make_info(SampleType::Int16), Provenance{}, /*overwrite=*/true);
  forced.commit();
  CHECK(RecordingReader(path).info().sample_type == SampleType::Int16);
  CHECK(std::distance(fs::directory_iterator(tmp.dir), fs::directory_iterator()) == 1);

  // --force must still not make the input its own output, whatever the spelling.
  CHECK_THAT(data_error([&] { AtomicFile a(tmp / "./out.h5", true, path); }), Contains("would overwrite the input"));
  CHECK_THROWS_AS(RecordingWriter(path, make_info(SampleType::Float32, 0), Provenance{}, true), ConfigError);
}

TEST_CASE("Recording: info reports completeness and the SNR of a synthetic run") {
  TempDir tmp;
  const std::string path = tmp / "snr.h5";
  // 50 ms at rest, then 15 turns of a circle of 0.5 V at 30 dB: sigma = 0.5 / sqrt(2000).
  const std::size_t n = 40000, rest = 10000;
  const double amplitude = 0.5, sigma = amplitude / std::sqrt(2000.0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> v(n * 3 * 2);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = 0; k < 3; ++k) {
      const double phi = 0.3 * k + (i < rest ? 0.0 : 2 * M_PI * 15.0 * (i - rest) / (n - rest));
      v[(i * 3 + k) * 2] = amplitude * std::cos(phi) + 0.05 + noise(rng);
      v[(i * 3 + k) * 2 + 1] = amplitude * std::sin(phi) - 0.03 + noise(rng);
    }
  write_recording(path, make_info(SampleType::Float32), v);
  const std::string text = describe_file(path);
  CHECK_THAT(text, Contains("complete") && Contains("N = 40000") && Contains("float32") && Contains("rx2"));
  // The noise variance comes from ~4000 differences per component (about 1.6 % relative
  // error, 0.07 dB); the circle fit's radius is unbiased to O(sigma^2 / A). 29.8 .. 30.2 dB
  // leaves three times that margin.
  const auto count_in_range = [&] {
    int hits = 0;
    for (const char* s : {"SNR ~29.8", "SNR ~29.9", "SNR ~30.0", "SNR ~30.1", "SNR ~30.2"})
      for (std::size_t pos = text.find(s); pos != std::string::npos; pos = text.find(s, pos + 1)) ++hits;
    return hits;
  };
  INFO(text);
  CHECK(count_in_range() == 3);

  // Extend /iq without writing: those chunks read as zeros, which only the storage reveals.
  mutate(path, [](h5::Node& f) {
    const h5::Node iq = h5::open_dataset(f, "iq");
    const hsize_t dims[3] = {50000, 3, 2};
    H5Dset_extent(iq.id(), dims);
  });
  CHECK_THAT(describe_file(path), Contains("INCOMPLETE") && Contains("never written"));
}

TEST_CASE("Recording: the scene's declarations round-trip through /scene, and bad ones name the attribute") {
  TempDir tmp;
  const std::string path = tmp / "declared.h5";
  RecordingInfo info = make_info(SampleType::Float32);
  info.scene.receiver_constants = {ReceiverConstants{1.1, 0.07}, std::nullopt, ReceiverConstants{0.9, -0.1}};
  info.scene.bed_index_model = "estimate";
  info.scene.lateral_drift = true;
  write_recording(path, info, make_samples(100, 3));
  {
    const RecordingReader rd(path);
    const Scene& got = rd.info().scene;
    REQUIRE(got.receiver_constants.size() == 3);
    CHECK(got.receiver_constants[0]->gain == 1.1);
    CHECK(got.receiver_constants[0]->skew_rad == Approx(0.07).epsilon(1e-14));  // stored in degrees
    CHECK_FALSE(got.receiver_constants[1]);
    CHECK(got.receiver_constants[2]->gain == 0.9);
    CHECK(got.bed_index_model == "estimate");
    CHECK(got.lateral_drift);
  }
  const std::string plain = tmp / "plain.h5";  // nothing declared: nothing written, defaults read
  write_recording(plain, make_info(SampleType::Float32), make_samples(100, 3));
  {
    const RecordingReader rd(plain);
    const Scene& got = rd.info().scene;
    CHECK(got.receiver_constants.empty());
    CHECK(got.bed_index_model == "known");
    CHECK_FALSE(got.lateral_drift);
  }
  int edits = 0;
  const auto edit_scene = [&](const std::function<void(const h5::Node&)>& f) {
    const std::string edited = tmp / ("edited" + std::to_string(edits++) + ".h5");
    write_recording(edited, info, make_samples(100, 3));
    mutate(edited, [&](h5::Node& root) { f(h5::open_group(root, "scene")); });
    return data_error([&] { RecordingReader r(edited); });
  };
  const double two[2] = {1.0, 1.0};
  CHECK_THAT(edit_scene([&](const h5::Node& s) { h5::write_doubles_attr(s, "receiver_constants_gain", two, 2); }),
             Catch::Contains("receiver_constants_gain") && Catch::Contains("expected 3 values"));
  CHECK_THAT(edit_scene([](const h5::Node& s) { H5Adelete(s.id(), "receiver_constants_skew_deg"); }),
             Catch::Contains("receiver_constants_skew_deg") && Catch::Contains("missing"));
  const double bad_gain[3] = {1.1, NAN, -1.0};
  CHECK_THAT(edit_scene([&](const h5::Node& s) { h5::write_doubles_attr(s, "receiver_constants_gain", bad_gain, 3); }),
             Catch::Contains("scene.receiver_constants[2].gain"));
  CHECK_THAT(edit_scene([](const h5::Node& s) { h5::write_string_attr(s, "bed_index_model", "guess"); }),
             Catch::Contains("scene.bed_index_model") && Catch::Contains("guess"));
  CHECK_THAT(edit_scene([](const h5::Node& s) { h5::write_int_attr(s, "lateral_drift", 2); }),
             Catch::Contains("lateral_drift") && Catch::Contains("must be 0 or 1"));
}
