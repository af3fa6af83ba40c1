#include "client/global_options.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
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

namespace {

// "" when `path` can be written (or is empty: no output), else why not.
std::string unwritable(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) return "";
  std::error_code ec;
  if (fs::is_directory(path, ec)) return "cannot write '" + path + "': it is a directory";
  const fs::path parent = fs::path(path).parent_path();
  const std::string dir = parent.empty() ? "." : parent.string();
  if (!fs::exists(dir, ec))
    return "cannot write '" + path + "': directory '" + dir + "' does not exist";
  if (!fs::is_directory(dir, ec))
    return "cannot write '" + path + "': '" + dir + "' is not a directory";
  if (::access(dir.c_str(), W_OK) != 0)
    return "cannot write '" + path + "': directory '" + dir + "' is not writable";
  return "";
}

}  // namespace

void add_value_checks(CLI::App& app) {
  const CLI::Validator finite([](std::string& text) { return non_finite_number_error(text); }, "",
                              "finite");
  const CLI::Validator writable([](std::string& path) { return unwritable(path); }, "", "writable");
  for (CLI::Option* o : app.get_options()) {
    const std::string name = o->get_single_name();
    if (o->get_type_name().find("FLOAT") != std::string::npos) o->check(finite);
    if (name == "out" || name == "report" || name == "controls-out") o->check(writable);
  }
  for (CLI::App* sub : app.get_subcommands({})) add_value_checks(*sub);
}

}  // namespace deform::client
