#pragma once
// Each subcommand registers its options on the root app and returns the function that runs
// it once parsed. Subcommands only parse, validate, call libradar and write (DESIGN.md §4).
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace radar::app {

struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

Command add_sim(CLI::App& root, const std::string& command_line);
Command add_watch(CLI::App& root, const std::string& command_line);
Command add_process(CLI::App& root, const std::string& command_line);
Command add_info(CLI::App& root, const std::string& command_line);
Command add_import(CLI::App& root, const std::string& command_line);
Command add_bench(CLI::App& root, const std::string& command_line);
Command add_serve(CLI::App& root, const std::string& command_line);
Command add_record(CLI::App& root, const std::string& command_line);
Command add_control(CLI::App& root, const std::string& command_line);
Command add_calibrate(CLI::App& root, const std::string& command_line);
Command add_analyze(CLI::App& root, const std::string& command_line);
Command add_plot(CLI::App& root, const std::string& command_line);
Command add_report(CLI::App& root, const std::string& command_line);
// The `dem` family (docs/dem.md): main.cpp makes the parent `radar dem`; each adds one
// subcommand under it.
Command add_dem_fields(CLI::App& dem, const std::string& command_line);
Command add_dem_cavity(CLI::App& dem, const std::string& command_line);
Command add_dem_pressure(CLI::App& dem, const std::string& command_line);
Command add_dem_run(CLI::App& dem, const std::string& command_line);
Command add_dem_plot(CLI::App& dem, const std::string& command_line);  // cmd_figures.cpp

}  // namespace radar::app
