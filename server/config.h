// deformd's configuration from flags, environment variables and a TOML config file, all read
// through one table: add_server_options() registers every setting of ServerOptions once as a
// CLI11 option --NAME, whose environment variable is DEFORMD_NAME (env_name) and whose config
// file key is NAME, so the three cannot drift apart.
//
// Precedence: a flag, then its environment variable, then the config file, then the default.
// The file is TOML (Debian's libtomlplusplus-dev): flat `name = value` lines with the flags'
// names (`max-sessions = 64`, `data-dir = "/var/lib/deformd"`); a key that is no setting is an
// error that names the key and its line.
#pragma once

#include <string>

#include "common/status.h"
#include "server/options.h"

namespace CLI {
class App;
}

namespace deform::server {

/// DEFORMD_ and the flag's name in upper case with '-' as '_': "max-sessions" ->
/// "DEFORMD_MAX_SESSIONS".
std::string env_name(const std::string& flag_name);

/// Registers every setting of `options` on `app` (flag, environment variable and help), and
/// --config FILE into `config_file`. deformd's defaults differ from the struct's in one place:
/// the metrics endpoint is on (127.0.0.1:9464) unless disabled with an empty address.
void add_server_options(CLI::App& app, ServerOptions& options, std::string& config_file);

/// After `app` parsed the command line and environment: sets each option the TOML file at
/// `path` names and neither a flag nor the environment set, through the option's own checks.
/// Errors (InvalidArgument): unreadable or malformed file, an unknown key, a table or array
/// value, a value the option refuses; the message names the file, line and key.
Status apply_config_file(CLI::App& app, const std::string& path);

/// Parses deformd's command line into `options` (add_server_options, then the config file).
/// Returns an exit code when the process should stop now (--help, --version: 0; an error,
/// printed to stderr: non-zero), or -1 to go on.
int parse_server_command_line(int argc, char** argv, ServerOptions& options);

}  // namespace deform::server
