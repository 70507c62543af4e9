#pragma once
// `radar bench`'s DEM section: the coarse-graining's cost (libradar/dem/coarse_grain.h), as
// bed particles per second on one core, at the study's kernel width and two grid steps.
#include <string>

namespace radar {

std::string dem_bench_markdown(bool quick);

}  // namespace radar
