#include "apps/campaign_runner.h"

#include <fmt/format.h>

#include "apps/progress.h"
#include "libradar/process/thread_pool.h"
#include "libradar/recording/hdf5_io.h"

namespace radar::app {

std::vector<CampaignRow> run_parallel(std::size_t count, int jobs, const std::function<CampaignRow(std::size_t)>& job,
                                      bool progress) {
  h5::open_library();
  std::vector<CampaignRow> rows(count);
  std::size_t done = 0;
  Progress bar("radar analyze campaign", progress);
  parallel_for(
      count, jobs > 0 ? unsigned(jobs) : 0, [&](std::size_t i) { rows[i] = job(i); },
      [&](std::size_t i) {
        if (!rows[i].ok()) {  // a failure is a line of its own, in a terminal or not
          bar.done();
          fmt::print(stderr, "radar: {}: {}\n", rows[i].run, rows[i].status);
        }
        ++done;
        bar.update(double(done) / double(count), fmt::format("{}/{} {}", done, count, rows[i].run));
      });
  return rows;
}

}  // namespace radar::app
