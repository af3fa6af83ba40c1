// A running deformd: the gRPC server with the Deformation service, health checking and
// reflection. RunServer-style entry point kept apart from main() so tests start it in-process.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include "common/status.h"
#include "server/options.h"
#include "server/service.h"

namespace deform::server {

class DeformServer {
 public:
  /// Starts listening. Errors: InvalidArgument for an address that cannot be bound (named).
  static Result<std::unique_ptr<DeformServer>> start(const ServerOptions& options);
  DeformServer(const DeformServer&) = delete;
  DeformServer& operator=(const DeformServer&) = delete;
  ~DeformServer();

  /// The port actually bound (useful with port 0).
  int port() const { return port_; }
  /// "host:port" with the bound port.
  std::string address() const;
  DeformationService& service() { return *service_; }
  grpc::Server& grpc_server() { return *server_; }

  /// Graceful stop: health turns NOT_SERVING, new calls are refused, running calls get until
  /// `grace` to finish, then are cancelled. Idempotent.
  /// Returns false when a final snapshot (--data-dir) could not be written: the sessions
  /// not saved are lost, and deformd exits non-zero.
  bool shutdown(std::chrono::milliseconds grace);
  /// Blocks until the server has shut down.
  void wait();

 private:
  DeformServer() = default;

  std::unique_ptr<DeformationService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::string host_;
  int port_ = 0;
  std::atomic<bool> shut_down_{false};
};

}  // namespace deform::server
