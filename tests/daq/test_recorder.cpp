#include <catch2/catch.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <thread>

#include "daq/recorder.h"
#include "daq/sources.h"
#include "libradar/process/pipeline.h"
#include "tests/daq/daq_support.h"
#include "tests/daq/frame_proxy.h"

using namespace radar;
using namespace radar::daq;

namespace {

SimSourceOptions unpaced(double drop_period_s = 0) {
  SimSourceOptions o;
  o.paced = false;
  o.drop_period_s = drop_period_s;
  o.first_drop_s = 0.5;
  return o;
}

RecorderOptions record_to(const std::string& path, unsigned short port, double seconds) {
  RecorderOptions o;
  o.port = port;
  o.output = path;
  o.seconds = seconds;
  o.reconnect_s = 5;
  o.command_line = "test";
  return o;
}

// The first `samples` of the file equal what an identical source produces, in chunks.
void check_equals_source(const std::string& path, const SimOptions& scene, const SimSourceOptions& so,
                         std::uint64_t first_index = 0) {
  RecordingReader file(path);
  SimSource src(scene, so, "again");
  const std::size_t R = file.info().num_receivers(), N = file.info().num_samples;
  std::vector<double> from_file, from_source;
  Block b;
  std::uint64_t done = 0;
  while (done < N && src.next(b)) {
    const std::uint64_t end = b.first_index + b.num_samples;
    if (end <= first_index) continue;
    from_source.resize(b.num_samples * R * 2);
    to_volts(src.info(), b, from_source.data());
    const std::uint64_t skip = first_index > b.first_index ? first_index - b.first_index : 0;
    const std::size_t n = std::min<std::uint64_t>(b.num_samples - skip, N - done);
    from_file.resize(n * R * 2);
    file.read(done, n, from_file.data());
    REQUIRE(std::equal(from_file.begin(), from_file.end(), from_source.begin() + skip * R * 2));
    done += n;
  }
  CHECK(done == N);
}

}  // namespace

TEST_CASE("Recorder: 30 s streamed at once to a recorder and a slow client, the recording is complete") {
  test::TempDir tmp;
  const SimOptions scene = test::sample_scene(0.1, 11);
  const SimSourceOptions so = unpaced();  // at rest throughout: a drop's reset would end the recording
  ServerOptions sopt;
  sopt.wait_for_clients = 2;
  // The recorder's slack: 0.4 s at the source's pace (4 s of samples). The slow client, a third
  // of that pace, overflows it in 0.6 s and drains it in 1.2 s, within the server's 2 s of grace.
  sopt.client_queue_blocks = 400;
  const std::uint64_t blocks = 3000;  // 30 s of 10 ms blocks in 3 s: 10x real time
  test::RunningServer srv(std::make_unique<test::PacedSource>(std::make_unique<SimSource>(scene, so, "sim"), blocks,
                                                              std::chrono::microseconds(1000)),
                          sopt);
  Recorder rec(record_to(tmp.file("run.h5"), srv.port(), 30));
  RecorderSummary sum;
  std::thread recording([&] { sum = rec.run([](const std::string&) {}); });
  StreamClient slow("127.0.0.1", srv.port(), 5.0, Reading::Lossy);  // a viewer: may drop, never holds the source
  const test::Received r = test::receive_all(slow, 0.003);  // 3 ms a block
  recording.join();
  CHECK(r.dropped_reported > 0);
  CHECK(sum.gaps == 0);
  CHECK(sum.files.size() == 1);
  CHECK(srv.server().status().overload_blocks == 0);
  RecordingReader file(tmp.file("run.h5"));
  CHECK(file.info().num_samples == 30 * 200000);
  CHECK(file.info().complete);
  CHECK(file.info().gaps.empty());
  check_equals_source(tmp.file("run.h5"), scene, so);  // bit for bit: raw samples stored as sent
}

TEST_CASE("Recorder: a corrupted frame is rejected, counted and written as a gap") {
  test::TempDir tmp;
  const SimOptions scene = test::sample_scene(0.1, 12);
  ServerOptions sopt;
  sopt.wait_for_clients = 1;
  test::RunningServer srv(std::make_unique<test::LimitedSource>(std::make_unique<SimSource>(scene, unpaced(), "sim"), 100), sopt);
  test::FaultyProxy proxy(srv.port(), 200000, 0);  // one bit flipped about 8 blocks in
  Recorder rec(record_to(tmp.file("run.h5"), proxy.port(), 0));
  const RecorderSummary sum = rec.run([](const std::string&) {});
  CHECK(sum.malformed_frames == 1);
  CHECK(sum.gaps == 1);
  CHECK(sum.missing_samples == 2000);
  RecordingReader file(tmp.file("run.h5"));
  REQUIRE(file.info().gaps.size() == 1);
  CHECK(file.info().gaps[0].missing == 2000);
  CHECK(file.info().num_samples == 100 * 2000);  // the gap keeps its place, as zeros
}

TEST_CASE("Recorder: a lost connection is reconnected and the samples missed are a gap in the file") {
  test::TempDir tmp;
  const SimOptions scene = test::sample_scene(0.1, 13);
  SimSourceOptions so;  // paced: the stream goes on while the recorder reconnects
  so.block_samples = 2000;
  ServerOptions sopt;
  sopt.wait_for_clients = 1;
  test::RunningServer srv(std::make_unique<test::LimitedSource>(std::make_unique<SimSource>(scene, so, "sim"), 150), sopt);
  test::FaultyProxy proxy(srv.port(), 0, 1'000'000);  // the link dies after ~40 blocks
  Recorder rec(record_to(tmp.file("run.h5"), proxy.port(), 0));
  std::vector<std::string> lines;
  const RecorderSummary sum = rec.run([&](const std::string& l) { lines.push_back(l); });
  CHECK(proxy.connections() == 2);
  CHECK(sum.reconnections == 1);
  CHECK(sum.gaps == 1);
  CHECK(sum.missing_samples > 0);
  RecordingReader file(tmp.file("run.h5"));
  CHECK(file.info().gaps.size() == 1);
  CHECK(file.info().num_samples + file.info().stream_first_index == 150 * 2000);
}

TEST_CASE("Recorder: with the trigger, one file per drop, each holding its drop") {
  test::TempDir tmp;
  const SimOptions scene = test::sample_scene(0.1, 14);
  const SimSourceOptions so = unpaced(2.0);  // drops at 0.5, 2.5, 4.5 s
  ServerOptions sopt;
  sopt.wait_for_clients = 1;
  test::RunningServer srv(std::make_unique<test::LimitedSource>(std::make_unique<SimSource>(scene, so, "sim"), 520), sopt);
  RecorderOptions ro = record_to(tmp.file("drop.h5"), srv.port(), 0);
  ro.trigger = true;
  Recorder rec(ro);
  const RecorderSummary sum = rec.run([](const std::string&) {});
  REQUIRE(sum.files.size() == 3);
  const double fs = scene.sample_rate_hz;
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(sum.files[k] == numbered_output(tmp.file("drop.h5"), k + 1));
    RecordingReader f(sum.files[k]);
    const double start = f.info().stream_first_index / fs, end = start + f.info().duration_s();
    const double release = 0.5 + k * 2.0;
    // From pre_trigger (0.2 s) before the detected start (a few ms after the release) to
    // rest_s (0.2 s) after the last motion (the stop, 0.3 s after the release at this height).
    CHECK(start < release);
    CHECK(start > release - 0.25);
    CHECK(end > release + (MotionModel(scene).stop_time_s() - scene.release_time_s) + 0.15);
    CHECK(f.info().complete);
  }
}

TEST_CASE("Recorder: a replay as fast as it goes equals its file sample for sample, every time, beside a slow lossless reader") {
  test::TempDir tmp;
  SimOptions scene = test::sample_scene(0.1, 15);
  scene.duration_s = 2.0;  // 400000 samples: 200 blocks of 2000
  simulate_to_file(scene, tmp.file("source.h5"), Provenance::current("test"), true);
  RecordingReader source(tmp.file("source.h5"));
  const std::size_t N = source.info().num_samples, values = N * source.info().num_receivers() * 2;
  std::vector<double> expected(values), got(values);
  source.read(0, N, expected.data());
  // Several runs: a loss would come from a race between the replay and its readers, which
  // one run may happen to win (the issue saw 3-40 % lost, differently each time).
  for (int run = 0; run < 3; ++run) {
    ServerOptions sopt;
    sopt.wait_for_clients = 2;
    sopt.client_queue_blocks = 16;  // small: the replay is held back within 16 blocks of the slowest
    test::RunningServer srv(std::make_unique<ReplaySource>(tmp.file("source.h5"), 2000, false), sopt);
    const std::string out = tmp.file(fmt::format("replayed-{}.h5", run));
    Recorder rec(record_to(out, srv.port(), 0));
    RecorderSummary sum;
    std::thread recording([&] { sum = rec.run([](const std::string&) {}); });
    StreamClient slow("127.0.0.1", srv.port());  // lossless by default: no token
    const test::Received r = test::receive_all(slow, 0.002);  // 2 ms a block: the replay's pace
    recording.join();
    CHECK(r.gaps == 0);
    CHECK(r.dropped_reported == 0);
    CHECK(r.blocks == N / 2000);
    CHECK_FALSE(sum.lost_samples());
    RecordingReader file(out);
    REQUIRE(file.info().num_samples == N);
    CHECK(file.info().complete);
    CHECK(file.info().gaps.empty());
    file.read(0, N, got.data());
    // The first value that differs, not the two vectors: a failure's message stays short.
    const auto diff = std::mismatch(got.begin(), got.end(), expected.begin());
    CHECK(diff.first - got.begin() == std::ptrdiff_t(values));
  }
}

TEST_CASE("Recorder: with the trigger, a gap inside a drop is written into that drop's file") {
  test::TempDir tmp;
  const SimOptions scene = test::sample_scene(0.1, 16);
  const SimSourceOptions so = unpaced(2.0);  // one drop, released at 0.5 s (block 50), 0.3 s of motion
  ServerOptions sopt;
  sopt.wait_for_clients = 1;
  test::RunningServer srv(std::make_unique<test::LimitedSource>(std::make_unique<SimSource>(scene, so, "sim"), 150), sopt);
  // Block 60 (0.6 s, the sphere falling) vanishes on the way.
  test::FrameProxy proxy(srv.port(), [](protocol::Frame& f) { return !(f.type == protocol::FrameType::Data && f.sequence == 60); });
  RecorderOptions ro = record_to(tmp.file("drop.h5"), proxy.port(), 0);
  ro.trigger = true;
  const RecorderSummary sum = Recorder(ro).run([](const std::string&) {});
  CHECK(sum.gaps == 1);
  CHECK(sum.lost_samples());
  REQUIRE(sum.files.size() == 1);  // one drop, one file: the gap did not cut it in two
  RecordingReader f(sum.files[0]);
  REQUIRE(f.info().gaps.size() == 1);
  CHECK(f.info().stream_first_index + f.info().gaps[0].file_index == 60 * 2000);
  CHECK(f.info().gaps[0].missing == 2000);
  // The whole drop: from before the release to after the stop (as the trigger test's bounds).
  const double fs = scene.sample_rate_hz, start = f.info().stream_first_index / fs;
  CHECK(start < 0.5);
  CHECK(start + f.info().duration_s() > 0.5 + (MotionModel(scene).stop_time_s() - scene.release_time_s) + 0.15);
  CHECK(f.info().complete);
}

TEST_CASE("Recorder: with the trigger, the output names are checked before anything is received") {
  test::TempDir tmp;
  RecorderOptions ro = record_to(tmp.file("drop.h5"), 1, 0);  // port 1: nothing listens there
  ro.trigger = true;
  { std::ofstream(numbered_output(tmp.file("drop.h5"), 2)) << "an earlier run's second drop"; }
  // Refused at once, naming the file, where it used to be found only when drop 2 came.
  CHECK_THROWS_WITH(Recorder(ro).run([](const std::string&) {}), Catch::Contains("drop-002.h5") && Catch::Contains("exists"));
  ro.force = true;  // then it goes on to connect, and finds nobody
  CHECK_THROWS_WITH(Recorder(ro).run([](const std::string&) {}), Catch::Contains("127.0.0.1:1"));
}

TEST_CASE("Recorder: a plain recording of the simulator as a device processes as any recording") {
  test::TempDir tmp;
  const SimOptions scene = test::bundled_sim();  // what `radar serve --simulate` streams
  SimSourceOptions so;  // its timer: a drop 1 s in, every 5 s
  so.paced = false;
  so.drop_period_s = 5;
  so.first_drop_s = 1;
  ServerOptions sopt;
  sopt.wait_for_clients = 1;
  test::RunningServer srv(std::make_unique<test::LimitedSource>(std::make_unique<SimSource>(scene, so, "sim"), 1000), sopt);
  const RecorderSummary sum = Recorder(record_to(tmp.file("run.h5"), srv.port(), 5)).run([](const std::string&) {});
  CHECK_FALSE(sum.lost_samples());
  // The sphere is put back 1 s after the drop: the recording ends before that step (it used to
  // record the step, and processed to a reduced chi-square of 5e5, solved in 3-D).
  CHECK(sum.end_reason.find("put its scene back") != std::string::npos);
  const ProcessResult r = process_recording(tmp.file("run.h5"), ProcessOptions{});
  // The scale: the same drop simulated into a file by `radar sim` (1.52 here; the recording
  // 1.32). Another noise draw and a longer rest move it by tens of percent, not by the five
  // orders of magnitude of a step: within 1.5x of the reference, and the same model chosen.
  simulate_to_file(scene, tmp.file("sim.h5"), Provenance::current("test"), true);
  const ProcessResult ref = process_recording(tmp.file("sim.h5"), ProcessOptions{});
  REQUIRE(ref.motion_model == "vertical");
  CHECK(r.motion_model == "vertical");
  CHECK(r.vertical_reduced_chi2 > 0);
  CHECK(r.vertical_reduced_chi2 < 1.5 * ref.vertical_reduced_chi2);
}
