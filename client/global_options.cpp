#include "client/global_options.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <string>

#include "common/number_text.h"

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

void refuse_non_finite_numbers(CLI::App& app) {
  const CLI::Validator finite([](std::string& text) { return non_finite_number_error(text); }, "",
                              "finite");
  for (CLI::Option* o : app.get_options()) {
    if (o->get_type_name().find("FLOAT") != std::string::npos) o->check(finite);
  }
  for (CLI::App* sub : app.get_subcommands({})) refuse_non_finite_numbers(*sub);
}

}  // namespace deform::client
