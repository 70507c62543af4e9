#pragma once
// A radar-iq recording written while it is acquired (`radar record`): readable while it grows
// and after the writer is killed, up to the last flush() (HDF5 SWMR; docs/format.md).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "libradar/recording/recording.h"

namespace radar {

class LiveRecordingWriter {
 public:
  // Creates `path` itself, not a temporary, so that a crash leaves a readable file there. Set
  // info.stream_first_index to the stream index of the first sample to come (construct the
  // writer on the first block). The file is created with recording_complete = 0 and an empty
  // /gaps, then switched to SWMR writing, after which no object or attribute can be added.
  // ConfigError for a bad info; DataError if `path` exists and !overwrite (check_output_path
  // in atomic_file.h checks the same before any data flows) or cannot be written.
  LiveRecordingWriter(const std::string& path, const RecordingInfo& info, const Provenance& prov,
                      bool overwrite = false);
  // Without finish(): closes the file as an interrupted recording (recording_complete = 0),
  // which keeps everything appended. Never deletes it: recorded data is never lost. After a
  // failed append or flush (disk full) the file is not closed but abandoned as its last
  // flush left it, and the HDF5 library must then not run its exit handler (std::_Exit):
  // its attempt to close the file would crash.
  ~LiveRecordingWriter();
  LiveRecordingWriter(const LiveRecordingWriter&) = delete;
  LiveRecordingWriter& operator=(const LiveRecordingWriter&) = delete;

  // `count` samples [count, R, 2] already in the file's type, little-endian (int16 counts or
  // float32 volts, as a daq::Block holds them): stored bit for bit.
  void append_raw(const void* samples, std::size_t count);
  // Volts laid out as RecordingReader::read, converted as RecordingWriter::append does.
  void append_volts(const double* volts, std::size_t count);
  // `count` zero samples: what fills a gap.
  void append_zeros(std::size_t count);
  // Records that file samples [file_index, file_index + missing) never arrived; the caller
  // writes them as zeros (append_zeros) so that every sample keeps its stream position.
  // Gaps come in order and do not overlap; missing >= 1 (std::invalid_argument otherwise).
  void add_gap(std::uint64_t file_index, std::uint64_t missing);
  // Makes everything appended so far visible to readers and safe from a crash of this
  // process (not from a power cut: no fsync, which would cost far more at every flush).
  void flush();
  std::size_t samples_written() const;
  const std::string& path() const;
  // Flushes, closes, marks the file recording_complete = 1 and syncs it to disk. Appending
  // afterwards throws std::logic_error; a second finish() does nothing. With a reason (the
  // source failed) the file is closed the same way but stays recording_complete = 0, the
  // reason in its incomplete_reason attribute.
  void finish(const std::string& incomplete_reason = "");

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace radar
