// Who is calling. Optional bearer tokens, checked twice: by the server credentials' metadata
// processor when a call's headers arrive (a /deform.v1.* call without a known token is refused
// with UNAUTHENTICATED there, before any of its messages is read), and by a server interceptor
// that names the caller of each call for caller_identity() (the processor only sees the
// connection's auth context, shared by every call on it, so it cannot carry a per-call
// identity). Optional mutual TLS, whose client certificate names the caller when no token is
// required. A session belongs to the identity that created it.
#pragma once

#include <grpcpp/grpcpp.h>
#include <grpcpp/support/server_interceptor.h>

#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"

namespace deform::server {

/// Token -> identity. Loaded from a file of lines "TOKEN IDENTITY" ('#' starts a comment).
class TokenTable {
 public:
  /// Errors: NotFound (no file), InvalidArgument naming the line of a malformed entry or a
  /// repeated token.
  static Result<TokenTable> load(const std::string& path);
  static TokenTable from_map(std::map<std::string, std::string> tokens);
  bool empty() const { return tokens_.empty(); }
  /// The identity of a token, or nullptr. Not a map lookup, whose time would tell how much of
  /// a guess is right: the SHA-256 digest of `token` is compared with every known token's
  /// digest in constant time (CRYPTO_memcmp, all of them, no early exit), so the time depends
  /// neither on the token's bytes nor on its length matching.
  const std::string* identity(const std::string& token) const;

 private:
  using Digest = std::array<unsigned char, 32>;
  static Digest digest(const std::string& token);
  void index();

  std::map<std::string, std::string> tokens_;
  std::vector<std::pair<Digest, std::string>> digests_;  ///< SHA-256(token) -> identity
};

/// Creates the interceptor that checks `authorization: Bearer TOKEN` on /deform.v1.* calls and
/// records the verdict for caller_identity(). Health checks and reflection stay open.
std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> make_auth_interceptor(
    std::shared_ptr<const TokenTable> tokens);

/// What the server listens with: TLS when cert (and key) are set, client_ca requiring and
/// verifying client certificates (mutual TLS); PEM contents, not paths.
struct ServerCredentialsSpec {
  std::string cert, key, client_ca;
};

/// Server credentials, insecure or TLS, that refuse /deform.v1.* calls without a known bearer
/// token (when `tokens` is set) as soon as their headers arrive, with UNAUTHENTICATED and the
/// same messages as caller_identity(); health checks and reflection stay open. nullptr when gRPC
/// cannot make them.
std::shared_ptr<grpc::ServerCredentials> make_server_credentials(
    const ServerCredentialsSpec& spec, std::shared_ptr<const TokenTable> tokens);

/// The caller of a call. With tokens: the token's identity, or Unauthenticated (no token, a
/// malformed header, an unknown token). Without tokens: the mutual-TLS client certificate's
/// name when there is one, else "" (anonymous).
Result<std::string> caller_identity(const grpc::CallbackServerContext& context,
                                    bool tokens_required);

/// PermissionDenied unless `caller` owns the session.
Status check_owner(const std::string& session_id, const std::string& owner,
                   const std::string& caller);

}  // namespace deform::server
