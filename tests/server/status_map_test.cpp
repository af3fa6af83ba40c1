// to_grpc_status (server/status_map.h): every core ErrorCode to the gRPC code the header lists,
// with the message kept.
#include "server/status_map.h"

#include <gtest/gtest.h>

#include <map>
#include <string>

namespace deform::server {
namespace {

// The table of status_map.h, written out independently of the switch in status_map.cpp.
const std::map<ErrorCode, grpc::StatusCode>& documented_codes() {
  using enum ErrorCode;
  using G = grpc::StatusCode;
  static const std::map<ErrorCode, grpc::StatusCode> table{
      {InvalidArgument, G::INVALID_ARGUMENT},
      {FailedPrecondition, G::FAILED_PRECONDITION},
      {NotFound, G::NOT_FOUND},
      {ResourceExhausted, G::RESOURCE_EXHAUSTED},
      {NumericalFailure, G::INTERNAL},
      {Cancelled, G::CANCELLED},
      {DataLoss, G::DATA_LOSS},
      {Unimplemented, G::UNIMPLEMENTED},
      {Unavailable, G::UNAVAILABLE},
      {Unauthenticated, G::UNAUTHENTICATED},
      {PermissionDenied, G::PERMISSION_DENIED},
      {AlreadyExists, G::ALREADY_EXISTS},
      {Internal, G::INTERNAL}};
  return table;
}

TEST(StatusMap, OkIsOk) {
  const grpc::Status g = to_grpc_status(Status::ok());
  EXPECT_TRUE(g.ok());
  EXPECT_EQ(g.error_code(), grpc::StatusCode::OK);
  EXPECT_EQ(g.error_message(), "");
}

TEST(StatusMap, EveryErrorCodeHasItsDocumentedGrpcCode) {
  // Every enumerator from the first error to Internal, the last one (common/status.h).
  const int last = static_cast<int>(ErrorCode::Internal);
  EXPECT_EQ(documented_codes().size(), static_cast<std::size_t>(last));
  for (int c = static_cast<int>(ErrorCode::Ok) + 1; c <= last; ++c) {
    const auto code = static_cast<ErrorCode>(c);
    const auto it = documented_codes().find(code);
    ASSERT_NE(it, documented_codes().end()) << error_code_name(code);
    const grpc::Status g = to_grpc_status(Status(code, "what went wrong"));
    EXPECT_FALSE(g.ok()) << error_code_name(code);
    EXPECT_EQ(g.error_code(), it->second) << error_code_name(code);
  }
}

TEST(StatusMap, TheMessageIsKept) {
  const std::string message = "face 12 references vertex 99 but the mesh has 40 vertices";
  for (const auto& [code, grpc_code] : documented_codes()) {
    const grpc::Status g = to_grpc_status(Status(code, message));
    if (code == ErrorCode::NumericalFailure) {
      // Mapped to INTERNAL like a bug, so the message says which it was.
      EXPECT_EQ(g.error_message(), "numerical failure: " + message);
    } else {
      EXPECT_EQ(g.error_message(), message) << error_code_name(code);
    }
  }
  // Also with context added on the way up, and with an empty message.
  const Status s = not_found("session 'abc'").with_context("Solve");
  EXPECT_EQ(to_grpc_status(s).error_message(), s.message());
  EXPECT_EQ(to_grpc_status(invalid_argument("")).error_message(), "");
  EXPECT_EQ(to_grpc_status(invalid_argument("")).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST(StatusMap, NumericalFailureIsToldApartFromABug) {
  const grpc::Status numeric = to_grpc_status(numerical_failure("pivot 3 is not positive"));
  const grpc::Status bug = to_grpc_status(internal_error("pivot 3 is not positive"));
  EXPECT_EQ(numeric.error_code(), bug.error_code());
  EXPECT_NE(numeric.error_message(), bug.error_message());
  EXPECT_NE(numeric.error_message().find("pivot 3 is not positive"), std::string::npos);
}

}  // namespace
}  // namespace deform::server
