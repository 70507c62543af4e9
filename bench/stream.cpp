#include "bench/stream.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <thread>

#include "daq/client.h"
#include "daq/recorder.h"
#include "daq/server.h"
#include "daq/sources.h"

namespace radar {
using namespace daq;
namespace {

// Two seconds of the simulator's blocks (a drop and its rest), generated once and streamed round and round with
// increasing indices: the bench measures the server and the recorder, not the synthesis. As a device (a clock)
// it may be paced at `pace` x real time (0: as fast as it goes); without a clock it is a replay, which waits
// for its lossless reader.
class MemorySource : public Source {
 public:
  MemorySource(const SimOptions& scene, std::uint64_t total_blocks, bool clock, double pace)
      : left_(total_blocks), clock_(clock), pace_(pace) {
    SimSourceOptions o;
    o.paced = false;
    o.drop_period_s = 2;
    o.first_drop_s = 0.1;
    SimSource sim(scene, o, "bench");
    info_ = sim.info();
    info_.source = "memory";
    blocks_.resize(std::size_t(o.drop_period_s * scene.sample_rate_hz / o.block_samples));
    for (Block& b : blocks_) sim.next(b);
  }
  const StreamInfo& info() const override { return info_; }
  bool next(Block& out) override {
    if (left_ == 0 || stopped_) return false;
    if (sequence_ == 0) t0_ = std::chrono::steady_clock::now();
    if (pace_ > 0)  // a device sampling pace_ times faster than real time
      std::this_thread::sleep_until(t0_ + std::chrono::duration<double>(index_ / (pace_ * info_.recording.sample_rate_hz)));
    if (--left_ == 0) streamed_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    const Block& src = blocks_[sequence_ % blocks_.size()];
    out.sequence = sequence_++;
    out.first_index = index_;
    out.timestamp_ns = src.timestamp_ns;
    out.num_samples = src.num_samples;
    out.samples = src.samples;
    out.reset = false;  // the blocks go round: no scene is put back
    index_ += src.num_samples;
    return true;
  }
  void stop() override { stopped_ = true; }
  bool has_clock() const override { return clock_; }
  // x real time from its first block to its last, once it has ended: the pace the server and
  // its clients let it keep (0 before).
  double realtime() const {
    const double s = streamed_s_;
    return s > 0 ? index_ / info_.recording.sample_rate_hz / s : 0;
  }

 private:
  StreamInfo info_;
  std::vector<Block> blocks_;
  std::uint64_t left_, sequence_ = 0, index_ = 0;
  bool clock_;
  double pace_;
  std::chrono::steady_clock::time_point t0_;
  std::atomic<double> streamed_s_{0};
  std::atomic<bool> stopped_{false};
};

// Who is attached beside the recorder, and what the source is.
struct Setup {
  bool clock = true;       // a device (never waits) or a replay (waits for the recorder)
  double pace = 0;         // a device's pace, x real time; 0 = as fast as it goes
  double client_delay_s = 0;  // > 0: a slow client beside the recorder, this long a block
  bool viewer = false;     // a lossy viewer (as radar watch): every block read and turned into volts
};

struct Run {
  double realtime = 0, source_realtime = 0;  // end to end (connections included); the source's own pace
  RecorderSummary recorder;
  std::uint64_t client_blocks = 0, client_dropped = 0;
};

// A client beside the recorder until the stream ends: lossy, so that it never holds a replay back.
void attached_client(unsigned short port, const Setup& s, std::atomic<std::uint64_t>& blocks, std::atomic<std::uint64_t>& dropped) {
  StreamClient c("127.0.0.1", port, 5.0, Reading::Lossy);
  Block b;
  std::string text;
  std::vector<double> volts;
  for (auto ev = c.next(b, text, 10); ev == StreamClient::Event::Data || ev == StreamClient::Event::Notice ||
                                      ev == StreamClient::Event::Reply;
       ev = c.next(b, text, 10)) {
    if (ev == StreamClient::Event::Notice) {
      const auto j = nlohmann::json::parse(text, nullptr, false);
      if (j.is_object() && j.value("event", "") == "dropped") dropped += j.value("blocks", 0ull);
    }
    if (ev != StreamClient::Event::Data) continue;
    ++blocks;
    volts.resize(std::size_t(b.num_samples) * c.info().num_receivers() * 2);
    to_volts(c.info(), b, volts.data());
    if (s.client_delay_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(s.client_delay_s));
  }
}

Run run(const SimOptions& scene, double seconds, const std::string& file, const Setup& s) {
  const std::uint64_t blocks = std::uint64_t(seconds * scene.sample_rate_hz / 2000);
  const bool attached = s.viewer || s.client_delay_s > 0;
  ServerOptions so;
  so.wait_for_clients = attached ? 2 : 1;
  auto source = std::make_unique<MemorySource>(scene, blocks, s.clock, s.pace);
  const MemorySource& src = *source;  // owned by the server, which outlives its use here
  Server server(std::move(source), so);
  std::thread serving([&] { server.run(); });
  RecorderOptions ro;
  ro.port = server.port();
  ro.output = file;
  ro.force = true;
  ro.command_line = "radar bench";
  Recorder recorder(ro);
  Run r;
  std::atomic<std::uint64_t> client_blocks{0}, client_dropped{0};
  const auto t0 = std::chrono::steady_clock::now();
  std::thread client;
  if (attached) client = std::thread([&] { attached_client(server.port(), s, client_blocks, client_dropped); });
  r.recorder = recorder.run([](const std::string&) {});
  r.realtime = seconds / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (client.joinable()) {
    server.stop();
    client.join();
  }
  serving.join();
  r.source_realtime = src.realtime();
  r.client_blocks = client_blocks;
  r.client_dropped = client_dropped;
  std::filesystem::remove(file);
  return r;
}

}  // namespace

std::string stream_bench_markdown(const std::string& scene_path, double seconds, const std::string& dir) {
  const SimOptions scene = load_sim_scene(scene_path);
  const std::string file = (std::filesystem::path(dir) / "stream-bench.h5").string();
  const Run alone = run(scene, seconds, file, {}), crowded = run(scene, seconds, file, {true, 0, 0.005, false});
  // The requirement (docs/daq.md): a device at 20 x real time with a recorder and a viewer
  // attached loses nothing; and a replay, which waits for its recorder, as fast as it goes.
  constexpr double kRequired = 20;
  const Run device = run(scene, seconds, file, {true, kRequired, 0, true});
  const Run replay = run(scene, seconds, file, {false, 0, 0, true});
  const std::uint64_t lost = device.recorder.gaps + device.recorder.sequence_errors;
  // The replay's rate is end to end (connections, file creation and the end included): the
  // conservative figure. The device keeps its pace by construction; what it tests is the loss.
  const bool holds = lost == 0 && replay.recorder.gaps == 0 && replay.realtime >= kRequired;
  const double values_per_s = alone.realtime * scene.sample_rate_hz * scene.geometry.rx.size() * 2;
  return fmt::format(
      "Streaming on loopback: `radar serve` to `radar record` (SWMR file, flushed every {:g} s), {:g} s of "
      "{}-receiver {:g} kHz {} samples as fast as they go: **{:.0f} × real time** ({:.0f} million values/s), "
      "{} gaps. With a slow client beside it (5 ms per block): {:.0f} × real time, the recorder {} gaps, the slow "
      "client {} blocks dropped (reported to it); both as a device as fast as it goes, which waits for no one.\n\n"
      "Nothing lost, with a recorder and a viewer (lossy, every block turned into volts) attached: a device paced "
      "at {:g} × real time streamed at {:.2f} ×, the recorder {} gaps, the viewer {} blocks ({} dropped); a replay "
      "as fast as it goes (it waits for the recorder) {:.0f} × real time, the recorder {} gaps, the viewer {} "
      "blocks ({} dropped). **{}**\n",
      RecorderOptions{}.flush_interval_s, seconds, scene.geometry.rx.size(), scene.sample_rate_hz / 1e3,
      scene.sample_type == SampleType::Int16 ? "int16" : "float32", alone.realtime, values_per_s / 1e6,
      alone.recorder.gaps, crowded.realtime, crowded.recorder.gaps, crowded.client_dropped, kRequired, device.source_realtime,
      lost, device.client_blocks, device.client_dropped, replay.realtime, replay.recorder.gaps, replay.client_blocks,
      replay.client_dropped,
      holds ? fmt::format("Holds: at least {:g} × real time with zero gaps.", kRequired)
            : fmt::format("FAILS: {:g} × real time with zero gaps not held.", kRequired));
}

}  // namespace radar
