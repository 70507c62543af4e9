#include "apps/campaign_runner.h"

#include <fmt/format.h>

#include <atomic>
#include <mutex>
#include <thread>

#include "apps/progress.h"
#include "libradar/recording/hdf5_io.h"

namespace radar::app {

std::vector<CampaignRow> run_parallel(std::size_t count, int jobs, const std::function<CampaignRow(std::size_t)>& job,
                                      bool progress) {
  h5::open_library();
  std::vector<CampaignRow> rows(count);
  const unsigned workers =
      unsigned(std::max<std::size_t>(1, std::min<std::size_t>(count, jobs > 0 ? unsigned(jobs) : std::thread::hardware_concurrency())));
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex print;
  Progress bar("radar analyze campaign", progress);
  auto work = [&] {
    for (std::size_t i; (i = next++) < count;) {
      rows[i] = job(i);
      const std::size_t d = ++done;
      const std::lock_guard<std::mutex> lock(print);
      if (!rows[i].ok()) {  // a failure is a line of its own, in a terminal or not
        bar.done();
        fmt::print(stderr, "radar: {}: {}\n", rows[i].run, rows[i].status);
      }
      bar.update(double(d) / double(count), fmt::format("{}/{} {}", d, count, rows[i].run));
    }
  };
  std::vector<std::thread> pool;
  for (unsigned w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return rows;
}

}  // namespace radar::app
