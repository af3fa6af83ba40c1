// deformd: the deformation server.
#include <pthread.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "server/config.h"
#include "server/logging.h"
#include "server/server.h"

int main(int argc, char** argv) {
  deform::server::ServerOptions options;
  if (const int code = deform::server::parse_server_command_line(argc, argv, options); code >= 0)
    return code;
  deform::server::configure_logging(options.log);
  // Signals are taken synchronously by this thread; every other thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  auto server = deform::server::DeformServer::start(options);
  if (!server.is_ok()) {
    spdlog::critical("{}", server.status().message());
    return 1;
  }
  if (!options.port_file.empty()) {
    // Written whole, then renamed: a script polling for the file never reads half a number. A
    // file that cannot be written stops the server: whoever waits for it would wait forever.
    const std::string tmp = options.port_file + ".tmp";
    bool written = false;
    {
      std::ofstream out(tmp);
      out << (*server)->port() << "\n";
      written = static_cast<bool>(out.flush());
    }
    if (!written || std::rename(tmp.c_str(), options.port_file.c_str()) != 0) {
      const int err = errno;
      std::remove(tmp.c_str());
      spdlog::critical("cannot write --port-file '{}': {}", options.port_file,
                       std::strerror(err != 0 ? err : EIO));
      (*server)->shutdown(std::chrono::milliseconds(0));
      (*server)->wait();
      return 1;
    }
  }

  int sig = 0;
  sigwait(&signals, &sig);
  spdlog::info("received {}, shutting down", sig == SIGINT ? "SIGINT" : "SIGTERM");
  const bool saved = (*server)->shutdown(
      std::chrono::milliseconds(static_cast<long>(options.shutdown_grace_s * 1000)));
  (*server)->wait();
  return saved ? 0 : 1;  // a final snapshot that failed loses sessions: say so to the supervisor
}
