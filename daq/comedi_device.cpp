// The Comedi source proper (comedi_source.h): built only with comedilib (RADAR_HAVE_COMEDI).
#ifdef RADAR_HAVE_COMEDI
#include <comedilib.h>
#include <fmt/chrono.h>
#include <fmt/format.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>

#include "daq/comedi_source.h"
#include "libradar/base/errors.h"

namespace radar::daq {
namespace {

constexpr int kPollMs = 100;        // how often a waiting next() looks at stop()
constexpr double kStallS = 2.0;     // no samples for this long (plus a block) is a fault
const char* const kCmdTest[] = {"ok", "invalid source", "source conflict", "invalid argument", "argument conflict",
                                "invalid channel list"};

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

unsigned aref_code(AnalogReference a) {
  switch (a) {
    case AnalogReference::Ground: return AREF_GROUND;
    case AnalogReference::Common: return AREF_COMMON;
    case AnalogReference::Differential: return AREF_DIFF;
    case AnalogReference::Other: return AREF_OTHER;
  }
  return AREF_GROUND;
}

class ComediSource : public Source {
 public:
  ComediSource(const std::string& device, const ComediOptions& opt) : device_(device), opt_(opt) {
    // comedilib prints its own errors at the default log level; the library never prints.
    comedi_loglevel(0);
    errno = 0;
    dev_.reset(comedi_open(device.c_str()));
    if (!dev_) {
      const int e = errno;  // ENOTTY: a file, but not a Comedi device
      fail(e == ENOTTY || e == EINVAL ? fmt::format("cannot open: not a Comedi device ({})", std::strerror(e))
                                      : fmt::format("cannot open: {}", std::strerror(e ? e : ENODEV)));
    }
    choose_subdevice();
    set_up_channels();
    set_up_command();
    const std::size_t R = opt.channels.size();
    info_.recording = RecordingInfo(opt.setup);
    info_.recording.sample_rate_hz = rate_hz_;
    info_.recording.sample_type = SampleType::Int16;
    info_.recording.scale = conv_.scale_v;
    info_.recording.start_time = fmt::format("{:%Y-%m-%dT%H:%M:%SZ}", fmt::gmtime(std::time(nullptr)));
    const char* board = comedi_get_board_name(dev());
    info_.source = fmt::format("comedi:{}{}", device, board ? fmt::format(" ({})", board) : "");
    info_.block_samples = opt.block_samples;
    raw_.resize(opt.block_samples * R * 2 * (lsampl_ ? sizeof(lsampl_t) : sizeof(sampl_t)));
  }
  ~ComediSource() override {
    if (running_) comedi_cancel(dev(), subdevice_);
  }

  const StreamInfo& info() const override { return info_; }
  void stop() override { stopping_ = true; }
  std::string status() const override {
    return running_ ? fmt::format("streaming, {} blocks", sequence_.load()) : "open, not started";
  }

  bool next(Block& out) override {
    if (stopping_) return finish();
    if (!running_) {
      if (comedi_command(dev(), &cmd_) < 0) fail(fmt::format("cannot start the command: {}", comedi_strerror(comedi_errno())));
      running_ = true;
    }
    if (!fill_raw()) return finish();
    const std::size_t values = raw_.size() / (lsampl_ ? sizeof(lsampl_t) : sizeof(sampl_t));
    out.samples.resize(values * 2);
    for (std::size_t i = 0; i < values; ++i) {
      std::uint32_t raw;
      if (lsampl_) {
        lsampl_t v;
        std::memcpy(&v, raw_.data() + 4 * i, 4);
        raw = v;
      } else {
        sampl_t v;
        std::memcpy(&v, raw_.data() + 2 * i, 2);
        raw = v;
      }
      const std::int16_t c = to_count(raw, conv_);
      std::memcpy(out.samples.data() + 2 * i, &c, 2);
    }
    out.num_samples = std::uint32_t(opt_.block_samples);
    out.sequence = sequence_++;
    out.first_index = produced_;
    produced_ += out.num_samples;
    // The system clock when the block's last sample arrived, less the block: its first sample.
    out.timestamp_ns = now_ns() - std::int64_t(std::llround(out.num_samples * 1e9 / rate_hz_));
    return true;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw DataError(device_, what); }
  comedi_t* dev() const { return dev_.get(); }

  void choose_subdevice() {
    int s = opt_.subdevice;
    if (s < 0) s = comedi_get_read_subdevice(dev());
    if (s < 0) s = comedi_find_subdevice_by_type(dev(), COMEDI_SUBD_AI, 0);
    if (s < 0) fail("no analog-input subdevice");
    if (s >= comedi_get_n_subdevices(dev())) fail(fmt::format("subdevice {} does not exist (comedi.subdevice)", s));
    const int flags = comedi_get_subdevice_flags(dev(), unsigned(s));
    if (flags < 0 || !(flags & SDF_CMD_READ)) fail(fmt::format("subdevice {} cannot stream (no input commands)", s));
    subdevice_ = unsigned(s);
    lsampl_ = flags & SDF_LSAMPL;
  }

  // The channel list in stream order (I0, Q0, I1, Q1, ...), one range and resolution for all.
  void set_up_channels() {
    const int n = comedi_get_n_channels(dev(), subdevice_);
    comedi_range first{};
    lsampl_t maxdata = 0;
    for (const auto& [i, q] : opt_.channels)
      for (int c : {i, q}) {
        if (c >= n) fail(fmt::format("comedi.channels: channel {} does not exist (subdevice {} has {})", c, subdevice_, n));
        const int r = comedi_find_range(dev(), subdevice_, unsigned(c), UNIT_volt, opt_.range_min_v, opt_.range_max_v);
        if (r < 0) fail(fmt::format("comedi.range_v: no range of channel {} holds [{}, {}] V", c, opt_.range_min_v, opt_.range_max_v));
        const comedi_range* rng = comedi_get_range(dev(), subdevice_, unsigned(c), unsigned(r));
        const lsampl_t md = comedi_get_maxdata(dev(), subdevice_, unsigned(c));
        if (!rng || md == 0) fail(fmt::format("channel {}: cannot read its range or resolution", c));
        if (chanlist_.empty()) first = *rng, maxdata = md;
        if (rng->min != first.min || rng->max != first.max || md != maxdata)
          fail(fmt::format("channel {}: range [{}, {}] V of {} counts differs from the first channel's: one scale "
                           "serves the stream", c, rng->min, rng->max, md));
        chanlist_.push_back(CR_PACK(unsigned(c), unsigned(r), aref_code(opt_.aref)));
      }
    conv_ = count_conversion(maxdata, first.min, first.max);
    if (opt_.buffer_bytes && comedi_set_buffer_size(dev(), subdevice_, unsigned(opt_.buffer_bytes)) < 0)
      fail(fmt::format("comedi.buffer_bytes = {}: {} (above the device's maximum? see comedi_config)", opt_.buffer_bytes,
                       comedi_strerror(comedi_errno())));
  }

  // A timed, never-ending scan of the channel list; the card may round the period.
  void set_up_command() {
    const auto period_ns = unsigned(std::llround(1e9 / opt_.sample_rate_hz));
    if (comedi_get_cmd_generic_timed(dev(), subdevice_, &cmd_, unsigned(chanlist_.size()), period_ns) < 0)
      fail(fmt::format("subdevice {} has no timed command: {}", subdevice_, comedi_strerror(comedi_errno())));
    cmd_.chanlist = chanlist_.data();
    cmd_.chanlist_len = unsigned(chanlist_.size());
    cmd_.scan_end_arg = cmd_.chanlist_len;
    cmd_.stop_src = TRIG_NONE;
    cmd_.stop_arg = 0;
    int ret = 0;
    for (int pass = 0; pass < 3 && (ret = comedi_command_test(dev(), &cmd_)) > 0; ++pass) {
    }  // each pass adjusts the arguments towards what the card can do
    if (ret < 0) fail(fmt::format("comedi_command_test: {}", comedi_strerror(comedi_errno())));
    if (ret > 0) fail(fmt::format("the card rejects the streaming command ({})", kCmdTest[ret < 6 ? ret : 0]));
    const double scan_ns = cmd_.scan_begin_src == TRIG_TIMER ? cmd_.scan_begin_arg : double(cmd_.convert_arg) * cmd_.chanlist_len;
    rate_hz_ = scan_ns > 0 ? 1e9 / scan_ns : 0;
    if (!(std::abs(rate_hz_ - opt_.sample_rate_hz) <= 1e-3 * opt_.sample_rate_hz))
      throw ConfigError(fmt::format("comedi.sample_rate_hz = {}: the card's nearest rate for {} channels is {:.9g} Hz",
                                    opt_.sample_rate_hz, chanlist_.size(), rate_hz_));
  }

  // Reads one block of raw values; false when stop() was called first.
  bool fill_raw() {
    std::size_t have = 0;
    const pollfd wait_for{comedi_fileno(dev()), POLLIN, 0};
    auto last = std::chrono::steady_clock::now();
    const double stall_s = kStallS + opt_.block_samples / rate_hz_;
    while (have < raw_.size()) {
      if (stopping_) return false;
      pollfd p = wait_for;
      const int ready = ::poll(&p, 1, kPollMs);
      if (ready < 0 && errno != EINTR) fail(fmt::format("poll: {}", std::strerror(errno)));
      if (ready <= 0) {
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - last).count() > stall_s)
          fail(fmt::format("no samples for {:.3g} s (clock or trigger wiring?)", stall_s));
        continue;
      }
      const ssize_t got = ::read(p.fd, raw_.data() + have, raw_.size() - have);
      if (got < 0 && (errno == EAGAIN || errno == EINTR)) continue;
      if (got < 0 && errno == EPIPE) fail("buffer overrun: samples were lost (raise comedi.buffer_bytes or block_samples)");
      if (got < 0) fail(fmt::format("read: {}", std::strerror(errno)));
      if (got == 0) fail("the acquisition stopped (buffer overrun or a card fault)");
      have += std::size_t(got);
      last = std::chrono::steady_clock::now();
    }
    return true;
  }

  bool finish() {
    if (running_) comedi_cancel(dev(), subdevice_);
    running_ = false;
    return false;
  }

  std::string device_;
  ComediOptions opt_;
  // Closed by its deleter also when the constructor throws half way.
  std::unique_ptr<comedi_t, int (*)(comedi_t*)> dev_{nullptr, comedi_close};
  unsigned subdevice_ = 0;
  bool lsampl_ = false;
  std::atomic<bool> running_{false}, stopping_{false};
  std::vector<unsigned> chanlist_;
  comedi_cmd cmd_{};
  CountConversion conv_;
  double rate_hz_ = 0;
  StreamInfo info_;
  std::vector<std::uint8_t> raw_;  // one block as the card delivers it
  std::atomic<std::uint64_t> sequence_{0};
  std::uint64_t produced_ = 0;
};

}  // namespace

std::unique_ptr<Source> open_comedi(const std::string& device, const std::string& config_path) {
  return std::make_unique<ComediSource>(device, load_comedi_options(config_path));
}

}  // namespace radar::daq
#endif  // RADAR_HAVE_COMEDI
