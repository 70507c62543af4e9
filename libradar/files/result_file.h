#pragma once
// Writing and reading the result file of `radar process` (docs/format.md).
#include <string>

#include "libradar/base/process_result.h"
#include "libradar/recording/recording.h"

namespace radar {

// Writes atomically (AtomicFile); refuses to write over `input_path`.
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
