#pragma once
// Offline reprocessing: recording in, trajectory and impact out (DESIGN.md §4):
//   pass 1: block means -> motion detection -> IQ fit per receiver
//   pass 2: full rate: IQ correction -> phase tracking -> absolute paths
//   then:   path smoothing -> locate per sample -> velocity -> impact fit.
#include <string>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/process/options.h"

namespace radar {

// Throws DataError for bad input, ProcessingError when the data cannot be processed.
ProcessResult process_recording(const std::string& path, const ProcessOptions& opt);

}  // namespace radar
