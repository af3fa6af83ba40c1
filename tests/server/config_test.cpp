// deformd's settings table (server/config.cpp) as the command line and the config file meet it:
// every numeric setting has a range that holds its default and refuses what would wrap around
// (a negative size), overflow or is no finite number, and the file goes through the same checks;
// the listening address is checked before gRPC reads it.
#include "server/config.h"

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <fstream>
#include <string>
#include <vector>

#include "server/server.h"
#include "support/temp_dir.h"

namespace deform::server {
namespace {

bool is_numeric(const CLI::Option& o) {
  const std::string type = o.get_type_name();
  return type.find("INT") != std::string::npos || type.find("FLOAT") != std::string::npos;
}

// Parses `args` (after the program name) into a fresh table; the error text, or "" when parsed.
std::string parse(const std::vector<std::string>& args, ServerOptions* options = nullptr) {
  CLI::App app;
  ServerOptions local;
  std::string config;
  add_server_options(app, options ? *options : local, config);
  std::vector<const char*> argv{"deformd"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    return std::string(e.what()).empty() ? "refused" : e.what();
  }
  return "";
}

std::vector<std::string> numeric_settings() {
  CLI::App app;
  ServerOptions options;
  std::string config;
  add_server_options(app, options, config);
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options()) {
    if (is_numeric(*o) && o->get_single_name() != "help") names.push_back(o->get_single_name());
  }
  return names;
}

TEST(ServerConfig, EveryNumericSettingTakesItsDefaultAndRefusesWhatWouldWrap) {
  const std::vector<std::string> names = numeric_settings();
  ASSERT_GE(names.size(), 25u) << "the table lost its numeric settings";
  CLI::App app;
  ServerOptions options;
  std::string config;
  add_server_options(app, options, config);
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    const std::string fallback = app.get_option("--" + name)->get_default_str();
    ASSERT_FALSE(fallback.empty()) << "no default shown in --help";
    EXPECT_EQ(parse({"--" + name, fallback}), "") << "its own default is refused";
    // A negative size would wrap around to a huge unsigned limit; a negative duration or count
    // means nothing. (Settings that take negatives, like --refine-tolerance, stop at -1.)
    EXPECT_NE(parse({"--" + name, "-1000000000000"}), "");
    EXPECT_NE(parse({"--" + name, "99999999999999999999"}), "");
    // A range check alone lets NaN through: every comparison with it is false.
    for (const char* v : {"nan", "inf", "-inf"}) EXPECT_NE(parse({"--" + name, v}), "") << v;
  }
}

TEST(ServerConfig, ANegativeSessionLimitIsRefusedByFlagAndByFile) {
  const std::string flag = parse({"--max-sessions", "-5"});
  EXPECT_NE(flag, "");
  EXPECT_NE(flag.find("max-sessions"), std::string::npos) << flag;

  testing::TempDir dir("deformd-config");
  const std::string path = dir.path() + "/deformd.toml";
  std::ofstream(path) << "threads = 2\nmax-sessions = -5\n";
  CLI::App app;
  ServerOptions options;
  std::string config;
  add_server_options(app, options, config);
  app.parse(std::vector<std::string>{});
  const Status s = apply_config_file(app, path);
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find("deformd.toml:2: 'max-sessions' = -5"), std::string::npos)
      << s.message();

  ServerOptions parsed;
  EXPECT_EQ(parse({"--max-sessions", "64", "--session-ttl-s", "0.5"}, &parsed), "");
  EXPECT_EQ(parsed.limits.max_sessions, 64u);
  EXPECT_EQ(parsed.limits.session_ttl_s, 0.5);
}

// The listening address: a port in use is refused (gRPC's default SO_REUSEPORT let a second
// server start on it and share its connections), and so is a port gRPC would misread.
TEST(ServerListen, ABusyPortOrAPortOutOfRangeIsRefusedAtStart) {
  ServerOptions o;
  o.address = "127.0.0.1:0";
  auto first = DeformServer::start(o);
  ASSERT_TRUE(first.is_ok()) << first.status().to_string();
  o.address = (*first)->address();
  auto second = DeformServer::start(o);
  ASSERT_FALSE(second.is_ok()) << "a second server started on " << o.address;
  EXPECT_NE(second.status().message().find("address in use"), std::string::npos)
      << second.status().message();
  for (const char* bad :
       {"127.0.0.1:99999", "127.0.0.1", "127.0.0.1:", "localhost:-1", "127.0.0.1:5x"}) {
    o.address = bad;
    auto s = DeformServer::start(o);
    ASSERT_FALSE(s.is_ok()) << bad;
    EXPECT_EQ(s.status().code(), ErrorCode::InvalidArgument) << bad;
    EXPECT_NE(s.status().message().find("port from 0 to 65535"), std::string::npos)
        << s.status().message();
  }
}

}  // namespace
}  // namespace deform::server
