// A real redis-server for tests on a free loopback port, without persistence, killed at the
// end; tests skip themselves (GTEST_SKIP) when /usr/bin/redis-server is not installed.
#pragma once

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "support/process.h"

namespace deform::testing {

inline constexpr const char* kRedisServer = "/usr/bin/redis-server";
inline constexpr const char* kRedisCli = "/usr/bin/redis-cli";

inline bool have_redis() {
  return std::filesystem::exists(kRedisServer) && std::filesystem::exists(kRedisCli);
}

/// A loopback port nobody listens on right now.
inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

class RedisServer {
 public:
  /// Starts redis-server on `port` (0: a free one) and waits until it answers PING.
  explicit RedisServer(int port = 0) : port_(port ? port : free_port()) {
    dir_ = temp_dir("redis");
    start();
  }
  ~RedisServer() {
    stop();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  RedisServer(const RedisServer&) = delete;
  RedisServer& operator=(const RedisServer&) = delete;

  int port() const { return port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  ChildProcess& process() { return *process_; }

  /// Starts it again (on the same port, empty) after stop().
  void start() {
    process_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{kRedisServer, "--port", std::to_string(port_), "--bind",
                                 "127.0.0.1", "--save", "", "--appendonly", "no", "--daemonize",
                                 "no", "--dir", dir_},
        dir_ + "/redis.log");
    for (int i = 0; i < 200; ++i) {
      if (cli({"PING"}) == "PONG\n") return;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "redis-server did not answer on port " << port_;
  }
  /// Kills it (SIGKILL): what it held is gone.
  void stop() {
    if (!process_) return;
    process_->signal(SIGKILL);
    process_->wait(std::chrono::seconds(5));
    process_.reset();
  }

  /// redis-cli's output of one command (its arguments as given).
  std::string cli(const std::vector<std::string>& args) const {
    std::vector<std::string> argv = {kRedisCli, "-p", std::to_string(port_)};
    argv.insert(argv.end(), args.begin(), args.end());
    std::string out;
    run_command(argv, &out, std::chrono::seconds(10));
    return out;
  }

 private:
  int port_;
  std::string dir_;
  std::unique_ptr<ChildProcess> process_;
};

}  // namespace deform::testing
