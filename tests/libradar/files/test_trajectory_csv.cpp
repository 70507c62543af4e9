#include <catch2/catch.hpp>

#include <fstream>
#include <string>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/files/trajectory_csv.h"
#include "tests/support.h"

using namespace radar;

namespace {

std::string write(const test::TempDir& d, const std::string& name, const std::string& text) {
  const std::string p = d.file(name);
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// The read fails with a DataError whose message names the file and every needle.
void expect_data_error(const std::string& path, const std::vector<std::string>& needles,
                       const TrajectoryCsvOptions& opt = {}) {
  try {
    read_trajectory_csv(path, opt);
    FAIL("no DataError for " << path);
  } catch (const DataError& e) {
    const std::string m = e.what();
    CHECK(e.source() == path);
    for (const auto& n : needles) CHECK_THAT(m, Catch::Contains(n));
  }
}

}  // namespace

TEST_CASE("TrajectoryCsv: time_s,depth_m is read as written") {
  test::TempDir d;
  const IntruderTrajectory t = read_trajectory_csv(write(d, "a.csv", "time_s,depth_m\n0,0\n0.001,0.002\n0.002,0.0035\n"));
  CHECK(t.time_s == std::vector<double>{0, 0.001, 0.002});
  CHECK(t.depth_m == std::vector<double>{0, 0.002, 0.0035});
  CHECK(t.contact_index == 0);
  CHECK(t.x_m.empty());
  CHECK(t.z_m.empty());
  CHECK(t.speed_down_mps.empty());
  REQUIRE(t.columns.size() == 2);
  CHECK_THAT(t.columns[0], Catch::Contains("time"));
}

TEST_CASE("TrajectoryCsv: bracketed milliseconds and millimetres are converted to SI") {
  test::TempDir d;
  // Blanks around fields and brackets, a CRLF file, a UTF-8 byte-order mark, quotes.
  const std::string text = "\xEF\xBB\xBF\"t [ms]\" ,  depth [mm]\r\n0, -1.5\r\n0.5, 0.5\r\n1.0 , 2.0\r\n";
  const IntruderTrajectory t = read_trajectory_csv(write(d, "b.csv", text));
  REQUIRE(t.size() == 3);
  // ms -> s and mm -> m are exact decimal scalings: equal to 1 ulp, Approx's default is ample.
  CHECK(t.time_s[1] == Approx(0.5e-3));
  CHECK(t.time_s[2] == Approx(1.0e-3));
  CHECK(t.depth_m[0] == Approx(-1.5e-3));
  CHECK(t.depth_m[2] == Approx(2.0e-3));
  CHECK(t.contact_index == 1);  // the first sample at or below contact
}

TEST_CASE("TrajectoryCsv: heights become depths below the caller's contact z") {
  test::TempDir d;
  const std::string p = write(d, "c.csv", "time_s,x_m,y_m,z_m\n0,0.001,0,0.100\n0.01,0.001,0,0.060\n0.02,0.002,0.001,0.050\n");
  TrajectoryCsvOptions o;
  o.contact_z_m = 0.055;
  const IntruderTrajectory t = read_trajectory_csv(p, o);
  REQUIRE(t.size() == 3);
  // 0.055 - z in double: rounding at 1e-17 m.
  CHECK(t.depth_m[0] == Approx(-0.045).margin(1e-15));
  CHECK(t.depth_m[2] == Approx(0.005).margin(1e-15));
  CHECK(t.z_m[1] == 0.060);
  CHECK(t.x_m == std::vector<double>{0.001, 0.001, 0.002});
  CHECK(t.y_m[2] == 0.001);
  CHECK(t.contact_index == 2);
  // Without the contact z the heights cannot become depths: a configuration error naming it.
  CHECK_THROWS_AS(read_trajectory_csv(p), ConfigError);
  CHECK_THROWS_WITH(read_trajectory_csv(p), Catch::Contains("trajectory_csv.contact_z_m") && Catch::Contains("z_m"));
  o.contact_z_m = 1e3;
  CHECK_THROWS_WITH(read_trajectory_csv(p, o), Catch::Contains("trajectory_csv.contact_z_m"));
}

TEST_CASE("TrajectoryCsv: vz is up positive, v downward, both in m/s or mm/s") {
  test::TempDir d;
  const IntruderTrajectory a =
      read_trajectory_csv(write(d, "vz.csv", "time [s];depth [m];vz [mm/s]\n0;0;-2000\n0.001;0.002;-1500\n"));
  CHECK(a.speed_down_mps[0] == Approx(2.0));  // mm/s exact scaling, sign flipped
  CHECK(a.speed_down_mps[1] == Approx(1.5));
  const IntruderTrajectory b = read_trajectory_csv(write(d, "v.csv", "time_s\tdepth_mm\tv_mps\n0\t0\t2\n1\t3\t1\n"));
  CHECK(b.speed_down_mps == std::vector<double>{2, 1});
  CHECK(b.depth_m[1] == Approx(3e-3));
  const IntruderTrajectory c = read_trajectory_csv(write(d, "s.csv", "T_ms,Penetration (mm),Speed (m/s)\n0,0,2\n1,1,1\n"));
  CHECK(c.time_s[1] == Approx(1e-3));  // names are case-insensitive, units exact
  CHECK(c.speed_down_mps[0] == 2);
}

TEST_CASE("TrajectoryCsv: other columns, comments and blank lines are passed over") {
  test::TempDir d;
  const std::string text =
      "# DEM output, run 12\n\n# columns below\ntime_s,particle_id,depth_m,force_N,z_model_m\n"
      "0,7,0,0.1,0\n# a comment between rows\n\n0.001,7,0.001,0.2,0\n";
  const IntruderTrajectory t = read_trajectory_csv(write(d, "d.csv", text));
  CHECK(t.size() == 2);
  CHECK(t.depth_m[1] == 0.001);
  REQUIRE(t.columns.size() == 5);
  CHECK_THAT(t.columns[1], Catch::Contains("ignored"));
  CHECK_THAT(t.columns[4], Catch::Contains("ignored"));  // z_model is not z
  // The line numbers of errors count every line of the file, comments included.
  expect_data_error(write(d, "e.csv", "# c\n\ntime_s,depth_m\n0,0\n# c\n0.001,x\n"), {"line 6, column 2 'depth_m'"});
}

TEST_CASE("TrajectoryCsv: every bad input names the line and the column") {
  test::TempDir d;
  expect_data_error(write(d, "nan.csv", "time_s,depth_m\n0,0\n0.001,abc\n"),
                    {"line 3, column 2 'depth_m'", "\"abc\" is not a finite number"});
  expect_data_error(write(d, "comma.csv", "time_s;depth_m\n0;0\n0.001;0,5\n"), {"line 3, column 2", "decimal comma"});
  expect_data_error(write(d, "empty-field.csv", "time_s,depth_m\n0,0\n,0.1\n"), {"line 3, column 1 'time_s'"});
  expect_data_error(write(d, "back.csv", "t [ms],depth [mm]\n0,0\n2,1\n1,2\n"),
                    {"line 4, column 1 't [ms]'", "does not increase", "line 3"});
  expect_data_error(write(d, "repeat.csv", "time_s,depth_m\n0,0\n0,1\n"), {"line 3, column 1", "does not increase"});
  expect_data_error(write(d, "unit.csv", "time_us,depth_m\n0,0\n1,1\n"),
                    {"line 1, column 1 'time_us'", "unknown unit 'us'", "s or ms"});
  expect_data_error(write(d, "unit2.csv", "time_s,depth [cm]\n0,0\n1,1\n"),
                    {"line 1, column 2 'depth [cm]'", "unknown unit 'cm'", "m or mm"});
  expect_data_error(write(d, "unit3.csv", "time_s,depth_m,vz [km/h]\n0,0,0\n1,1,1\n"),
                    {"line 1, column 3", "unknown unit 'km/h'"});
  expect_data_error(write(d, "nounit.csv", "time,depth_m\n0,0\n1,1\n"),
                    {"line 1, column 1 'time'", "no unit", "time_s"});
  expect_data_error(write(d, "notime.csv", "depth_m,x_m\n0,0\n1,1\n"), {"line 1", "no time column"});
  expect_data_error(write(d, "nodepth.csv", "# header next\ntime_s,x_m\n0,0\n1,1\n"),
                    {"line 2", "no depth or z column"});
  expect_data_error(write(d, "both.csv", "time_s,depth_m,z_m\n0,0,0\n1,1,1\n"), {"line 1", "both a depth and a z"});
  expect_data_error(write(d, "twov.csv", "time_s,depth_m,vz_mps,v_mps\n0,0,0,0\n1,1,1,1\n"), {"both a vz and a v"});
  expect_data_error(write(d, "twice.csv", "time_s,t [ms],depth_m\n0,0,0\n1,1,1\n"),
                    {"line 1, column 2 't [ms]'", "a second time column", "column 1 'time_s'"});
  expect_data_error(write(d, "fields.csv", "time_s,depth_m\n0,0\n1,1,1\n"), {"line 3", "3 fields, expected 2"});
  expect_data_error(write(d, "one.csv", "time_s,depth_m\n0,0\n"), {"1 data line", "at least 2"});
  expect_data_error(write(d, "empty.csv", ""), {"empty"});
  expect_data_error(write(d, "comments.csv", "# only\n\n"), {"empty"});
  expect_data_error(d.file("missing.csv"), {"cannot open"});
}
