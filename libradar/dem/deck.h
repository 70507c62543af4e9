#pragma once
// LIGGGHTS 3.8 input decks for a DEM scene (docs/dem.md, "Running LIGGGHTS"), in two runs:
// the settle deck pours the beads into the cylinder, lets them settle and writes a restart and
// the settled bed's dump; the impact deck reads the restart back, puts the sphere on the axis
// just above the bed (where sphere_start() finds the bed's top from that dump) with its
// downward speed, and dumps the bed and the sphere. Time is steps * step_s() from each run's
// start. The decks' comments hold no apostrophe (LIGGGHTS parses quotes there too).
#include <string>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/dem/dem_scene.h"
#include "libradar/dem/dump_reader.h"
#include "libradar/recording/setup.h"

namespace radar {

// Atom types in both decks.
constexpr int kBeadType = 1, kSphereType = 2;

// The files a deck names, relative to the directory the engine runs in (no spaces or quotes:
// the deck would split them).
struct DeckFiles {
  std::string restart = "settle.restart";
  std::string settled_dump = "settle.dump";  // one frame: the settled bed
  std::string bed_dump = "impact.dump";      // every output_interval_s, the bed and the sphere
  std::string sphere_dump = "sphere.dump";   // every trajectory_interval_s, the sphere alone
};

// Where the sphere starts: centre on the axis at z_m with downward speed speed_mps, so that
// falling free it meets the bed's top (centre at contact_z_m) at the scene's contact speed.
struct SphereStart {
  double contact_z_m = 0, z_m = 0, speed_mps = 0;
  double jitter_m = 0;  // the engine places the centre within +-jitter of the axis (its insertion region)
};

// How many steps a duration takes (at least 1).
long long steps_for(double duration_s, double step_s);

// The n-th prime above 10000 + 1000 seed: LIGGGHTS wants distinct primes above 10000 as seeds.
long long engine_seed(long long seed, int n);

std::string settle_deck(const DemScene& scene, const DeckFiles& files = {});
std::string impact_deck(const DemScene& scene, const SphereStart& start, const DeckFiles& files = {});

// The height of a sphere's centre of radius r falling vertically at (x, y) when it first
// touches a bead of the frame (type kBeadType): max over beads within r + r_i horizontally of
// z_i + sqrt((r + r_i)^2 - d_i^2). NaN when no bead lies below it.
double contact_height(const DumpFrame& bed, double x, double y, double sphere_radius_m);

// The start above the settled bed; ProcessingError when the bed has no bead under the axis.
SphereStart sphere_start(const DemScene& scene, const DumpFrame& settled);

// The first crossing of contact_z by z(t) going down: from the last sample above it, in free
// flight under g (the sample below already feels the contact): its time and the downward
// speed there. found = false when z stays above; the first sample itself when none is above.
struct ContactCrossing {
  bool found = false;
  double time_s = 0, speed_mps = 0;
  std::size_t index = 0;  // the first sample at or below contact_z
};
ContactCrossing first_contact(const std::vector<double>& time_s, const std::vector<double>& z_m,
                              const std::vector<double>& vz_mps, double contact_z_m, double gravity_mps2);

// Reading the run back. The sphere's samples from its own dump (frames before its insertion
// hold none); ProcessingError for a frame with two spheres, or fewer than 2 samples.
Trajectory read_sphere_dump(const std::string& path, double step_s);

// The run as `radar process` writes a drop (docs/format.md): the trajectory with no receiver
// (R = 0, no path), /impact at the first crossing of contact_z (impact.speed_source "dem",
// no sigma: the engine's, not a measurement).
ProcessResult run_result(const DemScene& scene, Trajectory trajectory, double contact_z_m);

// The radar scene of the run, for `analyze drag` and `analyze campaign`: the sphere's mass and
// radius, g, the bed's top under it (contact z less its radius), the container. There is no
// radar: the geometry is a nominal single receiver that nothing reads.
Setup run_setup(const DemScene& scene, double contact_z_m);

// The trajectory as the CSV `analyze drag --csv-scene` reads (docs/analysis.md): time_s,
// depth_m (below first contact), x_m, y_m, vz_mps.
std::string trajectory_csv(const Trajectory& trajectory, double contact_z_m);

}  // namespace radar
