// The campaign table reader (`radar analyze campaign --merge TABLE.csv`, docs/analysis.md) on
// untrusted text: the whole input is the file. A table read has rows of a known source and
// status with finite numbers and sigmas >= 0, and writes back (write_campaign_table) to a
// table that reads as the same rows: the texts exactly, the numbers to the writer's digits.
// Anything else is a DataError naming the file.
#include <cmath>
#include <fstream>

#include "libradar/base/errors.h"
#include "libradar/files/campaign_table.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;

namespace {

std::vector<double> numbers(const CampaignRow& r) {
  return {r.h_m,     r.impact_speed_mps, r.impact_speed_sigma_mps, r.z_max_m,     r.z_max_sigma_m,
          r.H_m,     r.gamma_kg_per_m,   r.gamma_sigma,            r.kappa_n_per_m, r.kappa_sigma};
}

// The writer keeps 9 significant digits of a value and 3 of a sigma: a relative difference
// of at most half a unit in the last digit kept, 5e-9 or 5e-3.
bool near(double a, double b, bool sigma) {
  const double rel = sigma ? 5e-3 : 5e-9;
  return a == b || std::abs(a - b) <= rel * std::max(std::abs(a), std::abs(b));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = fuzz::scratch_path("campaign.csv"), back = fuzz::scratch_path("campaign-back.csv");
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  std::vector<CampaignRow> rows;
  try {
    rows = read_campaign_table(path);
  } catch (const DataError& e) {
    FUZZ_CHECK(std::string(e.what()).rfind(path, 0) == 0, "the error names the file");
    return fuzz::note(e), 0;
  }
  for (const CampaignRow& r : rows) {
    FUZZ_CHECK(r.source == "radar" || r.source == "dem" || r.source == "csv", "source");
    FUZZ_CHECK(r.ok() || r.status.rfind("failed", 0) == 0, "status");
    const std::vector<double> v = numbers(r);
    for (std::size_t j = 0; j < v.size(); ++j) {
      FUZZ_CHECK(std::isfinite(v[j]), "a number read is not finite");
      if (j == 2 || j == 4 || j == 7 || j == 9) FUZZ_CHECK(v[j] >= 0, "a sigma is negative");
    }
  }
  write_campaign_table(back, rows, true);
  std::vector<CampaignRow> again;
  try {
    again = read_campaign_table(back);
  } catch (const DataError& e) {
    FUZZ_CHECK(false, std::string("the table written does not read back: ") + e.what());
  }
  FUZZ_CHECK(again.size() == rows.size(), "rows written and read back");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const CampaignRow &a = rows[i], &b = again[i];
    FUZZ_CHECK(a.run == b.run && a.source == b.source && a.status == b.status && a.trajectory_csv == b.trajectory_csv,
               "texts read back");
    const std::vector<double> x = numbers(a), y = numbers(b);
    for (std::size_t j = 0; j < x.size(); ++j)
      FUZZ_CHECK(near(x[j], y[j], j == 2 || j == 4 || j == 7 || j == 9), "number " + std::to_string(j) + " read back");
  }
  return 0;
}
