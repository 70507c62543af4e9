// `radar info FILE`: what a recording or result file holds, and whether it is complete.
#include <iostream>
#include <memory>

#include "apps/commands.h"
#include "libradar/files/inspect.h"

namespace radar::app {

Command add_info(CLI::App& root, const std::string& /*command_line*/) {
  CLI::App* app = root.add_subcommand("info", "Describe a recording (radar-iq) or a result (radar-result) file");
  auto file = std::make_shared<std::string>();
  app->add_option("FILE", *file, "HDF5 file to describe")->required();
  // No CLI::ExistingFile check: describe_file names a missing file in the toolkit's own words.
  return {app, [file] {
            std::cout << describe_file(*file);
            return 0;
          }};
}

}  // namespace radar::app
