// deformctl's global options (--server, --token, TLS...) wherever they are written: before the
// subcommand (`deformctl --server X demo`) or after it (`deformctl demo --server X`), and listed
// in every subcommand's --help.
#pragma once

namespace CLI {
class App;
}

namespace deform::client {

/// Call once every option of `app` and every subcommand are registered: lets each subcommand
/// pass the options it does not know to `app` (CLI11 fallthrough) and appends to its help a
/// list of `app`'s options, made from their own names, help texts and environment variables.
void share_global_options(CLI::App& app);

/// Adds checks to the options of `app` and of its subcommands (and theirs), so that a command
/// refuses at once what it would otherwise find out after its work: every floating-point option
/// refuses NaN and infinities (a range check lets NaN through: every comparison with it is
/// false), and every output file (--out, --report, --controls-out) must be a file that can be
/// written: not a directory, in a directory that exists and is writable.
void add_value_checks(CLI::App& app);

}  // namespace deform::client
