#include "libradar/process/block_reader.h"

#include <algorithm>

namespace radar {

BlockReader::BlockReader(RecordingReader& rd, std::size_t first, std::size_t count, std::size_t block, bool ahead)
    : rd_(rd), first_(first), n_(count), block_(std::max<std::size_t>(1, block)), values_(rd.info().num_receivers() * 2),
      blocks_((count + block_ - 1) / block_) {
  for (auto& b : buf_) b.resize(std::min(block_, n_) * values_);
  if (ahead && blocks_ > 1) thread_ = std::thread([this] { run(); });
}

BlockReader::~BlockReader() {
  if (!thread_.joinable()) return;
  {
    const std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void BlockReader::fill(std::size_t j) {
  const std::size_t at = j * block_;
  rd_.read(first_ + at, std::min(block_, n_ - at), buf_[j % 2].data());
}

void BlockReader::run() {
  for (std::size_t j = 0; j < blocks_; ++j) {
    {
      std::unique_lock<std::mutex> lock(m_);
      cv_.wait(lock, [&] { return stop_ || j < released_ + 2; });  // its slot is free
      if (stop_) return;
    }
    try {
      fill(j);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(m_);
      error_ = std::current_exception();
      failed_ = j;
      cv_.notify_all();
      return;
    }
    {
      const std::lock_guard<std::mutex> lock(m_);
      filled_ = j + 1;
    }
    cv_.notify_all();
  }
}

BlockReader::Block BlockReader::next() {
  const std::size_t j = given_;
  if (j >= blocks_) return {};
  if (thread_.joinable()) {
    std::unique_lock<std::mutex> lock(m_);
    released_ = j;  // the caller is done with block j - 1
    cv_.notify_all();
    // The blocks before a failed one are handed out first, as without the thread.
    cv_.wait(lock, [&] { return filled_ > j || (error_ && failed_ == j); });
    if (filled_ <= j) std::rethrow_exception(error_);
  } else {
    fill(j);
  }
  ++given_;
  const std::size_t at = j * block_;
  return {buf_[j % 2].data(), first_ + at, std::min(block_, n_ - at)};
}

}  // namespace radar
