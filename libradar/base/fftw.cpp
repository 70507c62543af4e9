#include "libradar/base/fftw.h"

namespace radar {

std::unique_lock<std::mutex> fftw_planner_lock() {
  static std::mutex planner;
  return std::unique_lock<std::mutex>(planner);
}

}  // namespace radar
