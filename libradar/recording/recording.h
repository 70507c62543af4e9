#pragma once
// The radar-iq v1 recording (docs/format.md): reading in bounded chunks and writing.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "libradar/base/scene.h"
#include "libradar/recording/non_finite.h"
#include "libradar/recording/setup.h"

namespace radar {

// Who wrote a file and how: stored as attributes by every writer (DESIGN.md §5).
struct Provenance {
  std::string toolkit_version;  // filled by current()
  std::string command_line;     // as typed, arguments joined by spaces
  std::string options_json;     // effective options, JSON; may be empty
  static Provenance current(const std::string& command_line, const std::string& options_json = "");
};

// Samples that never arrived (/gaps): they keep their stream position and read as zeros.
struct RecordingGap {
  std::uint64_t file_index = 0;  // file sample index of the first missing sample
  std::uint64_t missing = 0;     // how many are missing, >= 1
  bool operator==(const RecordingGap& o) const { return file_index == o.file_index && missing == o.missing; }
};

// A recording is its set-up (rates, carrier, sample type, geometry, scene, description) and
// what this run adds: when it started, how many samples, the int16 scale, the file's layout.
struct RecordingInfo : Setup {
  RecordingInfo() = default;
  explicit RecordingInfo(const Setup& setup) : Setup(setup) {}

  std::string start_time;               // ISO 8601
  std::size_t num_samples = 0;          // N
  double scale = 1.0;                   // volts per count (int16 only)
  std::size_t chunk_samples = 4096;     // HDF5 chunk length along N (writer) / as found (reader)
  std::string writer_version, writer_command_line;  // provenance found in the file, if any
  bool has_truth = false;
  // Written by LiveRecordingWriter (radar record); absent from other files, read as below.
  std::uint64_t stream_first_index = 0;  // stream index of file sample 0 (both writers store it if set)
  bool complete = true;                  // reader: false when recording_complete = 0 (interrupted)
  std::string incomplete_reason;         // reader: why a recording that was closed is incomplete (its source failed)
  std::vector<RecordingGap> gaps;        // reader: /gaps in file order; ignored by the writers

  double duration_s() const { return num_samples / sample_rate_hz; }
  std::uint64_t missing_samples() const;  // in all gaps
  // ConfigError naming the bad field, the set-up's under the attributes' names ("sample_rate_hz").
  void validate() const;
};

// What the simulator knows; optional group /truth, never read by processing.
struct Truth {
  std::vector<double> time_s;            // [M]
  std::vector<Vec3> position_m;          // [M]
  std::vector<Vec3> velocity_mps;        // [M]
  std::vector<double> path_m;            // [M * R], row-major (sample, receiver)
  double release_time_s = 0, contact_time_s = -1, stop_time_s = -1;
  double impact_speed_mps = 0, z_max_m = 0;
  double gamma_kg_per_m = 0, kappa_n_per_m = 0;
  std::vector<double> gain, skew_rad, dc_i_v, dc_q_v, amplitude_v, snr_db, phase0_rad;  // [R]; may be empty
  // The antennas the signal followed, which a calibration set's /geometry (nominal) is not;
  // nullopt in files written before it was stored.
  std::optional<Geometry> geometry;
};

class RecordingReader {
 public:
  // Opens and validates the layout; throws DataError naming the file and the object.
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const RecordingInfo& info() const;
  const std::string& path() const;
  // Samples [first, first + count) in volts: out[(n * R + k) * 2 + c], c = 0 for I, 1 for Q.
  // Memory use is bounded by the buffers given: callers stream in blocks.
  void read(std::size_t first, std::size_t count, double* out);
  // From now on read() bridges runs of at most max_run non-finite samples and refuses longer
  // ones (non_finite.h); max_run = 0 refuses any. Without this call they are read as stored.
  void bridge_non_finite_runs(std::size_t max_run);
  const std::set<BridgedRun>& bridged() const;  // the runs bridged so far, each once
  Truth read_truth();  // DataError when the file has none

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  void read_stored(std::size_t first, std::size_t count, double* out);
};

class RecordingWriter {
 public:
  // Writes into a temporary file beside `path`; commit() renames it into place. A writer
  // destroyed without commit() removes the temporary: no partial file looks complete.
  // Throws DataError if `path` exists and !overwrite.
  RecordingWriter(const std::string& path, const RecordingInfo& info, const Provenance& prov,
                  bool overwrite = false);
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // Appends `count` samples laid out as in RecordingReader::read (volts). Int16 recordings
  // store round(v / scale), saturated to the int16 range.
  void append(const double* volts, std::size_t count);
  void write_truth(const Truth& truth);
  void commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace radar
