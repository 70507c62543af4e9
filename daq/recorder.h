#pragma once
// `radar record`: a client of `radar serve` that writes what it receives as radar-iq v1
// recordings (HDF5 SWMR: readable while they grow and after a crash, up to the last flush),
// checking every block's sequence and index and writing any gap into the file.
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/iq/motion_trigger.h"

namespace radar::daq {

struct RecorderOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 5500;         // [1, 65535]
  std::string token;                  // the server's, if it has one: reading lossless needs it
  std::string output;                 // FILE.h5; with the trigger FILE-001.h5, FILE-002.h5, ...
  double seconds = 0;                 // [0, 1e6] s: samples to record (trigger: how long to listen); 0 = until stopped
  bool force = false;                 // overwrite existing files
  double flush_interval_s = 0.25;     // (0, 0.5] s: what a crash can lose at most
  double reconnect_s = 10;            // [0, 3600] s: how long to keep trying when the connection is lost
  bool trigger = false;               // one file per motion event instead of one file
  double pre_trigger_s = 0.2;         // [0, 10] s kept before the motion starts
  MotionTriggerOptions motion;        // when a motion event starts and ends
  std::string command_line;           // provenance
  void validate() const;              // ConfigError naming the bad field
};

// The recording could not be written (disk full, quota, file size limit, I/O error): the
// file keeps what was flushed before, with recording_complete = 0. `radar record` exits 3.
class RecordingWriteError : public ProcessingError {
 public:
  using ProcessingError::ProcessingError;
};

struct RecorderSummary {
  std::vector<std::string> files;     // complete recordings written
  std::uint64_t samples = 0;          // written, gaps' zeros included
  std::uint64_t gaps = 0, missing_samples = 0, reconnections = 0, malformed_frames = 0;
  // Blocks whose sequence number was not the one expected although their samples followed on:
  // a block lost or repeated that the indices alone do not show.
  std::uint64_t sequence_errors = 0;
  bool stopped = false;               // by stop() (a signal), not by the end of the stream or of `seconds`
  bool source_failed = false;         // the server's end said its source failed: the file is marked incomplete
  std::string end_reason;
  bool lost_samples() const { return gaps > 0 || sequence_errors > 0 || source_failed; }
};

class Recorder {
 public:
  explicit Recorder(const RecorderOptions& opt);
  // Connects, records, returns when done. `log` gets one line per event worth telling
  // (gaps, drops, files, reconnections). DataError when the server cannot be reached.
  RecorderSummary run(const std::function<void(const std::string&)>& log);
  void stop() { stop_ = true; }

 private:
  RecorderOptions opt_;
  std::atomic<bool> stop_{false};
};

// FILE.h5 -> FILE-007.h5: the name of the n-th triggered recording.
std::string numbered_output(const std::string& output, std::size_t n);
// Before a triggered recording listens: its directory is writable and, unless `force`, no
// FILE-NNN.h5 exists yet (DataError naming it).
void check_numbered_outputs(const std::string& output, bool force);

}  // namespace radar::daq
