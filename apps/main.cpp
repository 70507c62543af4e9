// `radar`: one command, thin subcommands. Exit codes: 0 ok, 1 processing failed, 2 bad
// usage or bad input; failures print one line on stderr.
#include <fmt/format.h>

#include <malloc.h>

#include <iostream>
#include <vector>

#include "apps/commands.h"
#include "libradar/errors.h"
#include "radar/version.h"

int main(int argc, char** argv) {
  // Keep large buffers in the heap once freed instead of returning them to the kernel: each
  // fresh mapping costs a page fault per 4 KiB, which is most of a fast run's time otherwise.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  std::string command_line;
  for (int i = 0; i < argc; ++i) command_line += (i ? " " : "") + std::string(argv[i]);

  CLI::App root{"radar: CW-radar projectile tracking toolkit"};
  root.set_version_flag("--version", std::string(radar::kToolkitVersion));
  root.require_subcommand(1);
  std::vector<radar::app::Command> commands = {
      radar::app::add_sim(root, command_line), radar::app::add_process(root, command_line),
      radar::app::add_info(root, command_line), radar::app::add_import(root, command_line),
      radar::app::add_bench(root, command_line)};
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
