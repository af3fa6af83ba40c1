#include "server/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <thread>

#include "server/auth.h"

namespace deform::server {

namespace {

Result<std::string> read_pem(const std::string& path, const char* flag) {
  std::ifstream in(path);
  if (!in) return invalid_argument(std::string(flag) + ": cannot open '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (ss.str().find("-----BEGIN") == std::string::npos) {
    return invalid_argument(std::string(flag) + ": '" + path + "' is not a PEM file");
  }
  return ss.str();
}

Result<std::shared_ptr<grpc::ServerCredentials>> server_credentials(
    const SecurityOptions& sec, std::shared_ptr<const TokenTable> tokens) {
  if (sec.tls_cert.empty() != sec.tls_key.empty()) {
    return invalid_argument("--tls-cert and --tls-key go together");
  }
  ServerCredentialsSpec spec;
  if (sec.tls_cert.empty()) {
    if (!sec.tls_client_ca.empty())
      return invalid_argument("--tls-client-ca (mutual TLS) needs --tls-cert and --tls-key");
  } else {
    DEFORM_ASSIGN_OR_RETURN(spec.cert, read_pem(sec.tls_cert, "--tls-cert"));
    DEFORM_ASSIGN_OR_RETURN(spec.key, read_pem(sec.tls_key, "--tls-key"));
    if (!sec.tls_client_ca.empty()) {
      DEFORM_ASSIGN_OR_RETURN(spec.client_ca, read_pem(sec.tls_client_ca, "--tls-client-ca"));
    }
  }
  // Tokens are checked by the credentials as soon as a call's headers arrive (see auth.h).
  auto credentials = make_server_credentials(spec, std::move(tokens));
  if (!credentials)
    return invalid_argument("gRPC cannot make the server credentials (TLS certificate or key?)");
  return credentials;
}

bool loopback(const std::string& address) {
  return address.rfind("127.", 0) == 0 || address.rfind("localhost:", 0) == 0 ||
         address.rfind("[::1]:", 0) == 0;
}

// HOST:PORT with a port gRPC would not misread: digits, at most 65535 (gRPC takes 99999 as
// 34463, and a missing port as 443). unix: addresses are gRPC's to check.
Status check_listen_address(const std::string& address) {
  if (address.rfind("unix:", 0) == 0) return Status::ok();
  const auto colon = address.rfind(':');
  const std::string port = colon == std::string::npos ? "" : address.substr(colon + 1);
  const bool digits = !port.empty() && port.size() <= 5 &&
                      port.find_first_not_of("0123456789") == std::string::npos;
  if (!digits || std::stoi(port) > 65535) {
    return invalid_argument("cannot listen on '" + address +
                            "': expected HOST:PORT with a port from 0 to 65535 (0 picks one)");
  }
  return Status::ok();
}

}  // namespace

Result<std::unique_ptr<DeformServer>> DeformServer::start(const ServerOptions& options) {
  DEFORM_RETURN_IF_ERROR(check_listen_address(options.address));
  std::unique_ptr<DeformServer> s(new DeformServer());
  std::shared_ptr<const TokenTable> tokens;
  if (!options.security.tokens_file.empty()) {
    DEFORM_ASSIGN_OR_RETURN(TokenTable t, TokenTable::load(options.security.tokens_file));
    tokens = std::make_shared<const TokenTable>(std::move(t));
  }
  DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials,
                          server_credentials(options.security, tokens));
  s->service_ = std::make_unique<DeformationService>(options, tokens != nullptr);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.address, credentials, &s->port_);
  // gRPC sets SO_REUSEPORT by default: a second deformd on a busy port would start and the
  // kernel would split connections between the two. Without it, that start fails.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  if (tokens) {
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
        interceptors;
    interceptors.push_back(make_auth_interceptor(tokens));
    builder.experimental().SetInterceptorCreators(std::move(interceptors));
  }
  if (!loopback(options.address) && options.security.tls_cert.empty()) {
    spdlog::warn("listening on {} without TLS: anyone who can reach it can use it; see --tls-cert",
                 options.address);
  }
  builder.RegisterService(s->service_.get());
  builder.SetMaxReceiveMessageSize(
      static_cast<int>(std::min<std::size_t>(options.limits.max_message_bytes, INT32_MAX)));
  builder.SetMaxSendMessageSize(-1);
  // Dead peers on long-lived Edit streams are found by keepalive pings.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 60'000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 20'000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10'000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  if (!options.metrics_address.empty()) {
    std::string error;
    if (!s->service_->metrics().serve(options.metrics_address, &error))
      return invalid_argument(error);
  }
  s->server_ = builder.BuildAndStart();
  if (!s->server_ || s->port_ == 0) {
    return invalid_argument("cannot listen on '" + options.address +
                            "' (address in use or invalid)");
  }
  const auto colon = options.address.rfind(':');
  s->host_ = colon == std::string::npos ? options.address : options.address.substr(0, colon);
  s->service_->set_listen_address(s->address());
  if (!options.replication.redis.empty()) {
    // Before the --data-dir restore: its sessions are adopted into Redis.
    std::string replica = options.replication.replica_id;
    if (replica.empty()) {
      char host[256] = {};
      ::gethostname(host, sizeof host - 1);
      replica = std::string(host) + ":" + std::to_string(s->port_);
    }
    DEFORM_RETURN_IF_ERROR(s->service_->start_replication(replica));
  }
  auto* health = s->server_->GetHealthCheckService();
  if (options.data_dir.empty()) {
    health->SetServingStatus(true);
    health->SetServingStatus("deform.v1.Deformation", true);
  } else {
    // NOT_SERVING until every snapshot is restored.
    health->SetServingStatus(false);
    health->SetServingStatus("deform.v1.Deformation", false);
    DeformServer* self = s.get();
    const Status r = s->service_->restore_async([self] {
      if (self->shut_down_) return;
      auto* h = self->server_->GetHealthCheckService();
      h->SetServingStatus(true);
      h->SetServingStatus("deform.v1.Deformation", true);
    });
    if (!r.is_ok()) return r;
  }
  spdlog::info("deformd listening on {}", s->address());
  if (s->service_->metrics().port() > 0) {
    spdlog::info("metrics on http://{}:{}/metrics", s->host_, s->service_->metrics().port());
  }
  return s;
}

DeformServer::~DeformServer() {
  (void)shutdown(std::chrono::milliseconds(0));
}

std::string DeformServer::address() const {
  return host_ + ":" + std::to_string(port_);
}

bool DeformServer::shutdown(std::chrono::milliseconds grace) {
  if (shut_down_ || !server_) return true;
  shut_down_ = true;
  auto* health = server_->GetHealthCheckService();
  health->SetServingStatus(false);
  health->SetServingStatus("deform.v1.Deformation", false);
  service_->begin_drain();
  // End the open Edit streams (a stream never ends by itself), then give the calls in flight
  // until the grace deadline. gRPC's own Shutdown would also wait out the deadline for idle
  // client connections, so it is called with a short deadline once nothing is in flight.
  for (const auto& session : service_->sessions().list()) {
    session->end_stream(unavailable("the server is shutting down"));
  }
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (service_->inflight() > 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (service_->inflight() > 0) {
    spdlog::warn("{} calls still in flight after the {} ms grace period; cancelling them",
                 service_->inflight(), grace.count());
  }
  // Solves still running (a long one-shot Deform) end after their current iteration, so that
  // their calls finish and Shutdown below returns.
  service_->solver_threads().stop_all();
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(50));
  const bool saved = service_->persist_all();
  // Then another replica takes the sessions over at once, not after their leases lapse.
  service_->release_leases();
  if (!saved)
    spdlog::error("deformd stopped, but a final snapshot could not be written");
  else
    spdlog::info("deformd stopped");
  return saved;
}

void DeformServer::wait() {
  if (server_) server_->Wait();
}

}  // namespace deform::server
