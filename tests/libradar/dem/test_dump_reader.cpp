#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/dem/dump_reader.h"
#include "tests/libradar/dem/dem_support.h"
#include "tests/support.h"

using namespace radar;

namespace {

std::vector<test::Particle> three() {
  std::vector<test::Particle> ps(3);
  for (int i = 0; i < 3; ++i) {
    ps[i].id = 10 + i, ps[i].type = 1 + (i == 2);
    ps[i].x = 0.001 * i, ps[i].y = -0.002 * i, ps[i].z = 0.003 + 0.001 * i;
    ps[i].vx = 0.1 * i, ps[i].vy = -0.2, ps[i].vz = 1.5 * i, ps[i].radius = 1.5e-3 + 1e-5 * i, ps[i].mass = 1e-6 * (i + 1);
  }
  return ps;
}

// Reading `text` fails with a DataError "PATH:LINE: ..." holding every needle.
void expect_error(const std::string& path, const std::string& text, std::size_t line,
                  const std::vector<std::string>& needles, double timestep_s = 1e-5) {
  test::write_text(path, text);
  DumpReaderOptions opt;
  opt.timestep_s = timestep_s;
  try {
    DumpReader r(path, opt);
    DumpFrame f;
    while (r.next(f)) {
    }
    FAIL("no DataError for:\n" << text);
  } catch (const DataError& e) {
    const std::string m = e.what();
    CHECK_THAT(m, Catch::StartsWith(path + ":" + std::to_string(line) + ": "));
    for (const auto& n : needles) CHECK_THAT(m, Catch::Contains(n));
  }
}

}  // namespace

TEST_CASE("DEM dump: columns in any order, many frames per file, the step times --timestep") {
  test::TempDir d;
  test::DumpText o;
  o.columns = "radius vz type fx x mass y id vy z vx";  // fx: a column the reader ignores
  const auto ps = three();
  const std::string path = d.file("dump.txt");
  test::write_text(path, test::dump_frame(1000, 0, ps, o) + "\n" + test::dump_frame(2000, 0, ps, o));
  DumpReaderOptions opt;
  opt.timestep_s = 2e-6;
  DumpReader r(path, opt);
  DumpFrame f;
  for (long long step : {1000, 2000}) {
    REQUIRE(r.next(f));
    CHECK(f.timestep == step);
    CHECK(f.time_s == double(step) * 2e-6);
    CHECK_FALSE(f.time_from_dump);
    CHECK(f.box == std::array<double, 6>{-0.1, 0.1, -0.1, 0.1, -0.1, 0.1});
    REQUIRE(f.size() == 3);
    CHECK(f.has_mass);
    for (int i = 0; i < 3; ++i) {  // %.17g text: every double back bit for bit
      CHECK(f.id[i] == ps[i].id);
      CHECK(f.type[i] == ps[i].type);
      CHECK(f.x[i] == ps[i].x);
      CHECK(f.y[i] == ps[i].y);
      CHECK(f.z[i] == ps[i].z);
      CHECK(f.vx[i] == ps[i].vx);
      CHECK(f.vy[i] == ps[i].vy);
      CHECK(f.vz[i] == ps[i].vz);
      CHECK(f.radius[i] == ps[i].radius);
      CHECK(f.mass[i] == ps[i].mass);
    }
  }
  CHECK(f.source == path + ":14");  // the second frame: after 12 lines of the first and a blank
  CHECK_FALSE(r.next(f));
}

TEST_CASE("DEM dump: ITEM: TIME is the frame's time, no mass column, scaled coordinates") {
  test::TempDir d;
  test::DumpText o;
  o.time = true, o.mass = false;
  auto ps = three();
  const std::string path = d.file("dump.txt");
  std::string text = test::dump_frame(7, 0.125, ps, o);
  // xs: the fraction of the box (-0.1, 0.1): 0.75 is x = 0.05.
  const std::string header = "ITEM: ATOMS id type x y z";
  text.replace(text.find(header), header.size(), "ITEM: ATOMS id type xs y z");
  text.replace(text.find("\n10 1 0 "), 8, "\n10 1 0.75 ");
  test::write_text(path, text);
  DumpReader r(path);  // no --timestep: the dump has the time
  DumpFrame f;
  REQUIRE(r.next(f));
  CHECK(f.time_from_dump);
  CHECK(f.time_s == 0.125);
  CHECK_FALSE(f.has_mass);
  CHECK(f.mass.empty());
  CHECK(f.x[0] == Approx(0.05).margin(1e-15));  // -0.1 + 0.75 * 0.2, rounded once
}

TEST_CASE("DEM dump: bad input is one line naming the file and the line") {
  test::TempDir d;
  const std::string path = d.file("bad.txt");
  const std::string good = test::dump_frame(5, 0, three());  // lines 1-9 header, 10-12 atoms
  SECTION("a truncated frame") {
    expect_error(path, good.substr(0, good.rfind("12 2")), 11, {"truncated frame", "NUMBER OF ATOMS is 3", "after 2"});
  }
  SECTION("a frame cut in its header") {
    expect_error(path, good.substr(0, good.find("ITEM: BOX")), 4, {"truncated frame"});
  }
  // `good` with its first `from` replaced by `to`.
  const auto edited = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    return t.replace(t.find(from), from.size(), to);
  };
  SECTION("a missing column") {
    expect_error(path, edited(" radius", " diameter"), 9, {"no column 'radius'", "diameter"});
  }
  SECTION("fewer atom lines than announced") {
    expect_error(path, edited("ATOMS\n3", "ATOMS\n4") + good, 13, {"count mismatch", "NUMBER OF ATOMS is 4", "3 atom lines"});
  }
  SECTION("more atom lines than announced") {
    expect_error(path, edited("ATOMS\n3", "ATOMS\n2"), 12, {"count mismatch", "more atom lines"});
  }
  SECTION("a field that is not a number") {
    expect_error(path, edited("\n11 1 ", "\n11 1 x"), 11, {"column 'x'", "not a finite number"});
  }
  SECTION("a line with a field too many") {
    std::string t = good;
    t.insert(t.rfind("\n"), " 7");
    expect_error(path, t, 12, {"11 fields", "10 columns"});
  }
  SECTION("nan from a blown-up run") {
    std::string t = good;
    t.replace(t.rfind(" ") + 1, std::string::npos, "nan\n");
    expect_error(path, t, 12, {"column 'mass': 'nan' is not a finite number"});
  }
  SECTION("no ITEM: TIME and no --timestep") {
    expect_error(path, good, 1, {"no ITEM: TIME", "--timestep"}, NAN);
  }
}

TEST_CASE("DEM dump: files ordered by their first TIMESTEP, not by name") {
  test::TempDir d;
  const auto ps = three();
  const std::vector<std::string> names = {d.file("dump.1000.txt"), d.file("dump.200.txt"), d.file("dump.30.txt")};
  const long long steps[] = {1000, 200, 30};
  for (int i = 0; i < 3; ++i) test::write_text(names[i], test::dump_frame(steps[i], 0, ps));
  CHECK(order_dump_files(names) == std::vector<std::string>{names[2], names[1], names[0]});
  test::write_text(names[1], "\n\n");
  CHECK_THROWS_AS(order_dump_files(names), DataError);
  CHECK_THROWS_WITH(order_dump_files(names), Catch::StartsWith(names[1]) && Catch::Contains("no dump frame"));
}

TEST_CASE("DEM dump: bad options are a ConfigError naming the field") {
  test::TempDir d;
  const std::string path = d.file("dump.txt");
  test::write_text(path, test::dump_frame(1, 0, three()));
  DumpReaderOptions opt;
  opt.timestep_s = -1;
  CHECK_THROWS_WITH(DumpReader(path, opt), Catch::Contains("dump.timestep_s = -1"));
}
