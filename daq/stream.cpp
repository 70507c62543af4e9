#include "daq/stream.h"

#include <cstring>

namespace radar::daq {

std::size_t StreamInfo::bytes_per_sample() const {
  return num_receivers() * 2 * (recording.sample_type == SampleType::Int16 ? 2 : 4);
}

bool same_stream(const StreamInfo& a, const StreamInfo& b) {
  const RecordingInfo &x = a.recording, &y = b.recording;
  return x.sample_rate_hz == y.sample_rate_hz && x.sample_type == y.sample_type && x.scale == y.scale &&
         a.num_receivers() == b.num_receivers();
}

void to_volts(const StreamInfo& info, const Block& block, double* out) {
  const std::size_t values = std::size_t(block.num_samples) * info.num_receivers() * 2;
  const std::uint8_t* in = block.samples.data();
  if (info.recording.sample_type == SampleType::Int16) {
    const double scale = info.recording.scale;
    for (std::size_t i = 0; i < values; ++i) {
      std::int16_t c;
      std::memcpy(&c, in + 2 * i, 2);
      out[i] = c * scale;
    }
  } else {
    for (std::size_t i = 0; i < values; ++i) {
      float v;
      std::memcpy(&v, in + 4 * i, 4);
      out[i] = v;
    }
  }
}

}  // namespace radar::daq
