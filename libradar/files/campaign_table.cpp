#include "libradar/files/campaign_table.h"

#include <fmt/format.h>

#include <fstream>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/base/text_lines.h"

namespace radar {
namespace {

const char* const kColumns =
    "run,source,h_m,impact_speed_mps,impact_speed_sigma_mps,z_max_m,z_max_sigma_m,H_m,gamma_kg_per_m,gamma_sigma,"
    "kappa_n_per_m,kappa_sigma,status,trajectory_csv";
constexpr std::size_t kFields = 14;
// A source is written unquoted: one of these, never a text that could hold the delimiter.
const char* const kSources[] = {"radar", "dem", "csv"};

std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// One CSV line's fields, "..." quoting with "" inside. A quote left open would swallow the
// rest of the line into one field: an error, not a silently shorter row.
std::vector<std::string> fields_of(std::string_view line, const std::string& path, std::size_t n) {
  std::vector<std::string> f(1);
  bool in_quotes = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (in_quotes && c == '"' && i + 1 < line.size() && line[i + 1] == '"') f.back() += '"', ++i;
    else if (c == '"') in_quotes = !in_quotes;
    else if (c == ',' && !in_quotes) f.emplace_back();
    else if (c != '\r') f.back() += c;
  }
  if (in_quotes) throw DataError(path, fmt::format("line {} column {}: a quote is not closed", n, f.size()));
  return f;
}

bool known_source(const std::string& s) {
  for (const char* k : kSources)
    if (s == k) return true;
  return false;
}

}  // namespace

void write_campaign_table(const std::string& path, const std::vector<CampaignRow>& rows, bool overwrite) {
  AtomicFile file(path, overwrite);
  {
    std::ofstream out(file.temp_path());
    out << kColumns << "\n";
    for (const CampaignRow& r : rows)
      out << fmt::format("{},{},{:.9g},{:.9g},{:.3g},{:.9g},{:.3g},{:.9g},{:.9g},{:.3g},{:.9g},{:.3g},{},{}\n",
                         quoted(r.run), r.source, r.h_m, r.impact_speed_mps, r.impact_speed_sigma_mps, r.z_max_m,
                         r.z_max_sigma_m, r.H_m, r.gamma_kg_per_m, r.gamma_sigma, r.kappa_n_per_m, r.kappa_sigma,
                         quoted(r.status), quoted(r.trajectory_csv));
    if (!out.flush()) throw DataError(path, "cannot write");
  }
  file.commit();
}

std::vector<CampaignRow> read_campaign_table(const std::string& path) {
  LineReader lines(path);
  std::string_view line;
  if (!lines.next(line) || without_bom(line) != kColumns)
    throw DataError(path, std::string("line 1: not a campaign table (expected the header ") + kColumns + ")");
  std::vector<CampaignRow> rows;
  while (lines.next(line)) {
    const std::size_t n = lines.line_number();
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    const std::vector<std::string> f = fields_of(line, path, n);
    if (f.size() != kFields) throw DataError(path, fmt::format("line {}: {} fields, expected {}", n, f.size(), kFields));
    CampaignRow r;
    r.run = f[0], r.source = f[1], r.status = f[12], r.trajectory_csv = f[13];
    if (!known_source(r.source))
      throw DataError(path, fmt::format("line {} column 2: source '{}' is not radar, dem or csv", n, shown(r.source)));
    if (r.status != "ok" && r.status.rfind("failed", 0) != 0)
      throw DataError(path, fmt::format("line {} column 13: status '{}' is neither ok nor failed: ...", n, shown(r.status)));
    double* numbers[] = {&r.h_m,     &r.impact_speed_mps, &r.impact_speed_sigma_mps, &r.z_max_m,
                         &r.z_max_sigma_m, &r.H_m,        &r.gamma_kg_per_m,         &r.gamma_sigma,
                         &r.kappa_n_per_m, &r.kappa_sigma};
    for (std::size_t j = 0; j < 10; ++j) {
      // Columns 5, 7, 10, 12 (j = 2, 4, 7, 9) are sigmas: never negative.
      const bool sigma = j == 2 || j == 4 || j == 7 || j == 9;
      if (!parse_double(trim(f[2 + j]), *numbers[j]))
        throw DataError(path, fmt::format("line {} column {}: '{}' is not a finite number", n, 3 + j, shown(f[2 + j])));
      if (sigma && !(*numbers[j] >= 0))
        throw DataError(path, fmt::format("line {} column {}: sigma {} is negative", n, 3 + j, f[2 + j]));
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace radar
