#include <catch2/catch.hpp>

#include <fstream>
#include <string>

#include "libradar/base/errors.h"
#include "libradar/files/campaign_table.h"
#include "tests/support.h"

using namespace radar;

namespace {

const std::string kHead =
    "run,source,h_m,impact_speed_mps,impact_speed_sigma_mps,z_max_m,z_max_sigma_m,H_m,gamma_kg_per_m,gamma_sigma,"
    "kappa_n_per_m,kappa_sigma,status,trajectory_csv\n";
const std::string kRow = "\"a.h5\",radar,0.2,1.98,0.0004,0.041,0.0003,0.241,0.0102,0.0004,3.1,0.2,\"ok\",\"a-model.csv\"\n";

std::string table(const test::TempDir& d, const std::string& rows) {
  const std::string p = d.file("campaign.csv");
  std::ofstream(p, std::ios::binary) << kHead << rows;
  return p;
}

// The read fails with one DataError naming the file, the line and what is wrong.
void expect_error(const std::string& path, const std::string& where, const std::string& what) {
  try {
    read_campaign_table(path);
    FAIL("no DataError for " << path);
  } catch (const DataError& e) {
    CHECK(e.source() == path);
    CHECK_THAT(e.what(), Catch::Contains(where) && Catch::Contains(what));
  }
}

}  // namespace

TEST_CASE("CampaignTable: a table with CRLF lines, a DEM row and blank lines reads as written") {
  test::TempDir d("radar-test-campaign-table");
  std::string rows = kRow + "\n\"b.h5\",dem,0,0,0,0,0,0,0,0,0,0,\"failed: b.h5: no impact\",\"\"\n";
  for (std::size_t i = 0; (i = rows.find('\n', i)) != std::string::npos; i += 2) rows.replace(i, 1, "\r\n");
  const auto back = read_campaign_table(table(d, rows));
  REQUIRE(back.size() == 2);
  CHECK(back[0].impact_speed_mps == 1.98);  // the same decimal text, the same double
  CHECK(back[0].trajectory_csv == "a-model.csv");
  CHECK(back[1].source == "dem");
  CHECK(back[1].status == "failed: b.h5: no impact");
}

TEST_CASE("CampaignTable: non-finite or negative-sigma numbers, open quotes, unknown sources and statuses are refused") {
  test::TempDir d("radar-test-campaign-table");
  auto with = [&](const std::string& from, const std::string& to) {
    std::string r = kRow;
    r.replace(r.find(from), from.size(), to);
    return table(d, kRow + r);  // the bad row second: the line named is 3
  };
  // std::stod took all three of these as numbers (nan, inf, a sigma below zero).
  expect_error(with("1.98", "nan"), "line 3 column 4", "'nan' is not a finite number");
  expect_error(with("0.241", "inf"), "line 3 column 8", "not a finite number");
  expect_error(with("0.0003", "-0.0003"), "line 3 column 7", "sigma -0.0003 is negative");
  expect_error(with("1.98", "1,98"), "line 3", "15 fields, expected 14");
  // An open quote took the rest of the line into one field: the row was short, or silently merged.
  expect_error(with("\"ok\"", "\"ok"), "line 3 column 13", "a quote is not closed");
  // The source is written unquoted: a text with a comma in it would not read back.
  expect_error(with("radar", "\"ra,dar\""), "line 3 column 2", "source 'ra,dar' is not radar, dem or csv");
  expect_error(with("\"ok\"", "\"fine\""), "line 3 column 13", "status 'fine' is neither ok nor failed");
}
