#include "daq/sources.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "libradar/base/errors.h"

namespace radar::daq {

bool Pacer::wait_for_sample(std::uint64_t index, bool paced) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!started_) {
    started_ = true;
    t0_ = std::chrono::steady_clock::now();
    unix0_ns_ = std::chrono::duration_cast<std::chrono::nanoseconds>(
                    std::chrono::system_clock::now().time_since_epoch()).count();
  }
  if (paced) {
    const auto due = t0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(index / rate_));
    wake_.wait_until(lock, due, [&] { return stopped_; });
  }
  return !stopped_;
}

void Pacer::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
  }
  wake_.notify_all();
}

bool Pacer::stopped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stopped_;
}

std::int64_t Pacer::unix_ns(std::uint64_t index) const {
  return unix0_ns_ + std::llround(index * 1e9 / rate_);
}

void from_volts(const StreamInfo& info, const double* volts, std::size_t count, std::vector<std::uint8_t>& out) {
  const std::size_t values = count * info.num_receivers() * 2;
  out.resize(count * info.bytes_per_sample());
  if (info.recording.sample_type == SampleType::Int16) {
    const double scale = info.recording.scale;
    for (std::size_t i = 0; i < values; ++i) {
      const double q = std::isnan(volts[i]) ? 0.0 : volts[i] / scale;
      const auto c = static_cast<std::int16_t>(std::lround(std::clamp(q, -32768.0, 32767.0)));
      std::memcpy(&out[2 * i], &c, 2);
    }
  } else {
    for (std::size_t i = 0; i < values; ++i) {
      const float v = static_cast<float>(volts[i]);
      std::memcpy(&out[4 * i], &v, 4);
    }
  }
}

namespace {
// The next block of a source from its volts; advances the source's counters.
template <typename Index>
void fill_block(const StreamInfo& info, const Pacer& pacer, const double* volts, std::size_t count,
                std::uint64_t& sequence, Index& next_index, Block& out) {
  out.restart_gap = 0;
  out.sequence = sequence++;
  out.first_index = next_index;
  out.timestamp_ns = pacer.unix_ns(next_index);
  out.num_samples = static_cast<std::uint32_t>(count);
  from_volts(info, volts, count, out.samples);
  next_index += count;
}
}  // namespace

void SimSourceOptions::validate() const {
  require(block_samples >= 1 && block_samples <= 1000000, "sim_source.block_samples", double(block_samples), "in [1, 1e6]");
  require(drop_period_s >= 0 && drop_period_s <= 3600, "sim_source.drop_period_s", drop_period_s, "in [0, 3600] s");
  require(first_drop_s >= 0 && first_drop_s <= 3600, "sim_source.first_drop_s", first_drop_s, "in [0, 3600] s");
  require(rest_after_s >= 0 && rest_after_s <= 60, "sim_source.rest_after_s", rest_after_s, "in [0, 60] s");
  require(rest_before_s >= 0 && rest_before_s <= 60, "sim_source.rest_before_s", rest_before_s, "in [0, 60] s");
}

SimSource::SimSource(const SimOptions& scene, const SimSourceOptions& opt, const std::string& name)
    : scene_(scene), opt_(opt), motion_((opt.validate(), scene)), synth_(scene), pacer_(scene.sample_rate_hz) {
  const double fs = scene_.sample_rate_hz;
  info_.recording = sim_recording_info(scene_);
  info_.recording.num_samples = 0;
  if (scene_.sample_type == SampleType::Int16) info_.recording.scale = synth_.int16_scale_v(motion_);
  info_.source = name;
  info_.block_samples = opt_.block_samples;
  release_offset_ = static_cast<std::uint64_t>(std::ceil(scene_.release_time_s * fs));
  // A drop plays the scene's recording from the release to its end (duration_s), then rests.
  const auto end = static_cast<std::uint64_t>(std::llround((scene_.duration_s + opt_.rest_after_s) * fs));
  drop_samples_ = end - std::min(release_offset_, end);
  // A drop ends at a block's end; the rest before the next follows the reset.
  const double drop_s = drop_samples_ / fs + double(opt_.block_samples) / fs + opt_.rest_before_s;
  if (opt_.drop_period_s > 0 && opt_.drop_period_s < drop_s)
    throw ConfigError(fmt::format("sim_source.drop_period_s = {}: must be >= the drop, its rest in the bed and the rest "
                                  "before the next ({:.3f} s)", opt_.drop_period_s, drop_s));
  next_timer_ = static_cast<std::uint64_t>(std::llround(opt_.first_drop_s * fs));
  positions_.resize(opt_.block_samples);
  velocities_.resize(opt_.block_samples);
  volts_.resize(opt_.block_samples * info_.num_receivers() * 2);
}

MotionState SimSource::state(std::uint64_t n) {
  const MotionState rest{scene_.scene.initial_position_m, Vec3::Zero()};
  if (drop_start_ < 0) {
    if (opt_.drop_period_s <= 0 || n < next_timer_ || n < earliest_drop_) return rest;
    drop_start_ = static_cast<std::int64_t>(n);
    ++drops_;
    while (next_timer_ <= n) next_timer_ += std::llround(opt_.drop_period_s * scene_.sample_rate_hz);
  }
  // Past the drop's end the sphere lies where it stopped, to the block's end.
  const std::uint64_t m = n - static_cast<std::uint64_t>(drop_start_.load());
  return motion_.at((m + release_offset_) / scene_.sample_rate_hz);
}

bool SimSource::next(Block& out) {
  const std::size_t count = opt_.block_samples;
  if (!pacer_.wait_for_sample(next_index_ + count, opt_.paced)) return false;
  out.reset = std::exchange(reset_pending_, false);
  if (drop_start_ < 0 && next_index_ >= earliest_drop_ && trigger_requested_.exchange(false)) {
    drop_start_ = static_cast<std::int64_t>(next_index_);
    ++drops_;
  }
  for (std::size_t j = 0; j < count; ++j) {
    const MotionState s = state(next_index_ + j);
    positions_[j] = s.position_m;
    velocities_[j] = s.velocity_mps;
  }
  synth_.generate(positions_.data(), count, volts_.data(), nullptr, velocities_.data());
  const std::uint64_t end = next_index_ + count;
  fill_block(info_, pacer_, volts_.data(), count, sequence_, next_index_, out);
  // The drop and its rest in the bed are over: the sphere goes back between this block and
  // the next, and rests there before another drop.
  if (drop_start_ >= 0 && end - static_cast<std::uint64_t>(drop_start_.load()) >= drop_samples_) {
    drop_start_ = -1;
    reset_pending_ = true;
    earliest_drop_ = end + static_cast<std::uint64_t>(std::llround(opt_.rest_before_s * scene_.sample_rate_hz));
  }
  return true;
}

bool SimSource::trigger() {
  if (drop_start_ >= 0) return false;  // a drop in progress
  trigger_requested_ = true;
  return true;
}

std::string SimSource::status() const {
  return fmt::format("{}, {} drops, {:.1f} s streamed", drop_start_ >= 0 ? "dropping" : "at rest", drops_.load(),
                     next_index_ / scene_.sample_rate_hz);
}

ReplaySource::ReplaySource(const std::string& path, std::size_t block_samples, bool paced)
    : reader_(std::make_unique<RecordingReader>(path)), paced_(paced), pacer_(reader_->info().sample_rate_hz) {
  require(block_samples >= 1 && block_samples <= 1000000, "replay.block_samples", double(block_samples), "in [1, 1e6]");
  info_.recording = reader_->info();
  info_.source = "replay:" + path;
  info_.block_samples = block_samples;
  volts_.resize(block_samples * info_.num_receivers() * 2);
}

ReplaySource::~ReplaySource() = default;

bool ReplaySource::next(Block& out) {
  const std::uint64_t total = info_.recording.num_samples;
  if (next_index_ >= total) return false;
  const std::size_t count = std::min<std::uint64_t>(info_.block_samples, total - next_index_);
  if (!pacer_.wait_for_sample(next_index_ + count, paced_)) return false;
  reader_->read(next_index_, count, volts_.data());
  out.reset = false;
  // count * scale read back to counts is exact (|error| << scale / 2): the stream carries
  // the file's own numbers.
  fill_block(info_, pacer_, volts_.data(), count, sequence_, next_index_, out);
  return true;
}

std::string ReplaySource::status() const {
  return fmt::format("replayed {:.1f} of {:.1f} s", next_index_ / info_.recording.sample_rate_hz,
                     info_.recording.duration_s());
}

}  // namespace radar::daq
