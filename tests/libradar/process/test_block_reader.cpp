// BlockReader: the blocks a recording is read in, with and without the read-ahead thread.
#include <catch2/catch.hpp>

#include "libradar/process/block_reader.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {
std::string short_recording(test::TempDir& tmp) {
  SimOptions o = test::sample_scene(0.05, 3);
  o.duration_s = 0.05;  // 10^4 samples: several blocks of every size tried below
  const std::string path = tmp.file("rec.h5");
  simulate_to_file(o, path, Provenance::current("test"), false);
  return path;
}
}  // namespace

TEST_CASE("BlockReader: the blocks are the file's samples in order, with or without reading ahead") {
  test::TempDir tmp("radar-test-block-reader");
  RecordingReader rd(short_recording(tmp));
  const std::size_t N = rd.info().num_samples, V = rd.info().num_receivers() * 2;
  std::vector<double> all(N * V);
  rd.read(0, N, all.data());
  for (bool ahead : {false, true})
    for (std::size_t block : {1000ul, 777ul, N, 2 * N}) {
      BlockReader br(rd, 0, N, block, ahead);
      std::size_t next = 0, mismatched = 0;
      for (BlockReader::Block b; (b = br.next()).count;) {
        REQUIRE(b.first == next);
        REQUIRE(b.count == std::min(block, N - next));
        for (std::size_t i = 0; i < b.count * V; ++i) mismatched += b.data[i] != all[next * V + i];
        next += b.count;
      }
      INFO("ahead " << ahead << " block " << block);
      CHECK(next == N);
      CHECK(mismatched == 0);
      CHECK(br.next().count == 0);  // and stays finished
    }
}

TEST_CASE("BlockReader: a range inside the recording") {
  test::TempDir tmp("radar-test-block-reader");
  RecordingReader rd(short_recording(tmp));
  const std::size_t V = rd.info().num_receivers() * 2, first = 1234, count = 5000;
  std::vector<double> want(count * V);
  rd.read(first, count, want.data());
  BlockReader br(rd, first, count, 999, true);
  std::size_t seen = 0, mismatched = 0;
  for (BlockReader::Block b; (b = br.next()).count; seen += b.count) {
    REQUIRE(b.first == first + seen);
    for (std::size_t i = 0; i < b.count * V; ++i) mismatched += b.data[i] != want[seen * V + i];
  }
  CHECK(seen == count);
  CHECK(mismatched == 0);
}

TEST_CASE("BlockReader: stopping before the end leaves no thread behind") {
  test::TempDir tmp("radar-test-block-reader");
  RecordingReader rd(short_recording(tmp));
  {
    BlockReader br(rd, 0, rd.info().num_samples, 500, true);
    CHECK(br.next().count == 500);
  }  // the destructor stops the thread, which may be waiting for a free slot
  std::vector<double> one(rd.info().num_receivers() * 2);
  rd.read(0, 1, one.data());  // the reader is free again
  CHECK(std::isfinite(one[0]));
}
