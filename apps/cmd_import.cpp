// TEMPORARY placeholder while the subcommand is being written; replaced before the first commit.
#include "apps/commands.h"
namespace radar::app {
Command add_import(CLI::App& root, const std::string&) { return {root.add_subcommand("import", "not yet"), [] { return 1; }}; }
}  // namespace radar::app
