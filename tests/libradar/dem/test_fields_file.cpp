#include <catch2/catch.hpp>

#include <filesystem>

#include "libradar/base/errors.h"
#include "libradar/dem/fields_file.h"
#include "libradar/recording/hdf5_io.h"
#include "tests/libradar/dem/dem_support.h"
#include "tests/support.h"

using namespace radar;

namespace {

// A small bed with a falling sphere (type 2), frame `n` at step 1000 n.
std::string frame(int n) {
  auto ps = test::stratified_packing(3e-3, 4e-3, 2e-3, 1e-3, 92, 50 + n);
  test::Particle s;
  s.id = 999, s.type = 2, s.z = 0.01 - 0.002 * n, s.vz = -1.0, s.radius = 5e-3, s.mass = 4e-3;
  ps.push_back(s);
  return test::dump_frame(1000 * n, 0, ps);
}

}  // namespace

TEST_CASE("DEM fields: FIELDS.h5 from dumps on disk, in the order of their steps") {
  test::TempDir d;
  // dump.2000 after dump.10000 in a glob's order: the steps order them.
  test::write_text(d.file("dump.10000.txt"), frame(10));
  test::write_text(d.file("dump.2000.txt"), frame(2) + frame(3));
  FieldsOptions opt;
  opt.intruder_type = 2, opt.z_min_m = -5e-3, opt.z_max_m = 1e-2;
  DumpReaderOptions dump;
  dump.timestep_s = 1e-6;
  const std::string out = d.file("fields.h5");
  std::size_t calls = 0;
  const FieldsSummary sum = write_fields({d.file("dump.10000.txt"), d.file("dump.2000.txt")}, out, opt, dump,
                                         Provenance::current("radar dem fields"), false,
                                         [&](std::size_t done, double, double) { calls = done; });
  CHECK(sum.frames == 3);
  CHECK(sum.files == 2);
  CHECK(calls == 3);
  CHECK(sum.bed_particles == 3 * 3 * 2);
  CHECK(sum.setup.options.width_m == Approx(1e-3));  // the bed's mean radius, the sphere left out
  const FieldsFile f = read_fields_file(out);
  CHECK(f.time_s == std::vector<double>{2e-3, 3e-3, 10e-3});
  CHECK(f.width_m == sum.setup.options.width_m);
  CHECK(f.particle_density_kg_m3 == Approx(92));
  CHECK(f.rho_m == sum.setup.grid.rho_m);
  CHECK(f.z_m == sum.setup.grid.z_m);
  CHECK(f.packing_fraction.size() == 3 * f.z_m.size() * f.rho_m.size());
  REQUIRE(f.intruder_position_m.size() == 9);
  CHECK(f.intruder_position_m[2] == Approx(0.01 - 0.004));
  CHECK(f.intruder_velocity_mps[8] == -1.0);
  const h5::Node file = h5::open_file(out);
  CHECK(h5::read_string_attr(file, "format") == "radar-dem-fields");
  CHECK(h5::read_int_attr(file, "format_version") == 1);
  CHECK_THAT(h5::read_string_attr(file, "options"), Catch::Contains("\"intruder_type\":2.0"));
  CHECK(h5::read_doubles(h5::open_group(file, "intruder"), "time_s", {3}) == f.time_s);
  CHECK_THROWS_WITH(write_fields({d.file("dump.2000.txt")}, out, opt, dump, {}, false), Catch::Contains("exists"));
}

TEST_CASE("DEM fields: a bad dump leaves no FIELDS.h5 behind") {
  test::TempDir d;
  const std::string good = frame(1), bad = good.substr(0, good.size() - 20);
  test::write_text(d.file("a.txt"), good + bad);
  DumpReaderOptions dump;
  dump.timestep_s = 1e-6;
  const std::string out = d.file("fields.h5");
  CHECK_THROWS_WITH(write_fields({d.file("a.txt")}, out, {}, dump, {}, false), Catch::Contains("a.txt:"));
  CHECK_FALSE(std::filesystem::exists(out));
  CHECK(std::distance(std::filesystem::directory_iterator(d.dir), {}) == 1);  // no temporary either
  // Frames out of order inside one file.
  test::write_text(d.file("a.txt"), frame(3) + frame(2));
  CHECK_THROWS_WITH(write_fields({d.file("a.txt")}, out, {}, dump, {}, false), Catch::Contains("before the one read before"));
}
