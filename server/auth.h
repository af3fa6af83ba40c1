// Who is calling. Optional bearer tokens, checked by a server interceptor on every
// deform.v1 call (gRPC's AuthMetadataProcessor is not used: Debian's gRPC ignores it on
// insecure channels); optional mutual TLS, whose client certificate names the caller when no
// token is required. A session belongs to the identity that created it.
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

/// The caller of a call. With tokens: the token's identity, or Unauthenticated (no token, a
/// malformed header, an unknown token). Without tokens: the mutual-TLS client certificate's
/// name when there is one, else "" (anonymous).
Result<std::string> caller_identity(const grpc::CallbackServerContext& context,
                                    bool tokens_required);

/// PermissionDenied unless `caller` owns the session.
Status check_owner(const std::string& session_id, const std::string& owner,
                   const std::string& caller);

}  // namespace deform::server
