#include "daq/watch.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>

#include "daq/client.h"
#include "daq/protocol.h"
#include "libradar/base/errors.h"
#include "libradar/process/online_recording.h"

namespace radar::daq {

void WatchOptions::validate() const {
  require(port >= 1, "port", port, "in [1, 65535]");
  require(seconds >= 0 && seconds <= 1e6, "seconds", seconds, "in [0, 1e6] s");
  require(refresh_s >= 0.01 && refresh_s <= 10, "refresh_s", refresh_s, "in [0.01, 10] s");
  require(connect_timeout_s > 0 && connect_timeout_s <= 600, "connect_timeout_s", connect_timeout_s, "in (0, 600] s");
  tracker.validate();
}

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// What one draw shows: the stream, the tracker's latest output, the counters.
struct View {
  const StreamInfo& info;
  std::string peer;
  const OnlineOutput& out;
  const WatchSummary& sum;
  double elapsed_s = 0;
  double latency_ms = NAN;  // NAN before the first block
  std::string last_drop;
};

double level_db(const StreamInfo& info, double v) {
  const double full = info.recording.sample_type == SampleType::Int16 ? 32768 * info.recording.scale : 1.0;
  return v > 0 ? 20 * std::log10(v / full) : -INFINITY;
}

std::string plain_line(const View& v) {
  const OnlineOutput& o = v.out;
  std::string s = fmt::format("watch t={:.2f}s state={} drops={} tracked={}", v.elapsed_s,
                              to_string(o.state), o.drops, v.sum.tracked);
  if (o.have_position)
    s += fmt::format(" x_mm={:.3f} y_mm={:.3f} z_mm={:.3f} speed_mps={:.3f}", 1e3 * o.position_m.x(),
                     1e3 * o.position_m.y(), 1e3 * o.position_m.z(), o.speed_mps);
  s += std::isnan(v.latency_ms) ? std::string(" latency_ms=-") : fmt::format(" latency_ms={:.1f}", v.latency_ms);
  return s + fmt::format(" blocks={} gaps={} server_dropped={} | {}", v.sum.blocks, v.sum.gaps, v.sum.server_dropped,
                         o.message);
}

// The in-place view: every line clears its rest (ESC [K), the screen below the last is cleared.
std::string screen(const View& v) {
  const OnlineOutput& o = v.out;
  const RecordingInfo& r = v.info.recording;
  const bool int16 = r.sample_type == SampleType::Int16;
  std::string s = "\x1b[H";
  auto line = [&](const std::string& l) { s += l + "\x1b[K\n"; };
  line(fmt::format("\x1b[1mradar watch\x1b[0m  {}  {}", v.peer, v.info.source));
  line(fmt::format("{:g} Hz, {} receivers, {}   blocks {}   server drops {}   gaps {}   {:.1f} s", r.sample_rate_hz,
                   v.info.num_receivers(), int16 ? "int16" : "float32", v.sum.blocks, v.sum.server_dropped, v.sum.gaps,
                   v.elapsed_s));
  line("");
  line(fmt::format("{:>4} {:>9} {:>7} {:>10} {:>12} {:>7} {:>7} {:>12}", "rx", "level V", int16 ? "dBFS" : "dBV",
                   "amplitude", "circle res.", "turns", "SNR dB", "path mm"));
  for (std::size_t k = 0; k < o.receivers.size(); ++k) {
    const OnlineReceiver& x = o.receivers[k];
    const std::string fit = x.fitted ? fmt::format("{:>11.2f}% {:>7.2f} {:>7.1f}", 100 * x.fit_residual, x.arc_turns, x.snr_db)
                                     : fmt::format("{:>12} {:>7} {:>7}", "-", "-", "-");
    const std::string amplitude = x.amplitude_v > 0 ? fmt::format("{:>10.4f}", x.amplitude_v) : fmt::format("{:>10}", "-");
    line(fmt::format("{:>4} {:>9.4f} {:>7.1f} {} {} {:>12.3f}", k, x.level_v, level_db(v.info, x.level_v), amplitude, fit,
                     1e3 * x.path_change_m));
  }
  line("");
  line(o.have_position ? fmt::format("position  x {:9.3f}  y {:9.3f}  z {:9.3f} mm   speed {:7.3f} m/s",
                                     1e3 * o.position_m.x(), 1e3 * o.position_m.y(), 1e3 * o.position_m.z(), o.speed_mps)
                       : std::string("position  -"));
  line(fmt::format("state     {}   drops {} ({} tracked)", to_string(o.state), o.drops, v.sum.tracked));
  line("last drop " + (v.last_drop.empty() ? std::string("-") : v.last_drop));
  line(std::isnan(v.latency_ms) ? std::string("latency   -")
                                : fmt::format("latency   {:.1f} ms sample to screen; positions {:.1f} ms behind the "
                                              "newest sample (tracking)", v.latency_ms,
                                              1e3 * double(o.max_tracking_delay_samples) / r.sample_rate_hz));
  line(o.message);
  return s + "\x1b[J";
}

}  // namespace

WatchSummary watch(const WatchOptions& opt, std::ostream& os, const std::atomic<bool>& stop) {
  opt.validate();
  // A viewer may drop blocks: it must never hold a replay back.
  StreamClient client(opt.host, opt.port, opt.connect_timeout_s, Reading::Lossy, opt.token);
  const StreamInfo& info = client.info();
  const double fs = info.recording.sample_rate_hz;
  OnlineTracker tracker(opt.tracker, info.recording);
  OnlineOutput out;
  WatchSummary sum;
  std::vector<double> volts;
  Block block;
  std::string text, last_drop;
  bool have_block = false;
  std::uint64_t prev_sequence = 0, next_first = 0;
  std::int64_t newest_end_ns = 0;  // when the newest sample given to the tracker was taken (its end)
  const auto t0 = Clock::now();
  const auto deadline = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.seconds));
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.refresh_s));
  auto next_draw = t0;
  if (!opt.plain) os << "\x1b[?25l\x1b[2J";  // hide the cursor, clear the screen
  auto draw = [&] {
    View v{info, client.peer(), out, sum, std::chrono::duration<double>(Clock::now() - t0).count(), NAN, last_drop};
    if (have_block) {
      v.latency_ms = 1e-6 * double(unix_now_ns() - newest_end_ns);
      sum.max_latency_ms = std::max(sum.max_latency_ms, v.latency_ms);
    }
    os << (opt.plain ? plain_line(v) + "\n" : screen(v)) << std::flush;
  };
  for (;;) {
    const auto now = Clock::now();
    if (stop) {
      sum.end = "stopped";
      break;
    }
    if (opt.seconds > 0 && now >= deadline) {
      sum.end = "seconds";
      break;
    }
    if (now >= next_draw) {
      draw();
      next_draw = std::max(next_draw + period, now);
    }
    auto until = next_draw;
    if (opt.seconds > 0) until = std::min(until, deadline);
    const double timeout_s = std::max(1e-3, std::chrono::duration<double>(until - now).count());
    const auto ev = client.next(block, text, timeout_s);
    if (ev == StreamClient::Event::Data) {
      if (!have_block || block.sequence != prev_sequence + 1 || block.first_index != next_first) {
        if (have_block) ++sum.gaps;  // unwrapping cannot cross lost samples: the tracker starts again
        tracker.reset(block.first_index);
      }
      have_block = true;
      prev_sequence = block.sequence, next_first = block.first_index + block.num_samples;
      volts.resize(std::size_t(block.num_samples) * info.num_receivers() * 2);
      to_volts(info, block, volts.data());
      tracker.process(volts.data(), block.num_samples, out);
      newest_end_ns = block.timestamp_ns + std::llround(1e9 * block.num_samples / fs);
      ++sum.blocks, sum.samples += block.num_samples;
      for (const OnlineDrop& d : out.finished) {
        sum.tracked += d.tracked;
        last_drop = describe(d, fs);
        if (opt.plain) os << last_drop << "\n";
      }
      sum.drops = out.drops;
      sum.max_tracking_delay_ms = 1e3 * double(out.max_tracking_delay_samples) / fs;
    } else if (ev == StreamClient::Event::Notice) {
      // Checked types: value() throws on a mismatch, and a notice is never worth stopping for.
      const auto j = protocol::parse_json(text);
      if (j.is_object() && j.contains("event") && j["event"] == "dropped" && j.contains("blocks") && j["blocks"].is_number_unsigned())
        sum.server_dropped += j["blocks"].get<std::uint64_t>();
    } else if (ev == StreamClient::Event::End) {
      const auto j = protocol::parse_json(text);
      sum.end = "end: " + (j.is_object() && j.contains("reason") && j["reason"].is_string() ? j["reason"].get<std::string>() : text);
      break;
    } else if (ev == StreamClient::Event::Closed) {
      sum.end = "connection lost";
      break;
    }
  }
  tracker.finish(out);
  for (const OnlineDrop& d : out.finished) {
    sum.tracked += d.tracked;
    last_drop = describe(d, fs);
    if (opt.plain) os << last_drop << "\n";
  }
  draw();
  if (!opt.plain) os << "\x1b[?25h";  // the cursor back
  return sum;
}

}  // namespace radar::daq
