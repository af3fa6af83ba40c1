#include "server/auth.h"

#include <grpcpp/security/auth_context.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace deform::server {
namespace {

// Metadata the interceptor adds for the handlers (client-sent copies are removed first).
constexpr char kIdentityKey[] = "x-deform-verified-identity";
constexpr char kErrorKey[] = "x-deform-auth-error";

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
    key_ = kErrorKey;
    if (it == md.end()) {
      value_ = "missing 'authorization: Bearer TOKEN' metadata";
      return;
    }
    const std::string header(it->second.data(), it->second.size());
    static const std::string kBearer = "Bearer ";
    if (header.compare(0, kBearer.size(), kBearer) != 0) {
      value_ = "the authorization metadata is not 'Bearer TOKEN'";
      return;
    }
    const std::string* id = tokens_->identity(header.substr(kBearer.size()));
    if (!id) {
      value_ = "unknown bearer token";
      return;
    }
    key_ = kIdentityKey;
    value_ = *id;
  }

  std::shared_ptr<const TokenTable> tokens_;
  std::string key_, value_;  // must outlive the call: the metadata map refers to them
};

class AuthInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit AuthInterceptorFactory(std::shared_ptr<const TokenTable> tokens)
      : tokens_(std::move(tokens)) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    // Only the service's own calls need a caller; health checks and reflection stay open.
    if (std::string(info->method()).rfind("/deform.v1.", 0) != 0) return nullptr;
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
