#include "server/auth.h"

#include <grpc/grpc_security.h>
#include <grpcpp/security/auth_context.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>

namespace deform::server {
namespace {

// Metadata the interceptor adds for the handlers (client-sent copies are removed first).
constexpr char kIdentityKey[] = "x-deform-verified-identity";
constexpr char kErrorKey[] = "x-deform-auth-error";

// The verdict on a call's authorization metadata (nullptr when absent): nullptr and the
// identity, or the reason it is refused. Shared by the metadata processor (which refuses early)
// and the interceptor (which names the caller of each call).
const char* token_verdict(const TokenTable& tokens, const std::string* header,
                          std::string* identity) {
  if (!header) return "missing 'authorization: Bearer TOKEN' metadata";
  static const std::string kBearer = "Bearer ";
  if (header->compare(0, kBearer.size(), kBearer) != 0) {
    return "the authorization metadata is not 'Bearer TOKEN'";
  }
  const std::string* id = tokens.identity(header->substr(kBearer.size()));
  if (!id) return "unknown bearer token";
  *identity = *id;
  return nullptr;
}

bool is_service_method(const std::string& path) {
  return path.rfind("/deform.v1.", 0) == 0;
}

class AuthInterceptor final : public grpc::experimental::Interceptor {
 public:
  AuthInterceptor(std::shared_ptr<const TokenTable> tokens) : tokens_(std::move(tokens)) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::POST_RECV_INITIAL_METADATA)) {
      auto* md = methods->GetRecvInitialMetadata();
      for (auto it = md->begin(); it != md->end();) {
        const std::string key(it->first.data(), it->first.size());
        it = (key == kIdentityKey || key == kErrorKey) ? md->erase(it) : std::next(it);
      }
      verdict(*md);
      md->emplace(grpc::string_ref(key_), grpc::string_ref(value_));
    }
    methods->Proceed();
  }

 private:
  void verdict(const std::multimap<grpc::string_ref, grpc::string_ref>& md) {
    auto it = md.find("authorization");
    std::string header;
    if (it != md.end()) header.assign(it->second.data(), it->second.size());
    const char* error = token_verdict(*tokens_, it == md.end() ? nullptr : &header, &value_);
    key_ = error ? kErrorKey : kIdentityKey;
    if (error) value_ = error;
  }

  std::shared_ptr<const TokenTable> tokens_;
  std::string key_, value_;  // must outlive the call: the metadata map refers to them
};

// The early gate: gRPC core runs the credentials' metadata processor when a call's headers
// arrive, before the call is handed to the server (so before any message of it is read and
// buffered). A refusal there ends the call with UNAUTHENTICATED.
void process_auth_metadata(void* state, grpc_auth_context* /*context*/, const grpc_metadata* md,
                           size_t num_md, grpc_process_auth_metadata_done_cb cb, void* user_data) {
  const auto& tokens = *static_cast<const std::shared_ptr<const TokenTable>*>(state);
  std::string path, header;
  bool has_path = false, has_header = false;
  for (size_t i = 0; i < num_md; ++i) {
    const grpc_slice& k = md[i].key;
    const std::string key(reinterpret_cast<const char*>(GRPC_SLICE_START_PTR(k)),
                          GRPC_SLICE_LENGTH(k));
    const grpc_slice& v = md[i].value;
    if (key == ":path" && !has_path) {
      path.assign(reinterpret_cast<const char*>(GRPC_SLICE_START_PTR(v)), GRPC_SLICE_LENGTH(v));
      has_path = true;
    } else if (key == "authorization" && !has_header) {
      header.assign(reinterpret_cast<const char*>(GRPC_SLICE_START_PTR(v)), GRPC_SLICE_LENGTH(v));
      has_header = true;
    }
  }
  // Health checks and reflection stay open. A call without a path is no call of ours to allow.
  if (has_path && !is_service_method(path)) {
    cb(user_data, nullptr, 0, nullptr, 0, GRPC_STATUS_OK, nullptr);
    return;
  }
  std::string identity;
  const char* error = token_verdict(*tokens, has_header ? &header : nullptr, &identity);
  cb(user_data, nullptr, 0, nullptr, 0, error ? GRPC_STATUS_UNAUTHENTICATED : GRPC_STATUS_OK,
     error);
}

void destroy_auth_state(void* state) {
  delete static_cast<std::shared_ptr<const TokenTable>*>(state);
}

// grpc::ServerCredentials over core credentials, so that the core metadata processor can be set
// on insecure credentials too: grpc::InsecureServerCredentials() aborts in
// SetAuthMetadataProcessor (GPR_ASSERT(0) in gRPC 1.51), though core runs a processor on
// insecure connections as on TLS ones.
class CoreServerCredentials final : public grpc::ServerCredentials {
 public:
  CoreServerCredentials(const std::function<grpc_server_credentials*()>& make, bool insecure)
      : insecure_(insecure) {
    creds_ = make();  // after the base class has initialized gRPC
  }
  ~CoreServerCredentials() override {
    if (creds_) grpc_server_credentials_release(creds_);
  }
  bool valid() const { return creds_ != nullptr; }
  void set_tokens(std::shared_ptr<const TokenTable> tokens) {
    grpc_server_credentials_set_auth_metadata_processor(
        creds_, {process_auth_metadata, destroy_auth_state,
                 new std::shared_ptr<const TokenTable>(std::move(tokens))});
  }
  void SetAuthMetadataProcessor(
      const std::shared_ptr<grpc::AuthMetadataProcessor>& /*processor*/) override {
    spdlog::error("deformd's server credentials take no C++ AuthMetadataProcessor (ignored)");
  }

 private:
  int AddPortToServer(const std::string& addr, grpc_server* server) override {
    return grpc_server_add_http2_port(server, addr.c_str(), creds_);
  }
  bool IsInsecure() const override { return insecure_; }

  grpc_server_credentials* creds_ = nullptr;
  bool insecure_;
};

class AuthInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit AuthInterceptorFactory(std::shared_ptr<const TokenTable> tokens)
      : tokens_(std::move(tokens)) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    // Only the service's own calls need a caller; health checks and reflection stay open.
    if (!is_service_method(info->method())) return nullptr;
    return new AuthInterceptor(tokens_);
  }

 private:
  std::shared_ptr<const TokenTable> tokens_;
};

std::string metadata(const grpc::CallbackServerContext& context, const char* key, bool* found) {
  const auto& md = context.client_metadata();
  auto it = md.find(key);
  *found = it != md.end();
  return *found ? std::string(it->second.data(), it->second.size()) : std::string();
}

}  // namespace

Result<TokenTable> TokenTable::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) return not_found("cannot open the token file '" + path + "'");
  TokenTable t;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    std::string token, identity, extra;
    if (!(fields >> token)) continue;
    if (!(fields >> identity) || (fields >> extra)) {
      return invalid_argument(path + " line " + std::to_string(n) + ": expected 'TOKEN IDENTITY'");
    }
    if (token.size() < 16) {
      return invalid_argument(path + " line " + std::to_string(n) +
                              ": tokens must have at least 16 characters");
    }
    if (!t.tokens_.emplace(token, identity).second) {
      return invalid_argument(path + " line " + std::to_string(n) + ": the token is listed twice");
    }
  }
  if (t.tokens_.empty()) return invalid_argument(path + ": no tokens");
  t.index();
  return t;
}

TokenTable TokenTable::from_map(std::map<std::string, std::string> tokens) {
  TokenTable t;
  t.tokens_ = std::move(tokens);
  t.index();
  return t;
}

TokenTable::Digest TokenTable::digest(const std::string& token) {
  Digest d{};
  unsigned int n = 0;
  if (EVP_Digest(token.data(), token.size(), d.data(), &n, EVP_sha256(), nullptr) != 1 ||
      n != d.size()) {
    std::abort();  // OpenSSL's built-in SHA-256 does not fail; if it did, never fail open
  }
  return d;
}

void TokenTable::index() {
  digests_.clear();
  for (const auto& [token, id] : tokens_) digests_.emplace_back(digest(token), id);
}

const std::string* TokenTable::identity(const std::string& token) const {
  const Digest d = digest(token);
  const std::string* found = nullptr;
  for (const auto& [known, id] : digests_) {
    // Every entry is compared and the match is picked without a branch on the secret data.
    const bool equal = CRYPTO_memcmp(d.data(), known.data(), d.size()) == 0;
    found = equal ? &id : found;
  }
  return found;
}

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> make_auth_interceptor(
    std::shared_ptr<const TokenTable> tokens) {
  return std::make_unique<AuthInterceptorFactory>(std::move(tokens));
}

std::shared_ptr<grpc::ServerCredentials> make_server_credentials(
    const ServerCredentialsSpec& spec, std::shared_ptr<const TokenTable> tokens) {
  auto creds = std::make_shared<CoreServerCredentials>(
      [&spec]() -> grpc_server_credentials* {
        if (spec.cert.empty()) return grpc_insecure_server_credentials_create();
        grpc_ssl_pem_key_cert_pair pair{spec.key.c_str(), spec.cert.c_str()};
        return grpc_ssl_server_credentials_create_ex(
            spec.client_ca.empty() ? nullptr : spec.client_ca.c_str(), &pair, 1,
            spec.client_ca.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                   : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY,
            nullptr);
      },
      spec.cert.empty());
  if (!creds->valid()) return nullptr;
  if (tokens) creds->set_tokens(std::move(tokens));
  return creds;
}

Result<std::string> caller_identity(const grpc::CallbackServerContext& context,
                                    bool tokens_required) {
  if (tokens_required) {
    bool found = false;
    const std::string error = metadata(context, kErrorKey, &found);
    if (found) return unauthenticated(error);
    const std::string identity = metadata(context, kIdentityKey, &found);
    if (!found) return unauthenticated("the call was not authenticated");
    return identity;
  }
  const std::shared_ptr<const grpc::AuthContext> auth = context.auth_context();
  if (auth && auth->IsPeerAuthenticated()) {
    for (const char* property : {"x509_common_name", "x509_subject_alternative_name"}) {
      const auto values = auth->FindPropertyValues(property);
      if (!values.empty())
        return "cert:" + std::string(values.front().data(), values.front().size());
    }
  }
  return std::string();
}

Status check_owner(const std::string& session_id, const std::string& owner,
                   const std::string& caller) {
  if (owner == caller) return Status::ok();
  return permission_denied("session '" + session_id + "' belongs to another client");
}

}  // namespace deform::server
