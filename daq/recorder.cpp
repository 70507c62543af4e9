#include "daq/recorder.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <deque>
#include <filesystem>
#include <memory>
#include <thread>

#include "daq/client.h"
#include "daq/protocol.h"
#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/recording/recording_live.h"

namespace radar::daq {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPoll_s = 0.1;       // how often the loop looks at stop() and the flush timer
constexpr double kStalled_s = 3.0;    // no frame for this long: the connection is treated as lost
constexpr double kMaxSlow_s = 60.0;   // see max_gap

std::string iso8601(std::int64_t unix_ns) {
  const std::time_t t = static_cast<std::time_t>(unix_ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:06d}Z", buf, (unix_ns / 1000) % 1'000'000);
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The file being written: stream indices [first, next).
struct Output {
  std::unique_ptr<LiveRecordingWriter> writer;
  std::string path;
  std::uint64_t first = 0, next = 0, gaps = 0, flushed = 0;  // flushed: samples safe from a crash
  Clock::time_point last_flush;
};

// What a failed write looks like to the user: errno holds the system's reason, set by the
// writer's own reservation of space (posix_fallocate) or left by HDF5's failed write().
std::string write_failure(int err) {
  if (err == ENOSPC || err == EDQUOT) return "the disk is full";
  if (err == EFBIG) return "the file size limit is reached (ulimit -f)";
  return err ? std::strerror(err) : "an I/O error";
}

}  // namespace

void RecorderOptions::validate() const {
  require(port >= 1, "record.port", port, "in [1, 65535]");
  if (output.empty()) throw ConfigError("record.output: a file name is required (-o FILE.h5)");
  require(seconds >= 0 && seconds <= 1e6, "record.seconds", seconds, "in [0, 1e6] s");
  require(flush_interval_s > 0 && flush_interval_s <= 0.5, "record.flush_interval_s", flush_interval_s, "in (0, 0.5] s");
  require(reconnect_s >= 0 && reconnect_s <= 3600, "record.reconnect_s", reconnect_s, "in [0, 3600] s");
  require(pre_trigger_s >= 0 && pre_trigger_s <= 10, "record.pre_trigger_s", pre_trigger_s, "in [0, 10] s");
  motion.validate();
}

std::string numbered_output(const std::string& output, std::size_t n) {
  const std::filesystem::path p(output);
  return (p.parent_path() / fmt::format("{}-{:03d}{}", p.stem().string(), n, p.extension().string())).string();
}

Recorder::Recorder(const RecorderOptions& opt) : opt_(opt) { opt_.validate(); }

RecorderSummary Recorder::run(const std::function<void(const std::string&)>& log) {
  RecorderSummary sum;
  auto client = std::make_unique<StreamClient>(opt_.host, opt_.port);
  const StreamInfo info = client->info();
  const double fs = info.recording.sample_rate_hz;
  const std::size_t bps = info.bytes_per_sample(), R = info.num_receivers();
  if (!opt_.trigger) check_output_path(opt_.output, opt_.force);
  const std::string options_json = nlohmann::json{{"host", opt_.host}, {"port", opt_.port}, {"seconds", opt_.seconds},
                                                  {"trigger", opt_.trigger}, {"pre_trigger_s", opt_.pre_trigger_s},
                                                  {"flush_interval_s", opt_.flush_interval_s}}.dump();
  const std::uint64_t target = static_cast<std::uint64_t>(std::llround(opt_.seconds * fs));
  const std::uint64_t pre = static_cast<std::uint64_t>(std::llround(opt_.pre_trigger_s * fs));
  const std::uint64_t ring_samples = pre + static_cast<std::uint64_t>((opt_.motion.min_motion_s + 2 * opt_.motion.window_s) * fs);
  // The largest gap believed: a reconnection's, plus a minute of a recorder too slow to read.
  const auto max_gap = static_cast<std::uint64_t>((opt_.reconnect_s + kMaxSlow_s) * fs);
  const Clock::time_point started = Clock::now();
  auto trig = std::make_unique<MotionTrigger>(opt_.motion, R, fs);
  std::uint64_t trig_origin = 0;  // stream index of the trigger's first sample
  bool trig_started = false;
  std::deque<Block> ring;  // trigger: the blocks before the event (pre-trigger)
  std::uint64_t ring_total = 0;
  std::vector<double> volts;
  std::vector<TriggerEvent> events;
  Output out;
  bool have_expected = false, done = false;
  std::uint64_t expected_index = 0, expected_seq = 0;

  auto open = [&](const std::string& path, std::uint64_t first, std::int64_t timestamp_ns) {
    RecordingInfo ri = info.recording;
    ri.num_samples = 0;
    ri.stream_first_index = first;
    ri.start_time = iso8601(timestamp_ns);
    ri.has_truth = false;
    out.writer = std::make_unique<LiveRecordingWriter>(path, ri, Provenance::current(opt_.command_line, options_json), opt_.force);
    out.path = path;
    out.first = out.next = first;
    out.gaps = out.flushed = 0;
    out.last_flush = Clock::now();
  };
  // Every call that writes the file: a failure ends the recording with RecordingWriteError,
  // and the file keeps what its last flush made safe.
  auto guarded = [&](const auto& fn) {
    errno = 0;
    try {
      fn();
    } catch (const DataError& e) {
      const int err = errno;
      std::string cause = e.what();  // HDF5's: long, and with a newline from ctime()
      std::replace(cause.begin(), cause.end(), '\n', ' ');
      const bool known = err == ENOSPC || err == EDQUOT || err == EFBIG;
      throw RecordingWriteError(fmt::format("{}: cannot write: {}; the file keeps at least the {} samples ({:.2f} s) flushed before, "
                                            "recording_complete = 0{}",
                                            out.path, write_failure(err), out.flushed, out.flushed / fs,
                                            known ? "" : " (" + cause + ")"));
    }
  };
  auto flush = [&] {
    guarded([&] { out.writer->flush(); });
    out.flushed = out.next - out.first;
    out.last_flush = Clock::now();
  };
  auto write = [&](const Block& b, std::uint64_t from, std::uint64_t to) {  // stream indices within b
    if (to <= from) return;
    guarded([&] { out.writer->append_raw(b.samples.data() + (from - b.first_index) * bps, to - from); });
    out.next = to;
    sum.samples += to - from;
  };
  auto finish = [&] {
    if (!out.writer) return;
    guarded([&] { out.writer->finish(); });
    log(fmt::format("wrote {}: {} samples ({:.3f} s){}", out.path, out.next - out.first, (out.next - out.first) / fs,
                    out.gaps ? fmt::format(", {} gaps (see /gaps)", out.gaps) : ""));
    sum.files.push_back(out.path);
    out.writer.reset();
  };
  auto reconnect = [&]() -> bool {
    client.reset();
    const Clock::time_point lost = Clock::now();
    log(fmt::format("connection to {}:{} lost; reconnecting for up to {:g} s", opt_.host, opt_.port, opt_.reconnect_s));
    while (!stop_ && seconds_since(lost) < opt_.reconnect_s) {
      if (out.writer) flush();
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      try {
        auto c = std::make_unique<StreamClient>(opt_.host, opt_.port, 1.0);
        if (!same_stream(c->info(), info)) throw DataError(c->peer(), "came back with another stream (rate, receivers, type or scale changed)");
        client = std::move(c);
        ++sum.reconnections;
        log("reconnected");
        return true;
      } catch (const DataError& e) {
        if (std::string(e.what()).find("came back") != std::string::npos) throw;
      }
    }
    return false;
  };

  // The trigger's indices assume a contiguous stream: after a break it starts over.
  auto restart_trigger = [&] {
    trig = std::make_unique<MotionTrigger>(opt_.motion, R, fs);
    trig_started = false;
    ring.clear();
    ring_total = 0;
  };
  auto on_block = [&](const Block& b) {
    const std::uint64_t end = b.first_index + b.num_samples;
    if (have_expected && b.first_index < expected_index) {
      if (end <= expected_index && expected_index - b.first_index < (1ull << 40)) return;  // a repeat: already written
      finish();
      if (!opt_.trigger) {
        sum.end_reason = "the server's stream restarted (its sample index went back)";
        done = true;
        return;
      }
      have_expected = false;  // a new stream: start over
      restart_trigger();
    }
    if (have_expected && b.first_index > expected_index && b.first_index - expected_index > max_gap) {
      // A leap no loss explains (a corrupt or foreign index): filled with zeros it would
      // fill the disk, so the file ends here, as at a restart.
      finish();
      if (!opt_.trigger) {
        sum.end_reason = fmt::format("the server's stream index leapt {} samples ahead (more than {:g} s): not filled with zeros",
                                     b.first_index - expected_index, max_gap / fs);
        done = true;
        return;
      }
      have_expected = false;
      restart_trigger();
    }
    if (have_expected && b.first_index > expected_index) {
      const std::uint64_t missing = b.first_index - expected_index;
      ++sum.gaps;
      sum.missing_samples += missing;
      log(fmt::format("gap: {} samples ({:.1f} ms) missing from stream index {} (block sequence {} after {})", missing,
                      1e3 * missing / fs, expected_index, b.sequence, expected_seq - 1));
      if (out.writer && !opt_.trigger) {
        const std::uint64_t fill = target ? std::min(missing, out.first + target - out.next) : missing;
        guarded([&] {
          out.writer->add_gap(out.next - out.first, fill);
          out.writer->append_zeros(fill);
        });
        out.next += fill;
        sum.samples += fill;
        ++out.gaps;
      } else if (opt_.trigger) {
        finish();  // an event cut by a gap ends there; the trigger learns the rest anew
        restart_trigger();
      }
    }
    have_expected = true;
    expected_index = end;
    expected_seq = b.sequence + 1;
    if (!opt_.trigger) {
      if (!out.writer) open(opt_.output, b.first_index, b.timestamp_ns);
      write(b, std::max(b.first_index, out.next), target ? std::min(end, out.first + target) : end);
      if (target && out.next >= out.first + target) {
        sum.end_reason = fmt::format("recorded {:g} s", opt_.seconds);
        done = true;
      }
      return;
    }
    if (out.writer) write(b, b.first_index, end);
    volts.resize(std::size_t(b.num_samples) * R * 2);
    to_volts(info, b, volts.data());
    events.clear();
    if (!trig_started) trig_origin = b.first_index, trig_started = true;
    trig->process(volts.data(), b.num_samples, events);
    ring.push_back(b);
    ring_total += b.num_samples;
    while (ring_total - ring.front().num_samples >= ring_samples) {
      ring_total -= ring.front().num_samples;
      ring.pop_front();
    }
    for (const TriggerEvent& e : events) {
      const std::uint64_t at = trig_origin + e.index;
      if (e.kind == TriggerEvent::Kind::Start && !out.writer) {
        const std::uint64_t from = std::max(ring.front().first_index, at > pre ? at - pre : 0);
        open(numbered_output(opt_.output, sum.files.size() + 1), from, ring.front().timestamp_ns +
             std::int64_t((from - ring.front().first_index) * 1e9 / fs));
        for (const Block& r : ring) write(r, std::max(from, r.first_index), r.first_index + r.num_samples);
        log(fmt::format("motion at stream index {}: recording {}", at, out.path));
      } else if (e.kind == TriggerEvent::Kind::Stop) {
        finish();
      }
    }
  };

  Block block;
  std::string text;
  Clock::time_point last_frame = Clock::now();
  while (!done && !stop_) {
    if (opt_.trigger && opt_.seconds > 0 && seconds_since(started) >= opt_.seconds) {
      sum.end_reason = fmt::format("listened {:g} s", opt_.seconds);
      break;
    }
    const StreamClient::Event ev = client->next(block, text, kPoll_s);
    if (ev != StreamClient::Event::Timeout) last_frame = Clock::now();
    if (ev == StreamClient::Event::Data) {
      on_block(block);
    } else if (ev == StreamClient::Event::Notice) {
      // Typed look-ups that cannot throw: a notice is advice, never a reason to stop recording.
      const auto j = protocol::parse_json(text);
      const auto field = [&j](const char* key) { return j.is_object() && j.contains(key) ? j[key] : nlohmann::json(); };
      if (field("event") == "dropped")
        log(fmt::format("the server dropped {} blocks for this recorder: it read too slowly (disk or CPU)",
                        field("blocks").dump()));
      else if (field("event") == "source" && field("state") == "restarted")
        log(fmt::format("the source restarted its counting before stream index {}: {} samples recorded as a gap "
                        "(estimated from its clock)", field("first_index").dump(), field("missing_samples").dump()));
    } else if (ev == StreamClient::Event::End) {
      const auto j = protocol::parse_json(text);
      sum.end_reason = j.is_object() && j.contains("reason") && j["reason"].is_string() ? j["reason"].get<std::string>() : text;
      break;
    } else if (ev == StreamClient::Event::Closed ||
               (ev == StreamClient::Event::Timeout && seconds_since(last_frame) > kStalled_s)) {
      sum.malformed_frames += client->malformed();
      if (!reconnect()) {
        if (!stop_) sum.end_reason = "the connection was lost and did not come back";
        break;
      }
      last_frame = Clock::now();
    }
    if (out.writer && seconds_since(out.last_flush) >= opt_.flush_interval_s) flush();
  }
  if (client) sum.malformed_frames += client->malformed();
  sum.stopped = stop_;
  if (sum.stopped && sum.end_reason.empty()) sum.end_reason = "stopped";
  finish();
  return sum;
}

}  // namespace radar::daq
