#include "apps/process_options.h"

#include "libradar/process/option_table.h"

namespace radar::app {

void add_process_options(CLI::App* app, ProcessOptionArgs& args) {
  for (const ProcessOption& o : process_option_table()) {
    CLI::Option* c = nullptr;
    if (o.role == ProcessOption::Role::Flag) {
      c = app->add_flag("--" + o.name)->description(o.help());
    } else {
      c = app->add_option("--" + o.name, args.text[o.name], o.help());
      if (!o.info.choices.empty()) c->check(CLI::IsMember(o.info.choices));
      c->type_name(o.role == ProcessOption::Role::File ? "FILE" : o.info.choices.empty() ? "VALUE" : "CHOICE");
    }
    c->group(o.group);
    args.given[o.name] = c;
  }
}

ProcessOptions given_process_options(const ProcessOptionArgs& args, std::vector<std::string>& notes,
                                     ProcessOptions::Mode default_mode) {
  GivenOptions g;
  for (const ProcessOption& o : process_option_table()) {
    const CLI::Option* c = args.given.at(o.name);
    if (c->count()) g.values.emplace_back(o.name, o.role == ProcessOption::Role::Flag ? "true" : args.text.at(o.name));
  }
  ProcessOptions opt = make_process_options(g, OptionSpelling::CommandLine, default_mode);
  notes = g.notes;
  return opt;
}

}  // namespace radar::app
