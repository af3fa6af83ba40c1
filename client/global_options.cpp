#include "client/global_options.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <string>

namespace deform::client {

void share_global_options(CLI::App& app) {
  std::string text = "Global options (before or after the subcommand):\n";
  for (const CLI::Option* o : app.get_options()) {
    const std::string name = o->get_single_name();
    if (name.empty() || name == "help") continue;
    std::string line = "  --" + name;
    line.resize(std::max<std::size_t>(line.size() + 1, 22), ' ');
    line += o->get_description();
    if (!o->get_envname().empty()) line += " (env " + o->get_envname() + ")";
    text += line + "\n";
  }
  for (CLI::App* sub : app.get_subcommands({})) {
    sub->fallthrough();
    sub->footer(text);
  }
}

}  // namespace deform::client
