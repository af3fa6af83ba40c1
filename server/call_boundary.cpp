#include "server/call_boundary.h"

#include <spdlog/spdlog.h>

#include "server/status_map.h"

namespace deform::server {

grpc::Status finish_call(Metrics& metrics, std::string_view rpc, const Status& status,
                         std::string_view session) {
  if (!status.is_ok()) {
    metrics.count_rejected(error_code_name(status.code()));
    const bool server_fault = status.code() == ErrorCode::Internal ||
                              status.code() == ErrorCode::NumericalFailure ||
                              status.code() == ErrorCode::DataLoss;
    const auto level = server_fault ? spdlog::level::err : spdlog::level::info;
    if (session.empty()) {
      spdlog::log(level, "{} failed: {}", rpc, status.to_string());
    } else {
      spdlog::log(level, "{} session={} failed: {}", rpc, session, status.to_string());
    }
  }
  return to_grpc_status(status);
}

}  // namespace deform::server
