// The result file of `radar process` and its CSV export: round trip, refusal to write over
// the input, and the CSV layout that spreadsheets and scripts rely on.
#include <catch2/catch.hpp>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "libradar/base/errors.h"
#include "libradar/files/inspect.h"
#include "libradar/files/result_file.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording.h"
#include "tests/support.h"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using namespace radar;

namespace {

struct TempDir : test::TempDir {
  TempDir() : test::TempDir("radar-test-result") {}
  std::string operator/(const std::string& name) const { return file(name); }
};

ProcessResult make_result() {
  ProcessResult r;
  r.num_receivers = 3;
  r.sample_rate_hz = 200e3;
  for (int n = 0; n < 50; ++n) {
    const double t = n * 1e-3;
    r.trajectory.time_s.push_back(t);
    r.trajectory.position_m.push_back(Vec3(0.001 * n, -0.002 * n, 0.4 - 4.905 * t * t));
    r.trajectory.velocity_mps.push_back(Vec3(1.0, -2.0, -9.81 * t));
    for (int k = 0; k < 3; ++k) r.trajectory.path_m.push_back(0.8 + 0.1 * k - 0.01 * n);
  }
  for (int k = 0; k < 3; ++k) {
    ReceiverCorrection c;
    c.gain = 1.0 + 0.01 * k;
    c.skew_rad = 0.02 * k;
    c.dc_i_v = 0.1;
    c.dc_q_v = -0.1 * k;
    c.amplitude_v = 0.5;
    c.residual_rms_v = 1e-3;
    c.arc_turns = 4.5;
    c.gain_sigma = 1e-4;
    c.skew_sigma_rad = 2e-4;
    c.dc_i_sigma_v = 3e-5;
    c.dc_q_sigma_v = 4e-5;
    c.method = k == 1 ? "constants" : "geometric";
    r.iq.push_back(c);
  }
  r.impact = {true, 2.345, 0.004, 0.0312, Vec3(0.01, 0.02, 0.055), 0.01, 0.03, 4000, 2e-5, -2.3, "free-fall fit (g known)",
              1e-4, 0.0, 0.0, "fit", 0.0049};
  r.motion = {true, 0.0102, 0.21, 2040};
  r.locate_residual_rms_m = 3e-5;
  r.gdop_at_rest = 4.2;
  r.lateral_drift = true;
  r.lateral_drift_mps = Eigen::Vector2d(0.01, -0.005), r.lateral_drift_sigma_mps = Eigen::Vector2d(1.3e-5, 1.8e-5);
  r.diagnostics = {"receiver 1: arc shorter than a turn, used stored constants", "second line"};
  r.trajectory.z_error_first = 10;
  for (int j = 0; j < 2; ++j) {
    r.trajectory.z_error_modes_m.emplace_back();
    for (int n = 0; n < 30; ++n) r.trajectory.z_error_modes_m.back().push_back(1e-6 * (j + 1) * std::sin(0.3 * n + j));
  }
  return r;
}

std::string data_error(const std::function<void()>& f) { return test::thrown_message<DataError>(f); }

}  // namespace

TEST_CASE("ResultFile: round trip keeps every field") {
  TempDir tmp;
  const std::string path = tmp / "result.h5";
  const ProcessResult r = make_result();
  write_result(path, r, Provenance::current("radar process in.h5", "{\"a\":1}"), tmp / "in.h5", false);
  const ProcessResult g = read_result(path);

  CHECK(g.num_receivers == 3);
  CHECK(g.sample_rate_hz == r.sample_rate_hz);
  CHECK(g.trajectory.time_s == r.trajectory.time_s);
  CHECK(g.trajectory.position_m == r.trajectory.position_m);
  CHECK(g.trajectory.velocity_mps == r.trajectory.velocity_mps);
  CHECK(g.trajectory.path_m == r.trajectory.path_m);
  CHECK(g.trajectory.z_error_first == 10);
  CHECK(g.trajectory.z_error_modes_m == r.trajectory.z_error_modes_m);
  REQUIRE(g.iq.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(g.iq[k].gain == r.iq[k].gain);
    CHECK(g.iq[k].skew_rad == r.iq[k].skew_rad);
    CHECK(g.iq[k].dc_q_v == r.iq[k].dc_q_v);
    CHECK(g.iq[k].arc_turns == r.iq[k].arc_turns);
    CHECK(g.iq[k].dc_q_sigma_v == r.iq[k].dc_q_sigma_v);
    CHECK(g.iq[k].method == r.iq[k].method);
  }
  CHECK(g.impact.found);
  CHECK(g.impact.speed_mps == r.impact.speed_mps);
  CHECK(g.impact.speed_sigma_mps == r.impact.speed_sigma_mps);
  CHECK(g.impact.position_m == r.impact.position_m);
  CHECK(g.impact.fit_samples == 4000);
  CHECK(g.impact.method == r.impact.method);
  CHECK(g.impact.speed_source == "fit");
  CHECK(g.impact.speed_sigma_from_height_mps == 0.0049);
  CHECK(g.lateral_drift);
  CHECK(g.lateral_drift_mps == r.lateral_drift_mps);
  CHECK(g.lateral_drift_sigma_mps == r.lateral_drift_sigma_mps);
  CHECK(g.motion.found);
  CHECK(g.motion.stop_time_s == r.motion.stop_time_s);
  CHECK(g.motion.rest_samples == 2040);
  CHECK(g.locate_residual_rms_m == r.locate_residual_rms_m);
  CHECK(g.gdop_at_rest == r.gdop_at_rest);
  CHECK(g.diagnostics == r.diagnostics);

  const std::string text = describe_file(path);
  CHECK_THAT(text, Contains("2.345") && Contains("radar process in.h5") && Contains("constants") &&
                       Contains("second line") && Contains("speed source fit"));
}

TEST_CASE("ResultFile: error modes that run past the trajectory are refused, naming the dataset") {
  TempDir tmp;
  const std::string path = tmp / "result.h5";
  write_result(path, make_result(), Provenance::current("test"), tmp / "in.h5", false);
  {
    h5::Node f = h5::open_file_for_update(path);
    h5::write_int_attr(h5::open_group(f, "trajectory"), "z_error_first_sample", 21);  // 21 + 30 > 50 samples
    h5::close_file(f);
  }
  CHECK_THAT(data_error([&] { read_result(path); }),
             Contains("/trajectory/z_error_modes_m: 30 samples from sample 21 run past the trajectory's 50"));
}

TEST_CASE("ResultFile: an empty result (nothing found) round-trips") {
  TempDir tmp;
  const std::string path = tmp / "empty.h5";
  ProcessResult r;
  r.num_receivers = 3;
  r.sample_rate_hz = 1e5;
  write_result(path, r, Provenance::current("radar process"), "", false);
  const ProcessResult g = read_result(path);
  CHECK(g.trajectory.size() == 0);
  CHECK(g.iq.empty());
  CHECK_FALSE(g.impact.found);
  CHECK(g.diagnostics.empty());
  CHECK_THAT(describe_file(path), Contains("not found"));
}

TEST_CASE("ResultFile: refuses the input as output, existing files, and other formats") {
  TempDir tmp;
  const std::string input = tmp / "in.h5", out = tmp / "out.h5";
  const std::string stand_in = "stand-in for a recording";
  std::ofstream(input) << stand_in;
  const ProcessResult r = make_result();
  const Provenance prov = Provenance::current("radar process");

  CHECK_THAT(data_error([&] { write_result(input, r, prov, input, true); }), Contains("would overwrite the input"));
  CHECK_THAT(data_error([&] { write_trajectory_csv(input, r, input, true); }), Contains("would overwrite the input"));
  CHECK(fs::file_size(input) == stand_in.size());  // untouched

  write_result(out, r, prov, input, false);
  CHECK_THAT(data_error([&] { write_result(out, r, prov, input, false); }), Contains("exists (use --force to overwrite)"));
  write_result(out, r, prov, input, true);
  CHECK(std::distance(fs::directory_iterator(tmp.dir), fs::directory_iterator()) == 2);  // no temporaries

  // A recording is not a result: the reader says which format it found.
  RecordingInfo info;
  info.start_time = "2024-01-01T00:00:00Z";
  info.geometry.tx = Vec3(0, -0.3, 0.6);
  info.geometry.rx = {Vec3(0.3, 0, 0.6)};
  const std::string rec = tmp / "rec.h5";
  RecordingWriter w(rec, info, prov);
  w.commit();
  CHECK_THAT(data_error([&] { read_result(rec); }), Contains(rec) && Contains("\"radar-iq\", expected \"radar-result\""));
}

TEST_CASE("ResultFile: the input's size and FNV-1a hash of its ends are stored with its name") {
  TempDir tmp;
  // FNV-1a 64's published test vector (Fowler, Noll, Vo): "foobar" hashes to 85944171f73967e8.
  const std::string small = tmp / "small.h5";
  std::ofstream(small) << "foobar";
  CHECK(input_fingerprint(small).size_bytes == 6);
  CHECK(input_fingerprint(small).fnv1a64_ends == "85944171f73967e8");
  CHECK_THAT(data_error([&] { input_fingerprint(tmp / "missing.h5"); }), Contains("missing.h5") && Contains("identify"));

  // 3 MiB: the first and the last MiB count, the middle does not (the documented limit:
  // hashing them costs milliseconds whatever the size).
  const std::string big = tmp / "big.h5";
  const std::size_t mib = 1 << 20;
  std::string bytes(3 * mib, 'x');
  auto hash_with = [&](std::size_t at) {
    std::string b = bytes;
    if (at < b.size()) b[at] = 'y';
    std::ofstream(big, std::ios::binary | std::ios::trunc) << b;
    return input_fingerprint(big).fnv1a64_ends;
  };
  const std::string plain = hash_with(bytes.size());
  CHECK(hash_with(0) != plain);
  CHECK(hash_with(mib - 1) != plain);
  CHECK(hash_with(2 * mib) != plain);
  CHECK(hash_with(3 * mib - 1) != plain);
  CHECK(hash_with(mib) == plain);
  CHECK(hash_with(2 * mib - 1) == plain);
  bytes.resize(mib + mib / 2);  // under 2 MiB: every byte counts, none twice
  CHECK(hash_with(mib + 7) != hash_with(bytes.size()));

  // The result keeps it beside the input's name; without an input file, neither attribute.
  const ProcessResult r = make_result();
  write_result(tmp / "r.h5", r, Provenance::current("radar process small.h5"), small, false);
  const h5::Node f = h5::open_file(tmp / "r.h5");
  CHECK(h5::read_int_attr(f, "input_size_bytes") == 6);
  CHECK(h5::read_string_attr(f, "input_fnv1a64_ends") == "85944171f73967e8");
  for (const std::string& input : {std::string(), tmp / "gone.h5"}) {
    write_result(tmp / "none.h5", r, Provenance::current("radar process"), input, true);
    const h5::Node g = h5::open_file(tmp / "none.h5");
    CHECK_FALSE(h5::has_attr(g, "input_size_bytes"));
    CHECK_FALSE(h5::has_attr(g, "input_fnv1a64_ends"));
  }
}

TEST_CASE("ResultFile: CSV has the documented header and one row per trajectory point") {
  TempDir tmp;
  const std::string path = tmp / "traj.csv";
  const ProcessResult r = make_result();
  write_trajectory_csv(path, r, tmp / "in.h5", false);
  std::ifstream in(path);
  std::string header;
  std::getline(in, header);
  CHECK(header == "time_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,path0_m,path1_m,path2_m");
  std::size_t rows = 0;
  for (std::string row; std::getline(in, row); ++rows) {
    std::vector<double> cells;
    std::stringstream ss(row);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(std::stod(cell));
    REQUIRE(cells.size() == 10);
    // 9 significant digits: relative error below 5e-9 of each value.
    CHECK(cells[0] == Approx(r.trajectory.time_s[rows]).margin(1e-12));
    CHECK(cells[3] == Approx(r.trajectory.position_m[rows].z()).epsilon(5e-9));
    CHECK(cells[9] == Approx(r.trajectory.path_m[rows * 3 + 2]).epsilon(5e-9));
  }
  CHECK(rows == r.trajectory.size());
  CHECK_THAT(data_error([&] { write_trajectory_csv(path, r, "", false); }), Contains("exists"));
}
