// `radar`: one command, thin subcommands. Exit codes: 0 ok, 1 processing failed, 2 bad
// usage or bad input; failures print one line on stderr.
#include <fmt/format.h>

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>

#include <iostream>
#include <vector>

#include "apps/commands.h"
#include "libradar/base/errors.h"
#include "libradar/base/version.h"

namespace {

// Large buffers stay in the heap once freed (not returned to the kernel), and the first 64 MiB
// of heap is backed by transparent huge pages: each fresh 4 KiB page otherwise costs a page
// fault, a quarter of a fast run on a virtual machine (what GLIBC_TUNABLES=glibc.malloc.hugetlb=1
// does; here without asking the user to set it). Advice only: ignored where unsupported.
void use_huge_pages() {
  constexpr std::uintptr_t pad = 64 << 20, huge = 2 << 20;
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  mallopt(M_TOP_PAD, int(pad));
  const auto start = reinterpret_cast<std::uintptr_t>(sbrk(0));
  void* volatile grow = malloc(1 << 20);  // volatile: the heap must really grow by the pad
  free(grow);
  const auto top = reinterpret_cast<std::uintptr_t>(sbrk(0));
  const std::uintptr_t lo = (start + huge - 1) / huge * huge, hi = top / huge * huge;
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
}

}  // namespace

int main(int argc, char** argv) {
  use_huge_pages();
  std::string command_line;
  for (int i = 0; i < argc; ++i) command_line += (i ? " " : "") + std::string(argv[i]);

  CLI::App root{"radar: CW-radar projectile tracking toolkit"};
  root.set_version_flag("--version", fmt::format("radar {} (commit {})", radar::kToolkitVersion, radar::kToolkitCommit));
  root.require_subcommand(1);
  std::vector<radar::app::Command> commands = {
      radar::app::add_sim(root, command_line), radar::app::add_process(root, command_line),
      radar::app::add_info(root, command_line), radar::app::add_import(root, command_line),
      radar::app::add_bench(root, command_line), radar::app::add_serve(root, command_line),
      radar::app::add_record(root, command_line), radar::app::add_watch(root, command_line),
      radar::app::add_control(root, command_line), radar::app::add_calibrate(root, command_line),
      radar::app::add_analyze(root, command_line), radar::app::add_plot(root, command_line),
      radar::app::add_report(root, command_line)};
  // The simulation half of the study: its subcommands register under one parent.
  CLI::App* dem = root.add_subcommand("dem", "DEM runs of the bench: LIGGGHTS runs, their dumps' fields, cavity and kinetic pressure (docs/dem.md)");
  dem->require_subcommand(1);
  for (auto add : {radar::app::add_dem_fields, radar::app::add_dem_cavity, radar::app::add_dem_pressure,
                    radar::app::add_dem_run, radar::app::add_dem_plot})
    commands.push_back(add(*dem, command_line));
  try {
    root.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return root.exit(e);
  } catch (const CLI::ParseError& e) {
    root.exit(e);
    return 2;
  }
  try {
    for (auto& c : commands)
      if (c.app->parsed()) return c.run();
  } catch (const radar::ConfigError& e) {
    std::cerr << "radar: error: " << e.what() << "\n";
    return 2;
  } catch (const radar::DataError& e) {
    std::cerr << "radar: error: " << e.what() << "\n";
    return 2;
  } catch (const radar::ProcessingError& e) {
    std::cerr << "radar: processing failed: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "radar: processing failed: " << e.what() << "\n";
    return 1;
  }
  return 2;
}
