#pragma once
// Runs a campaign's runs side by side (`radar analyze campaign`) on the toolkit's thread pool
// (process/thread_pool.h), a progress line on stderr, every run's fault kept in its row.
#include <functional>
#include <string>
#include <vector>

#include "libradar/process/campaign.h"

namespace radar::app {

// job(i) makes row i; jobs <= 0 = all cores. The rows come back in the inputs' order.
std::vector<CampaignRow> run_parallel(std::size_t count, int jobs, const std::function<CampaignRow(std::size_t)>& job,
                                      bool progress);

}  // namespace radar::app
