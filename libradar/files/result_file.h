#pragma once
// Writing and reading the result file of `radar process` (docs/format.md).
#include <cstdint>
#include <string>

#include "libradar/base/process_result.h"
#include "libradar/recording/recording.h"

namespace radar {

// What identifies a result's input (docs/format.md, `input_fnv1a64_ends`): its size and a
// 64-bit FNV-1a hash of its first and last MiB (all of it under 2 MiB). Also the campaign's
// identity of a run (apps/campaign_runner.h). DataError naming the file when it cannot be read.
struct InputFingerprint {
  std::uintmax_t size_bytes = 0;
  std::string fnv1a64_ends;  // 16 hex digits
};
InputFingerprint input_fingerprint(const std::string& path);

// Writes atomically (AtomicFile); refuses to write over `input_path`. When `input_path` is a
// file, its fingerprint is stored beside its name (provenance).
void write_result(const std::string& path, const ProcessResult& result, const Provenance& prov,
                  const std::string& input_path, bool overwrite);
ProcessResult read_result(const std::string& path);  // DataError naming file and object
// A result's IQ corrections (`--iq-from`: the online tracker's first drop reuses them);
// DataError when it holds none.
std::vector<ReceiverCorrection> read_iq_corrections(const std::string& path);

// CSV with a header row: time_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,path0_m,...
void write_trajectory_csv(const std::string& path, const ProcessResult& result,
                          const std::string& input_path, bool overwrite);

}  // namespace radar
