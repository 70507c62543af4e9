#pragma once
// The toolkit's one pool of threads (docs/architecture.md: threads live in process/ only): the
// receivers' IQ fits side by side, a campaign's runs, the benchmark's all-cores run.
#include <cstddef>
#include <functional>

namespace radar {

// Runs job(0) ... job(n - 1), each once, on up to `threads` threads (0 = all cores), the
// indices taken in order as threads come free so that uneven jobs balance. Returns when all
// are done; rethrows the lowest index's exception, as a loop would have thrown it. done(i),
// if given, is called after job i, one call at a time, in the order the jobs finish (for a
// progress display).
void parallel_for(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& job,
                  const std::function<void(std::size_t)>& done = {});

unsigned hardware_threads();  // at least 1

}  // namespace radar
