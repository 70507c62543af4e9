#pragma once
// Reads a recording in consecutive blocks, optionally one block ahead in a second thread, so
// that the file's reading and decoding overlap the processing of the previous block. The
// blocks, their contents and their order are the same either way: results do not depend on
// the thread. Only the reading thread calls the HDF5 library, one call at a time.
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "libradar/recording/recording.h"

namespace radar {

class BlockReader {
 public:
  // Samples [first, first + count) in blocks of `block` samples (the last may be shorter).
  // ahead: read the next block in a thread of its own while the caller works on this one.
  BlockReader(RecordingReader& rd, std::size_t first, std::size_t count, std::size_t block, bool ahead);
  ~BlockReader();
  BlockReader(const BlockReader&) = delete;
  BlockReader& operator=(const BlockReader&) = delete;

  struct Block {
    const double* data = nullptr;  // [count * R * 2], as RecordingReader::read
    std::size_t first = 0, count = 0;  // samples [first, first + count) of the recording
  };
  // The next block (count 0 after the last); valid until the next call. Rethrows what reading
  // it threw (DataError naming the file and offset).
  Block next();

 private:
  RecordingReader& rd_;
  std::size_t first_, n_, block_, values_, blocks_;
  std::vector<double> buf_[2];  // block j in buf_[j % 2]
  std::size_t given_ = 0;       // blocks handed to the caller
  // Shared with the thread: blocks read, and blocks the caller has finished with.
  std::thread thread_;
  std::mutex m_;
  std::condition_variable cv_;
  std::size_t filled_ = 0, released_ = 0, failed_ = 0;  // failed_: the block whose reading threw
  bool stop_ = false;
  std::exception_ptr error_;
  void fill(std::size_t j);
  void run();
};

}  // namespace radar
