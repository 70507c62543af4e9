#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>

#include "daq/sources.h"
#include "tests/support.h"

using namespace radar;
using namespace radar::daq;

namespace {

// Everything `src` streams until `samples` are out, as volts (the RecordingReader layout).
std::vector<double> stream_volts(Source& src, std::size_t samples) {
  const std::size_t R = src.info().num_receivers();
  std::vector<double> all, block;
  Block b;
  std::uint64_t expect_first = 0, expect_seq = 0;
  while (all.size() < samples * R * 2 && src.next(b)) {
    CHECK(b.first_index == expect_first);
    CHECK(b.sequence == expect_seq++);
    expect_first += b.num_samples;
    block.resize(b.num_samples * R * 2);
    to_volts(src.info(), b, block.data());
    all.insert(all.end(), block.begin(), block.end());
  }
  all.resize(std::min(all.size(), samples * R * 2));
  return all;
}

SimSourceOptions unpaced_timer(const SimOptions& scene, std::size_t block) {
  SimSourceOptions o;
  o.block_samples = block;
  o.paced = false;
  o.first_drop_s = scene.release_time_s;
  o.drop_period_s = 100;
  return o;
}

// Index of the first value that differs, or -1: keeps a failure's message short.
long first_difference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return long(std::min(a.size(), b.size()));
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i] != b[i]) return long(i);
  return -1;
}

}  // namespace

TEST_CASE("SimSource: the first timed drop reproduces radar sim's file sample for sample") {
  test::TempDir tmp;
  for (SampleType type : {SampleType::Float32, SampleType::Int16}) {
    SimOptions scene = test::sample_scene(0.1, 7);
    scene.sample_type = type;
    simulate_to_file(scene, tmp.file("run.h5"), Provenance::current("test"), true);
    RecordingReader file(tmp.file("run.h5"));
    const std::size_t N = file.info().num_samples;
    std::vector<double> expected(N * 3 * 2);
    file.read(0, N, expected.data());
    SimSource src(scene, unpaced_timer(scene, 1000), "sim");
    CHECK(src.info().recording.scale == file.info().scale);
    CHECK(first_difference(stream_volts(src, N), expected) == -1);  // exact: same synthesis, same conversion
  }
}

TEST_CASE("SimSource: any block size gives the same stream") {
  const SimOptions scene = test::sample_scene(0.05, 3);
  SimSource a(scene, unpaced_timer(scene, 4096), "a"), b(scene, unpaced_timer(scene, 333), "b");
  CHECK(first_difference(stream_volts(a, 30000), stream_volts(b, 30000)) == -1);
}

TEST_CASE("SimSource: a trigger starts a drop, refused while one is under way") {
  const SimOptions scene = test::sample_scene(0.05, 3);
  SimSourceOptions o;
  o.paced = false;
  SimSource src(scene, o, "sim");
  Block b;
  REQUIRE(src.next(b));
  CHECK(src.status().find("at rest, 0 drops") == 0);
  CHECK(src.trigger());
  REQUIRE(src.next(b));
  CHECK_FALSE(src.trigger());
  CHECK(src.status().find("dropping, 1 drops") == 0);
  for (int i = 0; i < 140; ++i) REQUIRE(src.next(b));  // 1.4 s: past the drop (0.35 s) and its rest (1 s)
  CHECK(src.status().find("at rest, 1 drops") == 0);
  CHECK(src.trigger());
}

TEST_CASE("SimSource: a timer shorter than the drop is refused") {
  const SimOptions scene = test::sample_scene(0.1, 1);
  SimSourceOptions o;
  o.drop_period_s = 0.2;  // the drop lasts 0.35 s
  CHECK_THROWS_WITH(SimSource(scene, o, "sim"), Catch::Contains("sim_source.drop_period_s = 0.2"));
  o.drop_period_s = 0;
  o.block_samples = 0;
  CHECK_THROWS_WITH(SimSource(scene, o, "sim"), Catch::Contains("sim_source.block_samples"));
}

TEST_CASE("SimSource: paced, it never runs ahead of real time") {
  const SimOptions scene = test::sample_scene(0.1, 1);
  SimSourceOptions o;
  o.block_samples = 2000;
  SimSource src(scene, o, "sim");
  const auto t0 = std::chrono::steady_clock::now();
  Block b;
  for (int i = 0; i < 10; ++i) REQUIRE(src.next(b));  // 0.1 s of samples
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(elapsed >= 0.1);  // never faster than real time
  // Nor paced per sample or per block too long: 10 blocks of 10 ms synthesise in milliseconds,
  // so even a loaded CI machine stays far under 10 times real time.
  CHECK(elapsed < 1.0);
  src.stop();
  CHECK_FALSE(src.next(b));
}

TEST_CASE("ReplaySource: streams the file's own numbers, then ends") {
  test::TempDir tmp;
  SimOptions scene = test::sample_scene(0.05, 9);
  scene.sample_type = SampleType::Int16;
  simulate_to_file(scene, tmp.file("run.h5"), Provenance::current("test"), true);
  RecordingReader file(tmp.file("run.h5"));
  const std::size_t N = file.info().num_samples;
  std::vector<double> expected(N * 3 * 2);
  file.read(0, N, expected.data());
  ReplaySource src(tmp.file("run.h5"), 1500, false);
  CHECK(first_difference(stream_volts(src, N + 1), expected) == -1);
  Block b;
  CHECK_FALSE(src.next(b));
}

TEST_CASE("SimSource: the sphere is put back between blocks, marked, and rests before the next drop") {
  const SimOptions scene = test::sample_scene(0.05, 5);
  SimSourceOptions o;
  o.paced = false;
  o.block_samples = 2000;  // 10 ms
  SimSource src(scene, o, "sim");
  Block b;
  REQUIRE(src.next(b));
  REQUIRE(src.trigger());
  std::uint64_t resets = 0, reset_at = 0;
  for (int i = 0; i < 150; ++i) {  // 1.5 s: the drop (0.31 s) and its rest in the bed (1 s)
    REQUIRE(src.next(b));
    if (b.reset) ++resets, reset_at = b.first_index;
  }
  REQUIRE(resets == 1);
  CHECK(reset_at % o.block_samples == 0);
  // The drop ends with a block: from its start (block 1) through its samples, rounded up.
  const double drop_s = scene.duration_s - scene.release_time_s + o.rest_after_s;
  CHECK(reset_at == (1 + std::uint64_t(std::ceil(drop_s * scene.sample_rate_hz / o.block_samples))) * o.block_samples);
  // Asked at once, the next drop waits for rest_before_s of rest after the reset.
  CHECK(src.trigger());
  const std::uint64_t earliest = reset_at + std::uint64_t(o.rest_before_s * scene.sample_rate_hz);
  while (b.first_index + b.num_samples < earliest) {
    REQUIRE(src.next(b));
    CHECK(src.status().find("at rest, 1 drops") == 0);
  }
  REQUIRE(src.next(b));
  CHECK(src.status().find("dropping, 2 drops") == 0);
}
