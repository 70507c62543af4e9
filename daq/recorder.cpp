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
using Log = std::function<void(const std::string&)>;
constexpr double kPoll_s = 0.1;       // how often the loop looks at stop() and the flush timer
constexpr double kStalled_s = 3.0;    // no frame for this long: the connection is treated as lost
constexpr double kMaxSlow_s = 60.0;   // see max_gap

std::string iso8601(std::int64_t unix_ns) {
  const std::time_t t = static_cast<std::time_t>(unix_ns / 1000000000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:06d}Z", buf, (unix_ns / 1000) % 1000000);
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// What a failed write looks like to the user: errno holds the system's reason, set by the
// writer's own reservation of space (posix_fallocate) or left by HDF5's failed write().
std::string write_failure(int err) {
  if (err == ENOSPC || err == EDQUOT) return "the disk is full";
  if (err == EFBIG) return "the file size limit is reached (ulimit -f)";
  return err ? std::strerror(err) : "an I/O error";
}

// The file being written: stream indices [first, next). It counts what it writes into the
// summary (samples, files) and tells `log` of each file it completes.
class OutputFile {
 public:
  OutputFile(const StreamInfo& info, const RecorderOptions& opt, RecorderSummary& sum, const Log& log)
      : info_(info), opt_(opt), sum_(sum), log_(log), fs_(info.recording.sample_rate_hz), bps_(info.bytes_per_sample()),
        options_json_(nlohmann::json{{"host", opt.host}, {"port", opt.port}, {"seconds", opt.seconds},
                                     {"trigger", opt.trigger}, {"pre_trigger_s", opt.pre_trigger_s},
                                     {"flush_interval_s", opt.flush_interval_s}}.dump()) {}

  bool is_open() const { return writer_ != nullptr; }
  const std::string& path() const { return path_; }
  std::uint64_t first() const { return first_; }
  std::uint64_t next() const { return next_; }

  void open(const std::string& path, std::uint64_t first, std::int64_t timestamp_ns) {
    RecordingInfo ri = info_.recording;
    ri.num_samples = 0;
    ri.stream_first_index = first;
    ri.start_time = iso8601(timestamp_ns);
    ri.has_truth = false;
    writer_ = std::make_unique<LiveRecordingWriter>(path, ri, Provenance::current(opt_.command_line, options_json_), opt_.force);
    path_ = path;
    first_ = next_ = first;
    gaps_ = flushed_ = 0;
    last_flush_ = Clock::now();
  }

  void write(const Block& b, std::uint64_t from, std::uint64_t to) {  // stream indices within b
    if (to <= from) return;
    guarded([&] { writer_->append_raw(b.samples.data() + (from - b.first_index) * bps_, to - from); });
    next_ = to;
    sum_.samples += to - from;
  }

  // `samples` of zeros, listed in the file's /gaps.
  void fill_gap(std::uint64_t samples) {
    guarded([&] {
      writer_->add_gap(next_ - first_, samples);
      writer_->append_zeros(samples);
    });
    next_ += samples;
    sum_.samples += samples;
    ++gaps_;
  }

  void flush() {
    guarded([&] { writer_->flush(); });
    flushed_ = next_ - first_;
    last_flush_ = Clock::now();
  }

  void flush_if_due() {
    if (writer_ && seconds_since(last_flush_) >= opt_.flush_interval_s) flush();
  }

  // With a reason the file stays recording_complete = 0 and says why (the source failed).
  void finish(const std::string& incomplete_reason = "") {
    if (!writer_) return;
    guarded([&] { writer_->finish(incomplete_reason); });
    log_(fmt::format("wrote {}: {} samples ({:.3f} s){}{}", path_, next_ - first_, (next_ - first_) / fs_,
                     gaps_ ? fmt::format(", {} gaps (see /gaps)", gaps_) : "",
                     incomplete_reason.empty() ? "" : ", INCOMPLETE: " + incomplete_reason));
    sum_.files.push_back(path_);
    writer_.reset();
  }

 private:
  // Every call that writes the file: a failure ends the recording with RecordingWriteError,
  // and the file keeps what its last flush made safe.
  template <typename Fn>
  void guarded(const Fn& fn) {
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
                                            path_, write_failure(err), flushed_, flushed_ / fs_,
                                            known ? "" : " (" + cause + ")"));
    }
  }

  const StreamInfo& info_;
  const RecorderOptions& opt_;
  RecorderSummary& sum_;
  const Log& log_;
  const double fs_;
  const std::size_t bps_;
  const std::string options_json_;
  std::unique_ptr<LiveRecordingWriter> writer_;
  std::string path_;
  std::uint64_t first_ = 0, next_ = 0, gaps_ = 0, flushed_ = 0;  // flushed: samples safe from a crash
  Clock::time_point last_flush_;
};

// The motion trigger, and the blocks it saw last: an event's file starts before the motion.
class PreTrigger {
 public:
  PreTrigger(const RecorderOptions& opt, const StreamInfo& info)
      : motion_(opt.motion), info_(info), R_(info.num_receivers()), fs_(info.recording.sample_rate_hz),
        pre_(static_cast<std::uint64_t>(std::llround(opt.pre_trigger_s * fs_))),
        ring_samples_(pre_ + static_cast<std::uint64_t>((opt.motion.min_motion_s + 2 * opt.motion.window_s) * fs_)),
        trig_(std::make_unique<MotionTrigger>(motion_, R_, fs_)) {}

  // A gap inside an event: the trigger goes on over it (the motion it saw goes on too), its
  // indices, which count the samples it saw, now `missing` behind the stream's. The blocks
  // kept from before the gap cannot start a later file: they are let go.
  void skip(std::uint64_t missing) {
    origin_ += missing;
    ring_.clear();
    ring_total_ = 0;
  }

  // The trigger's indices assume a contiguous stream: after a break it starts over.
  void restart() {
    trig_ = std::make_unique<MotionTrigger>(motion_, R_, fs_);
    started_ = false;
    ring_.clear();
    ring_total_ = 0;
  }

  // The events `b` completes, their indices counted from origin().
  const std::vector<TriggerEvent>& process(const Block& b) {
    volts_.resize(std::size_t(b.num_samples) * R_ * 2);
    to_volts(info_, b, volts_.data());
    events_.clear();
    if (!started_) origin_ = b.first_index, started_ = true;
    trig_->process(volts_.data(), b.num_samples, events_);
    ring_.push_back(b);
    ring_total_ += b.num_samples;
    while (ring_total_ - ring_.front().num_samples >= ring_samples_) {
      ring_total_ -= ring_.front().num_samples;
      ring_.pop_front();
    }
    return events_;
  }

  std::uint64_t origin() const { return origin_; }  // stream index of the trigger's first sample
  const std::deque<Block>& ring() const { return ring_; }
  // Where the file of motion starting at stream index `at` starts: pre_trigger_s before, or
  // at the oldest sample kept.
  std::uint64_t first_kept(std::uint64_t at) const { return std::max(ring_.front().first_index, at > pre_ ? at - pre_ : 0); }

 private:
  const MotionTriggerOptions& motion_;
  const StreamInfo& info_;
  const std::size_t R_;
  const double fs_;
  const std::uint64_t pre_, ring_samples_;
  std::unique_ptr<MotionTrigger> trig_;
  std::uint64_t origin_ = 0;
  bool started_ = false;
  std::deque<Block> ring_;  // the blocks before the event (pre-trigger)
  std::uint64_t ring_total_ = 0;
  std::vector<double> volts_;
  std::vector<TriggerEvent> events_;
};

// Where a block stands against the one expected: the next (or the first), a repeat already
// written, a gap, or a break (the index went back, or leapt further than any loss explains).
enum class Step { Next, Repeat, WentBack, Leapt, Gap };

void log_notice(const std::string& text, const Log& log) {
  // Typed look-ups that cannot throw: a notice is advice, never a reason to stop recording.
  const auto j = protocol::parse_json(text);
  const auto field = [&j](const char* key) { return j.is_object() && j.contains(key) ? j[key] : nlohmann::json(); };
  if (field("event") == "dropped")
    log(fmt::format("the server dropped {} blocks for this recorder: it read too slowly (disk or CPU)",
                    field("blocks").dump()));
  else if (field("event") == "source" && field("state") == "restarted")
    log(fmt::format("the source restarted its counting before stream index {}: {} samples recorded as a gap "
                    "(estimated from its clock)", field("first_index").dump(), field("missing_samples").dump()));
}

// One run of the recorder on a connected client: the frames, the continuity of the stream's
// indices, the file (or, with the trigger, the files) and reconnections.
class Session {
 public:
  Session(const RecorderOptions& opt, std::unique_ptr<StreamClient> client, const std::atomic<bool>& stop, const Log& log)
      : opt_(opt), stop_(stop), log_(log), client_(std::move(client)), info_(client_->info()),
        fs_(info_.recording.sample_rate_hz), target_(static_cast<std::uint64_t>(std::llround(opt.seconds * fs_))),
        // The largest gap believed: a reconnection's, plus a minute of a recorder too slow to read.
        max_gap_(static_cast<std::uint64_t>((opt.reconnect_s + kMaxSlow_s) * fs_)), started_(Clock::now()),
        trigger_(opt, info_), out_(info_, opt, sum_, log) {}

  RecorderSummary run();

 private:
  bool reconnect();
  Step classify(const Block& b) const;
  void on_block(const Block& b);
  void check_sequence(const Block& b);
  bool on_reset(const Block& b);
  void on_end(const std::string& text);
  void missing_at_end(std::uint64_t samples, std::uint64_t blocks);
  bool on_break(const std::string& reason);
  void on_gap(const Block& b);
  void record(const Block& b);
  void record_triggered(const Block& b);

  const RecorderOptions& opt_;
  const std::atomic<bool>& stop_;
  const Log& log_;
  RecorderSummary sum_;
  std::unique_ptr<StreamClient> client_;
  const StreamInfo info_;
  const double fs_;
  const std::uint64_t target_, max_gap_;
  const Clock::time_point started_;
  PreTrigger trigger_;
  OutputFile out_;
  bool have_expected_ = false, done_ = false, refusal_told_ = false;
  std::string incomplete_reason_;  // the source failed: the file stays incomplete
  std::uint64_t expected_index_ = 0, expected_seq_ = 0;
};

RecorderSummary Session::run() {
  Block block;
  std::string text;
  Clock::time_point last_frame = Clock::now();
  while (!done_ && !stop_) {
    if (opt_.trigger && opt_.seconds > 0 && seconds_since(started_) >= opt_.seconds) {
      sum_.end_reason = fmt::format("listened {:g} s", opt_.seconds);
      break;
    }
    const StreamClient::Event ev = client_->next(block, text, kPoll_s);
    if (ev != StreamClient::Event::Timeout) last_frame = Clock::now();
    if (ev == StreamClient::Event::Data) {
      on_block(block);
    } else if (ev == StreamClient::Event::Notice) {
      log_notice(text, log_);
    } else if (ev == StreamClient::Event::End) {
      on_end(text);
      break;
    } else if (ev == StreamClient::Event::Closed ||
               (ev == StreamClient::Event::Timeout && seconds_since(last_frame) > kStalled_s)) {
      sum_.malformed_frames += client_->malformed();
      if (!reconnect()) {
        if (!stop_) sum_.end_reason = "the connection was lost and did not come back";
        break;
      }
      last_frame = Clock::now();
    }
    // A refusal (a wrong token) is worth a line: blocks may then be lost to a source that would have waited.
    if (client_ && !client_->reading_refused().empty() && !refusal_told_) {
      refusal_told_ = true;
      log_(fmt::format("the server refused lossless reading: {}", client_->reading_refused()));
    }
    out_.flush_if_due();
  }
  if (client_) sum_.malformed_frames += client_->malformed();
  sum_.stopped = stop_;
  if (sum_.stopped && sum_.end_reason.empty()) sum_.end_reason = "stopped";
  out_.finish(incomplete_reason_);
  return sum_;
}

// The server's end: a failed source leaves the file incomplete, and what it produced beyond
// the last block received (lost at the tail, where no later block shows it) is a gap.
void Session::on_end(const std::string& text) {
  const protocol::EndInfo end = protocol::parse_end(text);
  sum_.end_reason = end.reason;
  if (end.failed) {
    sum_.source_failed = true;
    incomplete_reason_ = end.reason;
    log_(fmt::format("the stream ended on an error: {}", end.reason));
  }
  if (!end.has_counts || !have_expected_ || done_) return;
  if (end.end_index > expected_index_ || end.end_sequence > expected_seq_)
    missing_at_end(end.end_index - std::min(end.end_index, expected_index_), end.end_sequence - std::min(end.end_sequence, expected_seq_));
}

void Session::missing_at_end(std::uint64_t samples, std::uint64_t blocks) {
  if (samples == 0) {  // blocks without samples cannot be: a block lost that the index did not count
    ++sum_.sequence_errors;
    log_(fmt::format("the server produced {} blocks more than arrived, but no samples more", blocks));
    return;
  }
  ++sum_.gaps;
  sum_.missing_samples += samples;
  log_(fmt::format("gap at the end: {} samples ({:.1f} ms, {} blocks) produced after stream index {} never arrived",
                   samples, 1e3 * samples / fs_, blocks, expected_index_));
  if (out_.is_open() && samples <= max_gap_)  // with the trigger, in the drop it cut short
    out_.fill_gap(target_ && !opt_.trigger ? std::min(samples, out_.first() + target_ - out_.next()) : samples);
}

bool Session::reconnect() {
  client_.reset();
  const Clock::time_point lost = Clock::now();
  log_(fmt::format("connection to {}:{} lost; reconnecting for up to {:g} s", opt_.host, opt_.port, opt_.reconnect_s));
  while (!stop_ && seconds_since(lost) < opt_.reconnect_s) {
    if (out_.is_open()) out_.flush();
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    try {
      auto c = std::make_unique<StreamClient>(opt_.host, opt_.port, 1.0, Reading::Lossless, opt_.token);
      if (!same_stream(c->info(), info_)) throw DataError(c->peer(), "came back with another stream (rate, receivers, type or scale changed)");
      client_ = std::move(c);
      ++sum_.reconnections;
      log_("reconnected");
      return true;
    } catch (const DataError& e) {
      if (std::string(e.what()).find("came back") != std::string::npos) throw;
    }
  }
  return false;
}

Step Session::classify(const Block& b) const {
  if (!have_expected_ || b.first_index == expected_index_) return Step::Next;
  const std::uint64_t end = b.first_index + b.num_samples;
  if (b.first_index < expected_index_)
    return end <= expected_index_ && expected_index_ - b.first_index < (1ull << 40) ? Step::Repeat : Step::WentBack;
  return b.first_index - expected_index_ > max_gap_ ? Step::Leapt : Step::Gap;
}

void Session::on_block(const Block& b) {
  switch (classify(b)) {
    case Step::Repeat:
      return;  // already written
    case Step::WentBack:
      if (!on_break("the server's stream restarted (its sample index went back)")) return;
      break;
    case Step::Leapt:
      // A leap no loss explains (a corrupt or foreign index): filled with zeros it would
      // fill the disk, so the file ends here, as at a restart.
      if (!on_break(fmt::format("the server's stream index leapt {} samples ahead (more than {:g} s): not filled with zeros",
                                b.first_index - expected_index_, max_gap_ / fs_)))
        return;
      break;
    case Step::Gap:
      on_gap(b);
      break;
    case Step::Next:
      break;
  }
  check_sequence(b);
  have_expected_ = true;
  expected_index_ = b.first_index + b.num_samples;
  expected_seq_ = b.sequence + 1;
  if (b.reset && !on_reset(b)) return;
  if (opt_.trigger)
    record_triggered(b);
  else
    record(b);
}

// The source put its scene back before `b` (the signal steps): a file across the step would
// not process as one drop. A plain recording ends before it (false); with the trigger no file
// is open at a reset (the source rests longer than rest_s first), and the trigger starts over
// so that the step never counts as motion.
bool Session::on_reset(const Block& b) {
  if (!opt_.trigger && out_.is_open()) {
    out_.finish();
    sum_.end_reason = fmt::format("the source put its scene back at stream index {}: the recording ends before the step",
                                  b.first_index);
    done_ = true;
    return false;
  }
  out_.finish();
  trigger_.restart();
  return true;
}

// The sequence must say what the indices say: one more after contiguous samples, a skip
// after missing ones. A block lost with nothing else to show for it is caught here.
void Session::check_sequence(const Block& b) {
  if (!have_expected_ || (b.sequence == expected_seq_ && b.first_index == expected_index_)) return;
  const bool contiguous = b.first_index == expected_index_;
  if (contiguous == (b.sequence == expected_seq_) || (!contiguous && b.sequence > expected_seq_)) return;
  ++sum_.sequence_errors;
  log_(fmt::format("block sequence {} after {} at stream index {}: {}", b.sequence, expected_seq_ - 1, b.first_index,
                   contiguous ? "the sequence skips where the samples follow on" : "the samples skip where the sequence does not"));
}

// The file ends at a break; without the trigger so does the recording (false), with it the
// stream counts as new and the trigger starts over.
bool Session::on_break(const std::string& reason) {
  out_.finish();
  if (!opt_.trigger) {
    sum_.end_reason = reason;
    done_ = true;
    return false;
  }
  have_expected_ = false;  // a new stream: start over
  trigger_.restart();
  return true;
}

void Session::on_gap(const Block& b) {
  const std::uint64_t missing = b.first_index - expected_index_;
  ++sum_.gaps;
  sum_.missing_samples += missing;
  log_(fmt::format("gap: {} samples ({:.1f} ms) missing from stream index {} (block sequence {} after {})", missing,
                   1e3 * missing / fs_, expected_index_, b.sequence, expected_seq_ - 1));
  if (!opt_.trigger) {
    out_.fill_gap(target_ ? std::min(missing, out_.first() + target_ - out_.next()) : missing);
  } else if (out_.is_open()) {
    out_.fill_gap(missing);  // in the drop's file, whose /gaps then says where
    trigger_.skip(missing);
  } else {
    trigger_.restart();  // at rest: the trigger learns anew, its kept blocks would straddle the gap
  }
}

// One file from the first block on, up to `seconds` of samples.
void Session::record(const Block& b) {
  const std::uint64_t end = b.first_index + b.num_samples;
  if (!out_.is_open()) out_.open(opt_.output, b.first_index, b.timestamp_ns);
  out_.write(b, std::max(b.first_index, out_.next()), target_ ? std::min(end, out_.first() + target_) : end);
  if (target_ && out_.next() >= out_.first() + target_) {
    sum_.end_reason = fmt::format("recorded {:g} s", opt_.seconds);
    done_ = true;
  }
}

// One file per motion event, opened with the blocks kept from before it.
void Session::record_triggered(const Block& b) {
  if (out_.is_open()) out_.write(b, b.first_index, b.first_index + b.num_samples);
  for (const TriggerEvent& e : trigger_.process(b)) {
    const std::uint64_t at = trigger_.origin() + e.index;
    if (e.kind == TriggerEvent::Kind::Start && !out_.is_open()) {
      const std::deque<Block>& ring = trigger_.ring();
      const std::uint64_t from = trigger_.first_kept(at);
      out_.open(numbered_output(opt_.output, sum_.files.size() + 1), from, ring.front().timestamp_ns +
                std::int64_t((from - ring.front().first_index) * 1e9 / fs_));
      for (const Block& r : ring) out_.write(r, std::max(from, r.first_index), r.first_index + r.num_samples);
      log_(fmt::format("motion at stream index {}: recording {}", at, out_.path()));
    } else if (e.kind == TriggerEvent::Kind::Stop) {
      out_.finish();
    }
  }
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

void check_numbered_outputs(const std::string& output, bool force) {
  check_output_path(numbered_output(output, 1), force);  // the directory, and the first name
  if (force) return;
  const std::filesystem::path p(output);
  const std::string stem = p.stem().string() + "-", ext = p.extension().string();
  const std::filesystem::path dir = p.parent_path().empty() ? "." : p.parent_path();
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() < stem.size() + 3 + ext.size() || name.compare(0, stem.size(), stem) != 0 ||
        name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
      continue;
    const std::string digits = name.substr(stem.size(), name.size() - stem.size() - ext.size());
    if (std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
      throw DataError(entry.path().string(), "exists: a drop would be lost when its turn came (give --force to overwrite)");
  }
}

Recorder::Recorder(const RecorderOptions& opt) : opt_(opt) { opt_.validate(); }

RecorderSummary Recorder::run(const std::function<void(const std::string&)>& log) {
  // Before anything is received: a name refused at the first drop would lose that drop.
  if (opt_.trigger) check_numbered_outputs(opt_.output, opt_.force);
  else check_output_path(opt_.output, opt_.force);
  // Lossless: a source without a clock waits for this recorder rather than drop its blocks.
  auto client = std::make_unique<StreamClient>(opt_.host, opt_.port, 5.0, Reading::Lossless, opt_.token);
  return Session(opt_, std::move(client), stop_, log).run();
}

}  // namespace radar::daq
