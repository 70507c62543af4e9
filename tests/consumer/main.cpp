// Processes a recording with the installed library and prints what `radar process` prints of
// the impact; names the versions of the library's parts it was linked with.
// Usage: consumer RECORDING.h5
#include <cstdio>
#include <exception>

#include "calibration/calibrate.h"
#include "daq/protocol.h"
#include "libradar/base/version.h"
#include "libradar/process/option_table.h"
#include "libradar/process/pipeline.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer RECORDING.h5\n");
    return 2;
  }
  try {
    radar::GivenOptions given;
    given.values = {{"mode", "accurate"}};
    const radar::ProcessResult r = radar::process_recording(argv[1], radar::make_process_options(given, radar::OptionSpelling::CommandLine));
    std::printf("radar %s: impact speed %.5f m/s +- %.2g m/s\n", radar::toolkit_version_with_commit().c_str(),
                r.impact.speed_mps, r.impact.speed_sigma_mps);
    radar::calib::CalibrationOptions calibration;  // the calibration and acquisition libraries link
    calibration.validate();
    std::printf("stream frames begin with a %s frame\n", radar::daq::protocol::name(radar::daq::protocol::FrameType::Hello));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
