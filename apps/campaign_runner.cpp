#include "apps/campaign_runner.h"

#include <fmt/format.h>

#include <atomic>
#include <mutex>
#include <thread>

#include "libradar/hdf5_io.h"

namespace radar::app {

std::vector<CampaignRow> run_parallel(std::size_t count, int jobs, const std::function<CampaignRow(std::size_t)>& job,
                                      bool progress) {
  h5::open_library();
  std::vector<CampaignRow> rows(count);
  const unsigned workers =
      unsigned(std::max<std::size_t>(1, std::min<std::size_t>(count, jobs > 0 ? unsigned(jobs) : std::thread::hardware_concurrency())));
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex print;
  auto work = [&] {
    for (std::size_t i; (i = next++) < count;) {
      rows[i] = job(i);
      const std::size_t d = ++done;
      const std::lock_guard<std::mutex> lock(print);
      if (!progress) {  // quiet: the failures alone, one line each
        if (!rows[i].ok()) fmt::print(stderr, "radar: {}: {}\n", rows[i].run, rows[i].status);
        continue;
      }
      const int width = 30, filled = int(width * d / count);
      fmt::print(stderr, "\r[{}{}] {}/{} {}: {}\x1b[K", std::string(std::size_t(filled), '#'),
                 std::string(std::size_t(width - filled), '.'), d, count, rows[i].run,
                 rows[i].ok() ? (rows[i].reused ? "done before" : "ok") : rows[i].status);
      if (!rows[i].ok() || d == count) fmt::print(stderr, "\n");
    }
  };
  std::vector<std::thread> pool;
  for (unsigned w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return rows;
}

}  // namespace radar::app
