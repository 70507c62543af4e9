#pragma once
// The process options of the command line, built from the one table
// (libradar/process/option_table.h): `radar process` and `radar analyze campaign` take them.
#include <CLI/CLI.hpp>
#include <map>
#include <string>
#include <vector>

#include "libradar/process/options.h"

namespace radar::app {

struct ProcessOptionArgs {
  std::map<std::string, std::string> text;   // option name -> its value as typed
  std::map<std::string, CLI::Option*> given;  // option name -> its CLI11 option
};

// Every option of the table on `app`, under the table's groups.
void add_process_options(CLI::App* app, ProcessOptionArgs& args);

// The options as given (make_process_options); the files' warnings go to `notes`.
ProcessOptions given_process_options(const ProcessOptionArgs& args, std::vector<std::string>& notes,
                                     ProcessOptions::Mode default_mode = ProcessOptions::Mode::Fast);

}  // namespace radar::app
