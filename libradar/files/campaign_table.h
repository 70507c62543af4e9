#pragma once
// The campaign's table (`radar analyze campaign`, docs/analysis.md): one row per run, written
// by a campaign and read back by a later one's --merge (a job array's tables joined).
#include <string>
#include <vector>

namespace radar {

struct CampaignRow {
  std::string run;                 // the input file
  std::string source = "radar";    // "radar" (a recording or its result), "dem" (a radar dem run's result) or "csv" (a trajectory)
  std::string status = "ok";       // "ok", or "failed: <message>"
  double h_m = 0;                  // fall height: release to first contact
  double impact_speed_mps = 0, impact_speed_sigma_mps = 0;
  double z_max_m = 0, z_max_sigma_m = 0;
  double H_m = 0;                  // h + z_max
  double gamma_kg_per_m = 0, gamma_sigma = 0, kappa_n_per_m = 0, kappa_sigma = 0;
  std::string trajectory_csv;      // the per-run model CSV beside the table (t_s after contact, z_m, v_mps, z_model_m, v_model_mps)
  bool reused = false;             // read from an earlier campaign's result, not redone
  bool ok() const { return status == "ok"; }
};

// Written atomically; the sigmas with 3 significant digits, the values with 9.
void write_campaign_table(const std::string& path, const std::vector<CampaignRow>& rows, bool overwrite);
// Read back for --merge: the header as written, 14 fields a row ("..." quoting, "" inside),
// a known source (radar, dem, csv), a status "ok" or "failed...", finite numbers read
// locale-free, sigmas >= 0. Anything else is a DataError naming the file and line.
std::vector<CampaignRow> read_campaign_table(const std::string& path);

}  // namespace radar
