// The one boundary between the service's handlers and gRPC, for every call, unary and
// streaming: handler bodies run inside guarded(), and every call ends through finish_call().
#pragma once

#include <grpcpp/support/status.h>

#include <exception>
#include <new>
#include <string>
#include <string_view>

#include "common/status.h"
#include "server/metrics.h"

namespace deform::server {

/// Runs a handler body and returns its status; nothing it throws escapes (gRPC would answer
/// UNKNOWN, and a pool task would end the process): std::bad_alloc becomes ResourceExhausted
/// ("out of memory"), any other exception Internal naming it.
template <class Fn>
Status guarded(Fn&& fn) noexcept {
  try {
    return fn();
  } catch (const std::bad_alloc&) {
    return resource_exhausted("out of memory");
  } catch (const std::exception& e) {
    return internal_error(std::string("unexpected exception: ") + e.what());
  } catch (...) {
    return internal_error("unexpected exception");
  }
}

/// Every call ends here: a failure is logged once with the call's name (and session, when
/// known): at error level when it is the server's fault (Internal, NumericalFailure, DataLoss),
/// at info level otherwise; it is counted in the rejected-requests metric by code, and the
/// status is mapped to gRPC (status_map.h). OK passes through unlogged.
grpc::Status finish_call(Metrics& metrics, std::string_view rpc, const Status& status,
                         std::string_view session = {});

}  // namespace deform::server
