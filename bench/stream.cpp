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
// increasing indices: the bench measures the server and the recorder, not the synthesis.
class MemorySource : public Source {
 public:
  MemorySource(const SimOptions& scene, std::uint64_t total_blocks) : left_(total_blocks) {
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
    --left_;
    const Block& src = blocks_[sequence_ % blocks_.size()];
    out.sequence = sequence_++;
    out.first_index = index_;
    out.timestamp_ns = src.timestamp_ns;
    out.num_samples = src.num_samples;
    out.samples = src.samples;
    index_ += src.num_samples;
    return true;
  }
  void stop() override { stopped_ = true; }

 private:
  StreamInfo info_;
  std::vector<Block> blocks_;
  std::uint64_t left_, sequence_ = 0, index_ = 0;
  std::atomic<bool> stopped_{false};
};

struct Run {
  double realtime = 0;
  RecorderSummary recorder;
  std::uint64_t slow_dropped = 0;
};

Run run(const SimOptions& scene, double seconds, const std::string& file, bool with_slow_client) {
  const std::uint64_t blocks = std::uint64_t(seconds * scene.sample_rate_hz / 2000);
  ServerOptions so;
  so.wait_for_clients = with_slow_client ? 2 : 1;
  Server server(std::make_unique<MemorySource>(scene, blocks), so);
  std::thread serving([&] { server.run(); });
  RecorderOptions ro;
  ro.port = server.port();
  ro.output = file;
  ro.force = true;
  ro.command_line = "radar bench";
  Recorder recorder(ro);
  Run r;
  std::atomic<std::uint64_t> slow_dropped{0};
  const auto t0 = std::chrono::steady_clock::now();
  std::thread slow;
  if (with_slow_client)
    slow = std::thread([&] {
      StreamClient c("127.0.0.1", server.port());
      Block b;
      std::string text;
      for (auto ev = c.next(b, text, 10); ev == StreamClient::Event::Data || ev == StreamClient::Event::Notice;
           ev = c.next(b, text, 10)) {
        if (ev == StreamClient::Event::Notice) {
          const auto j = nlohmann::json::parse(text, nullptr, false);
          if (j.is_object() && j.value("event", "") == "dropped") slow_dropped += j.value("blocks", 0ull);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));  // 5 ms a block: ~2 x real time
      }
    });
  r.recorder = recorder.run([](const std::string&) {});
  r.realtime = seconds / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (slow.joinable()) {
    server.stop();
    slow.join();
  }
  serving.join();
  r.slow_dropped = slow_dropped;
  std::filesystem::remove(file);
  return r;
}

}  // namespace

std::string stream_bench_markdown(const std::string& scene_path, double seconds, const std::string& dir) {
  const SimOptions scene = load_sim_scene(scene_path);
  const std::string file = (std::filesystem::path(dir) / "stream-bench.h5").string();
  const Run alone = run(scene, seconds, file, false), crowded = run(scene, seconds, file, true);
  const double values_per_s = alone.realtime * scene.sample_rate_hz * scene.geometry.rx.size() * 2;
  return fmt::format(
      "Streaming on loopback: `radar serve` to `radar record` (SWMR file, flushed every {:g} s), {:g} s of "
      "{}-receiver {:g} kHz {} samples as fast as they go: **{:.0f} × real time** ({:.0f} million values/s), "
      "{} gaps. With a slow client beside it (5 ms per block): {:.0f} × real time, the recorder {} gaps, the slow "
      "client {} blocks dropped (reported to it).\n",
      RecorderOptions{}.flush_interval_s, seconds, scene.geometry.rx.size(), scene.sample_rate_hz / 1e3,
      scene.sample_type == SampleType::Int16 ? "int16" : "float32", alone.realtime, values_per_s / 1e6,
      alone.recorder.gaps, crowded.realtime, crowded.recorder.gaps, crowded.slow_dropped);
}

}  // namespace radar
