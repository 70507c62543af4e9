// The growing recording (LiveRecordingWriter, HDF5 SWMR): what readers see of it finished,
// while it is written, and after its writer was killed.
#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/files/inspect.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording.h"
#include "libradar/recording/recording_live.h"
#include "tests/support.h"

using Catch::Matchers::Contains;
using namespace radar;

namespace {

constexpr std::size_t kR = 3;  // receivers of test::make_info

// Blocks of random raw samples in the file's type, of uneven sizes, as bytes.
struct RawBlocks {
  std::vector<std::vector<std::uint8_t>> blocks;
  std::vector<std::size_t> counts;
  std::size_t total = 0;
  RawBlocks(SampleType type, std::size_t n_blocks, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<std::size_t> size(1, 1700);  // across chunk boundaries of 500
    std::uniform_int_distribution<int> count(-32768, 32767);
    std::normal_distribution<float> volts(0.0f, 0.5f);
    for (std::size_t b = 0; b < n_blocks; ++b) {
      const std::size_t n = size(rng), values = n * kR * 2;
      std::vector<std::uint8_t> bytes(values * (type == SampleType::Int16 ? 2 : 4));
      for (std::size_t i = 0; i < values; ++i) {
        if (type == SampleType::Int16) {
          const auto v = static_cast<std::int16_t>(count(rng));
          std::memcpy(bytes.data() + 2 * i, &v, 2);  // x86: little-endian, the file's order
        } else {
          const float v = volts(rng);
          std::memcpy(bytes.data() + 4 * i, &v, 4);
        }
      }
      blocks.push_back(std::move(bytes));
      counts.push_back(n);
      total += n;
    }
  }
  // The bytes of all blocks in order, as /iq holds them.
  std::vector<std::uint8_t> concatenated(std::size_t n_blocks) const {
    std::vector<std::uint8_t> all;
    for (std::size_t b = 0; b < n_blocks; ++b) all.insert(all.end(), blocks[b].begin(), blocks[b].end());
    return all;
  }
};

// Raw value i of `bytes` in volts, as RecordingReader::read gives it.
double volts_of(SampleType type, const std::uint8_t* bytes, std::size_t i, double scale) {
  std::int16_t c = 0;
  float f = 0;
  if (type == SampleType::Int16) std::memcpy(&c, bytes + 2 * i, 2);
  else std::memcpy(&f, bytes + 4 * i, 4);
  return type == SampleType::Int16 ? c * scale : f;
}

// /iq's bytes as stored, read in the file's own type so that no conversion can hide a change.
std::vector<std::uint8_t> stored_bytes(const std::string& path) {
  const h5::Node f = h5::open_file(path);
  const h5::Node iq = h5::open_dataset(f, "iq");
  const h5::Handle type(H5Dget_type(iq.id()), H5Tclose);
  const auto dims = h5::dataset_shape(iq);
  std::vector<std::uint8_t> out(dims[0] * dims[1] * dims[2] * H5Tget_size(type.id()));
  if (!out.empty()) REQUIRE(H5Dread(iq.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0);
  return out;
}

// Runs `child` in a forked process, which must end by _exit or a signal (never return into
// Catch); returns its wait status.
int run_child(const std::function<void()>& child) {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    try {
      child();
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  return status;
}

bool have_h5py() { return std::system("/usr/bin/python3 -c 'import h5py' >/dev/null 2>&1") == 0; }

}  // namespace

TEST_CASE("LiveRecording: raw int16 and float32 blocks of uneven sizes read back bit-identical, gaps too") {
  test::TempDir tmp("radar-test-live");
  for (const SampleType type : {SampleType::Int16, SampleType::Float32}) {
    const std::string path = tmp.file(type == SampleType::Int16 ? "i16.h5" : "f32.h5");
    RecordingInfo info = test::make_info(type, 500);
    info.stream_first_index = 123456789012;
    const RawBlocks raw(type, 12, 7);
    const std::size_t sample_bytes = raw.blocks[0].size() / raw.counts[0];
    std::vector<std::uint8_t> expected;
    std::vector<RecordingGap> gaps;
    {
      LiveRecordingWriter w(path, info, Provenance::current("radar test"));
      for (std::size_t b = 0; b < raw.blocks.size(); ++b) {
        if (b == 3) {  // one block in volts: converting back to the same counts or floats
          std::vector<double> volts(raw.counts[b] * kR * 2);
          for (std::size_t i = 0; i < volts.size(); ++i) volts[i] = volts_of(type, raw.blocks[b].data(), i, info.scale);
          w.append_volts(volts.data(), raw.counts[b]);
        } else {
          w.append_raw(raw.blocks[b].data(), raw.counts[b]);
        }
        expected.insert(expected.end(), raw.blocks[b].begin(), raw.blocks[b].end());
        if (b < 2) {  // a gap after each of the first two blocks, one longer than a chunk
          const RecordingGap g{w.samples_written(), b == 0 ? 650u : 1u};
          w.add_gap(g.file_index, g.missing);
          w.append_zeros(g.missing);
          expected.resize(expected.size() + g.missing * sample_bytes, 0);
          gaps.push_back(g);
        }
        if (b == 5) w.flush();  // a flush on the way changes nothing in the end
      }
      CHECK(w.samples_written() == raw.total + 651);
      w.finish();
    }
    RecordingReader rd(path);
    const RecordingInfo& got = rd.info();
    CHECK(got.complete);
    CHECK(got.stream_first_index == 123456789012);
    CHECK(got.num_samples == raw.total + 651);
    CHECK(got.sample_type == type);
    CHECK(got.chunk_samples == 500);
    CHECK(got.gaps == gaps);
    CHECK(got.missing_samples() == 651);
    CHECK(stored_bytes(path) == expected);
    // And through the reader, in volts: int16 counts times the scale, float32 widened exactly.
    std::vector<double> volts(got.num_samples * kR * 2);
    rd.read(0, got.num_samples, volts.data());
    CHECK(volts[(raw.counts[0] + 650) * kR * 2] == volts_of(type, raw.blocks[1].data(), 0, info.scale));
    CHECK(volts[raw.counts[0] * kR * 2] == 0.0);  // the gap's first sample
  }
}

TEST_CASE("LiveRecording: a writer killed with SIGKILL leaves a readable file up to its last flush") {
  test::TempDir tmp("radar-test-live");
  const std::string path = tmp.file("killed.h5");
  const RawBlocks raw(SampleType::Int16, 10, 11);
  constexpr std::size_t kRepeats = 15;  // of all blocks, about 1.5 MB
  std::size_t flushed = 0;
  for (std::size_t b = 0; b < 6; ++b) flushed += raw.counts[b];
  const int status = run_child([&] {
    LiveRecordingWriter w(path, test::make_info(SampleType::Int16, 500), Provenance::current("radar test"));
    for (std::size_t b = 0; b < raw.blocks.size(); ++b) {
      w.append_raw(raw.blocks[b].data(), raw.counts[b]);
      if (b == 2) w.add_gap(w.samples_written(), 3), w.append_zeros(3);  // a gap before the flush
      if (b == 5) w.flush();
    }
    // More than HDF5's 1 MiB chunk cache unflushed, so that some of it reaches the disk
    // unasked, in whatever order the caches evict it.
    for (std::size_t rep = 0; rep < kRepeats; ++rep)
      for (std::size_t b = 0; b < raw.blocks.size(); ++b) w.append_raw(raw.blocks[b].data(), raw.counts[b]);
    ::kill(::getpid(), SIGKILL);  // blocks 6..9 and the repeats appended, never flushed
  });
  REQUIRE(WIFSIGNALED(status));
  REQUIRE(WTERMSIG(status) == SIGKILL);

  // The premise: the superblock still says "open for write", which a plain open refuses.
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t plain = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (plain >= 0) H5Fclose(plain);
  CHECK(plain < 0);
  H5Eclear2(H5E_DEFAULT);

  RecordingReader rd(path);
  const RecordingInfo& info = rd.info();
  CHECK_FALSE(info.complete);
  REQUIRE(info.num_samples >= flushed + 3);
  REQUIRE(info.num_samples <= (kRepeats + 1) * raw.total + 3);
  REQUIRE(info.gaps.size() == 1);
  const std::size_t gap_at = raw.counts[0] + raw.counts[1] + raw.counts[2];
  CHECK(info.gaps[0] == RecordingGap{gap_at, 3});
  // Every flushed sample as written; beyond the flush only what reached the disk, which the
  // SWMR ordering keeps consistent: the samples written or the zeros of unwritten chunks.
  const auto stored = stored_bytes(path);
  auto written = raw.concatenated(raw.blocks.size());
  written.insert(written.begin() + gap_at * kR * 2 * 2, 3 * kR * 2 * 2, 0);
  const auto once = raw.concatenated(raw.blocks.size());
  for (std::size_t rep = 0; rep < kRepeats; ++rep) written.insert(written.end(), once.begin(), once.end());
  const std::size_t flushed_bytes = (flushed + 3) * kR * 2 * 2;
  CHECK(std::equal(stored.begin(), stored.begin() + flushed_bytes, written.begin()));
  for (std::size_t i = flushed_bytes; i < stored.size(); ++i) REQUIRE((stored[i] == written[i] || stored[i] == 0));

  const std::string text = describe_file(path);
  CHECK_THAT(text, Contains("INCOMPLETE: the recording was interrupted"));
  CHECK_THAT(text, Contains(std::to_string(info.num_samples) + " samples up to the last flush"));
  CHECK_THAT(text, Contains("1 (3 samples missing, stored as zeros)"));
  CHECK_THAT(text, Contains(fmt::format("samples {} .. {}", gap_at, gap_at + 2)));

  if (!have_h5py()) {
    WARN("skipped the h5py part: /usr/bin/python3 cannot import h5py (apt-get install python3-h5py)");
    return;
  }
  // What a lab script does with it: a SWMR read (docs/format.md); the check sums the flushed
  // counts, which must equal ours.
  long long sum = 0;
  for (std::size_t i = 0; i < flushed_bytes; i += 2) {
    std::int16_t c = 0;
    std::memcpy(&c, written.data() + i, 2);
    sum += c;
  }
  const std::string script = tmp.file("read.py");
  std::ofstream(script) << R"PY(
import sys, h5py, numpy as np
path, flushed, expected = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
with h5py.File(path, 'r', swmr=True) as f:
    assert f.attrs['recording_complete'] == 0
    assert f['iq'].shape[0] >= flushed, f['iq'].shape
    assert int(f['iq'][:flushed].astype(np.int64).sum()) == expected
    assert f['gaps'].shape == (1, 2)
)PY";
  CHECK(std::system(fmt::format("/usr/bin/python3 {} {} {} {}", script, path, flushed + 3, sum).c_str()) == 0);
}

TEST_CASE("LiveRecording: a writer killed before its first flush leaves an empty, readable recording") {
  test::TempDir tmp("radar-test-live");
  const std::string path = tmp.file("early.h5");
  const RawBlocks raw(SampleType::Float32, 1, 17);
  const int status = run_child([&] {
    LiveRecordingWriter w(path, test::make_info(SampleType::Float32, 500), Provenance::current("radar test"));
    w.append_raw(raw.blocks[0].data(), raw.counts[0]);
    ::kill(::getpid(), SIGKILL);
  });
  REQUIRE(WIFSIGNALED(status));
  RecordingReader rd(path);  // starting SWMR writing flushed the layout
  CHECK_FALSE(rd.info().complete);
  CHECK(rd.info().num_samples <= raw.counts[0]);
  CHECK(rd.info().gaps.empty());
}

TEST_CASE("LiveRecording: a reader sees the flushed samples while the writer is still writing") {
  test::TempDir tmp("radar-test-live");
  const std::string path = tmp.file("growing.h5");
  const RawBlocks raw(SampleType::Float32, 4, 13);
  // The writer runs in another process (HDF5 would share one open file within a process):
  // it flushes, tells us over `ready`, waits on `go`, and so on.
  int ready[2], go[2];
  REQUIRE(::pipe(ready) == 0);
  REQUIRE(::pipe(go) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::close(ready[0]), ::close(go[1]);
    try {
      LiveRecordingWriter w(path, test::make_info(SampleType::Float32, 500), Provenance::current("radar test"));
      char c = 0;
      for (std::size_t b = 0; b < raw.blocks.size(); ++b) {
        w.append_raw(raw.blocks[b].data(), raw.counts[b]);
        if (b % 2 == 0) continue;  // flushed after blocks 1 and 3
        w.flush();
        if (::write(ready[1], "f", 1) != 1 || ::read(go[0], &c, 1) != 1) ::_exit(2);
      }
      w.finish();
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  ::close(ready[1]), ::close(go[0]);
  char c = 0;
  for (const std::size_t blocks : {2, 4}) {
    REQUIRE(::read(ready[0], &c, 1) == 1);  // 0: the writer died
    {
      RecordingReader rd(path);
      CHECK_FALSE(rd.info().complete);
      REQUIRE(rd.info().num_samples == raw.counts[0] + raw.counts[1] + (blocks == 4 ? raw.counts[2] + raw.counts[3] : 0));
      CHECK(stored_bytes(path) == raw.concatenated(blocks));
    }
    REQUIRE(::write(go[1], "g", 1) == 1);
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  ::close(ready[0]), ::close(go[1]);
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);
  RecordingReader rd(path);
  CHECK(rd.info().complete);
  CHECK(stored_bytes(path) == raw.concatenated(4));
}

TEST_CASE("LiveRecording: refuses an existing file unless told to overwrite, and misuse") {
  test::TempDir tmp("radar-test-live");
  const std::string path = tmp.file("exists.h5");
  std::ofstream(path) << "precious";
  const RecordingInfo info = test::make_info(SampleType::Int16);
  const std::string msg = test::thrown_message<DataError>([&] { LiveRecordingWriter w(path, info, Provenance{}); });
  CHECK_THAT(msg, Contains(path));
  CHECK_THAT(msg, Contains("exists (use --force to overwrite)"));
  CHECK(std::filesystem::file_size(path) == 8);  // untouched

  LiveRecordingWriter w(path, info, Provenance{}, true);
  CHECK_THROWS_AS(w.add_gap(0, 0), std::invalid_argument);  // a gap of nothing
  w.add_gap(10, 5);
  CHECK_THROWS_AS(w.add_gap(12, 1), std::invalid_argument);  // overlaps the previous one
  w.append_zeros(15);
  w.finish();
  w.finish();  // a second time: nothing to do
  std::int16_t sample[kR * 2] = {};
  CHECK_THROWS_AS(w.append_raw(sample, 1), std::logic_error);
  RecordingReader rd(path);
  CHECK(rd.info().num_samples == 15);
  CHECK(rd.info().stream_first_index == 0);
  CHECK(rd.info().gaps == std::vector<RecordingGap>{{10, 5}});

  RecordingInfo bad = info;
  bad.sample_rate_hz = -1;
  CHECK_THAT(test::thrown_message<ConfigError>([&] { LiveRecordingWriter w2(tmp.file("bad.h5"), bad, Provenance{}); }),
             Contains("sample_rate_hz"));
  CHECK_FALSE(std::filesystem::exists(tmp.file("bad.h5")));
}

TEST_CASE("LiveRecording: an interrupted recording is processed like a finished one, with a warning") {
  test::TempDir tmp("radar-test-live");
  const std::string sample = std::string(RADAR_SOURCE_DIR) + "/data-samples/drop_h20cm.h5";
  const std::string path = tmp.file("interrupted.h5");
  {
    RecordingReader rd(sample);
    LiveRecordingWriter w(path, rd.info(), Provenance::current("radar test"));
    std::vector<double> volts(4096 * kR * 2);
    for (std::size_t first = 0; first < rd.info().num_samples; first += 4096) {
      const std::size_t n = std::min<std::size_t>(4096, rd.info().num_samples - first);
      rd.read(first, n, volts.data());
      w.append_volts(volts.data(), n);  // float32 to float32 through double: unchanged
    }
    w.flush();
  }  // destroyed without finish(): recording_complete stays 0
  REQUIRE_FALSE(RecordingReader(path).info().complete);
  const ProcessResult a = process_recording(sample, ProcessOptions{}), b = process_recording(path, ProcessOptions{});
  CHECK(b.impact.speed_mps == a.impact.speed_mps);  // the same samples: the same result to the bit
  REQUIRE(b.diagnostics.size() == a.diagnostics.size() + 1);
  CHECK_THAT(b.diagnostics[0], Contains("the recording is incomplete") && Contains("80000 samples"));
}
