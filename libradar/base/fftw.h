#pragma once
// FFTW's planner is global state and not thread-safe (FFTW manual, "Thread safety"): every
// FFT stage (IqDecimator, DopplerAnalyzer, the smoother's FFT path) makes and destroys its
// plans under this one lock; executing a plan needs none. The toolkit's only global state
// (docs/architecture.md).
#include <mutex>

namespace radar {

std::unique_lock<std::mutex> fftw_planner_lock();

}  // namespace radar
