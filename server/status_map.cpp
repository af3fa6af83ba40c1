#include "server/status_map.h"

namespace deform::server {

grpc::Status to_grpc_status(const Status& status) {
  grpc::StatusCode code = grpc::StatusCode::INTERNAL;
  switch (status.code()) {
    case ErrorCode::Ok: return grpc::Status::OK;
    case ErrorCode::InvalidArgument: code = grpc::StatusCode::INVALID_ARGUMENT; break;
    case ErrorCode::FailedPrecondition: code = grpc::StatusCode::FAILED_PRECONDITION; break;
    case ErrorCode::NotFound: code = grpc::StatusCode::NOT_FOUND; break;
    case ErrorCode::ResourceExhausted: code = grpc::StatusCode::RESOURCE_EXHAUSTED; break;
    case ErrorCode::NumericalFailure: code = grpc::StatusCode::INTERNAL; break;
    case ErrorCode::Cancelled: code = grpc::StatusCode::CANCELLED; break;
    case ErrorCode::DataLoss: code = grpc::StatusCode::DATA_LOSS; break;
    case ErrorCode::Unimplemented: code = grpc::StatusCode::UNIMPLEMENTED; break;
    case ErrorCode::Unavailable: code = grpc::StatusCode::UNAVAILABLE; break;
    case ErrorCode::Unauthenticated: code = grpc::StatusCode::UNAUTHENTICATED; break;
    case ErrorCode::PermissionDenied: code = grpc::StatusCode::PERMISSION_DENIED; break;
    case ErrorCode::AlreadyExists: code = grpc::StatusCode::ALREADY_EXISTS; break;
    case ErrorCode::Internal: code = grpc::StatusCode::INTERNAL; break;
  }
  std::string message = status.message();
  if (status.code() == ErrorCode::NumericalFailure) message = "numerical failure: " + message;
  return grpc::Status(code, message);
}

}  // namespace deform::server
