// deformd's configuration as an operator meets it, over real processes: a --config file value
// is overridden by its DEFORMD_* environment variable, which a flag overrides in turn (seen
// through `deformctl info`, i.e. GetServerInfo); an unknown config key is refused with its name
// and line; a --port-file that cannot be written stops it; --log-format json writes lines that
// each parse as JSON, messages escaped.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "support/process.h"
#include "support/redis_server.h"
#include "support/temp_dir.h"

namespace deform {
namespace {

// Sets an environment variable for the scope (the child processes inherit it).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() { ::unsetenv(name_); }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
};

std::string info(const testing::Deformd& deformd) {
  std::string output;
  const int code = testing::run_command(
      {testing::binary_path("deformctl"), "info", "--server", deformd.address()}, &output);
  EXPECT_EQ(code, 0) << output;
  return output;
}

TEST(DeformdConfig, FlagOverridesEnvironmentOverridesFileOverridesDefault) {
  testing::TempDir dir("deformd-config");
  const std::string config = dir.path() + "/deformd.toml";
  std::ofstream(config) << "# every level sets max-sessions; fewer set the others\n"
                           "max-sessions = 11\n"
                           "max-vertices = 1000\n"
                           "max-upload-bytes = 3145728\n"
                           "data-dir = \""
                        << dir.path() << "/snapshots\"\n";
  const ScopedEnv sessions("DEFORMD_MAX_SESSIONS", "22");
  const ScopedEnv vertices("DEFORMD_MAX_VERTICES", "2000");
  testing::Deformd deformd({"--config", config, "--max-sessions", "33"});
  const std::string out = info(deformd);
  EXPECT_NE(out.find("33 sessions"), std::string::npos) << "flag over env and file\n" << out;
  EXPECT_NE(out.find("2000 vertices/mesh"), std::string::npos) << "env over file\n" << out;
  EXPECT_NE(out.find("upload 3 MiB"), std::string::npos) << "file over default\n" << out;
  EXPECT_NE(out.find("data dir:    " + dir.path() + "/snapshots"), std::string::npos) << out;
  EXPECT_NE(out.find("address:     " + deformd.address()), std::string::npos) << out;
  EXPECT_NE(out.find("tls:         off"), std::string::npos) << out;
  EXPECT_NE(out.find("auth:        none"), std::string::npos) << out;
  EXPECT_NE(out.find("metrics:     off"), std::string::npos) << out;
}

TEST(DeformdConfig, ReplicaSettingsComeFromTheFileTheEnvironmentAndFlags) {
  if (!testing::have_redis()) GTEST_SKIP() << "redis-server is not installed";
  testing::RedisServer redis;
  testing::TempDir dir("deformd-config");
  const std::string config = dir.path() + "/deformd.toml";
  std::ofstream(config) << "redis = \"" << redis.address() << "\"\nreplica-id = \"from-file\"\n"
                        << "lease-ms = 700\n";
  {
    const ScopedEnv replica("DEFORMD_REPLICA_ID", "from-env");
    testing::Deformd deformd({"--config", config});
    const std::string out = info(deformd);
    EXPECT_NE(out.find("redis:       " + redis.address() + ", connected, replica 'from-env'"),
              std::string::npos)
        << out;
  }
  // Without --replica-id anywhere: <hostname>:<port>.
  testing::Deformd deformd({"--redis", redis.address()});
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  const std::string out = info(deformd);
  EXPECT_NE(out.find("replica '" + std::string(host) + ":" + std::to_string(deformd.port()) + "'"),
            std::string::npos)
      << out;
  // A server without --redis says so.
  testing::Deformd alone;
  EXPECT_NE(info(alone).find("redis:       off"), std::string::npos);
}

TEST(DeformdConfig, UnknownKeyIsRefusedWithItsNameAndLine) {
  testing::TempDir dir("deformd-config");
  const std::string config = dir.path() + "/deformd.toml";
  std::ofstream(config) << "max-sessions = 4\nmax-sesions = 5\n";
  std::string output;
  const int code = testing::run_command(
      {testing::binary_path("deformd"), "--config", config, "--address", "127.0.0.1:0"}, &output,
      std::chrono::seconds(30));
  EXPECT_NE(code, 0) << output;
  EXPECT_NE(output.find("deformd.toml:2: unknown key 'max-sesions'"), std::string::npos) << output;

  // A value the flag's own check refuses is refused from the file too, with its line.
  std::ofstream(config) << "\n\ncredit-window = 1000\n";
  EXPECT_NE(testing::run_command({testing::binary_path("deformd"), "--config", config}, &output,
                                 std::chrono::seconds(30)),
            0);
  EXPECT_NE(output.find("deformd.toml:3: 'credit-window'"), std::string::npos) << output;
}

TEST(DeformdConfig, APortFileThatCannotBeWrittenStopsTheServerWithTheReason) {
  testing::TempDir dir("deformd-port-file");
  for (const std::string& path : {dir.path() + "/no-such-dir/port", dir.path()}) {
    std::string output;
    const int code =
        testing::run_command({testing::binary_path("deformd"), "--address", "127.0.0.1:0",
                              "--metrics-address", "", "--port-file", path},
                             &output, std::chrono::seconds(30));
    EXPECT_NE(code, 0) << output;
    EXPECT_NE(output.find("cannot write --port-file '" + path + "'"), std::string::npos) << output;
    EXPECT_FALSE(std::filesystem::exists(path + ".tmp")) << "left " << path << ".tmp behind";
  }
}

TEST(DeformdConfig, JsonLogLinesParseAsJson) {
  std::string log;
  {
    testing::Deformd deformd({"--log-format", "json"});
    // A failed call is logged with the request's session id: quotes and a backslash to escape.
    std::string output;
    EXPECT_NE(testing::run_command({testing::binary_path("deformctl"), "close", "a\"b\\c",
                                    "--server", deformd.address()},
                                   &output),
              0);
    deformd.process().signal(SIGTERM);
    deformd.process().wait(std::chrono::seconds(10));
    log = deformd.log();
  }
  std::istringstream lines(log);
  std::string line;
  int parsed = 0;
  bool listening = false, escaped = false;
  while (std::getline(lines, line)) {
    if (line.empty()) continue;
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(line)) << line;
    ASSERT_TRUE(j.contains("time") && j.contains("level") && j.contains("message")) << line;
    const std::string message = j["message"].get<std::string>();
    listening = listening || message.find("listening on") != std::string::npos;
    escaped = escaped || message.find("a\"b\\c") != std::string::npos;
    ++parsed;
  }
  EXPECT_GE(parsed, 2) << log;
  EXPECT_TRUE(listening) << log;
  EXPECT_TRUE(escaped) << "the failed CloseSession's id was not logged\n" << log;
}

}  // namespace
}  // namespace deform
