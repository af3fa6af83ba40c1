// The call boundary (server/call_boundary.h): what a handler throws becomes a status, and every
// failure that ends a call is mapped and counted in the rejected-requests metric.
#include "server/call_boundary.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "client/metrics_text.h"

namespace deform::server {
namespace {

TEST(CallBoundary, GuardedPassesStatusesThrough) {
  EXPECT_TRUE(guarded([] { return Status::ok(); }).is_ok());
  const Status s = guarded([] { return not_found("session 'x' does not exist"); });
  EXPECT_EQ(s.code(), ErrorCode::NotFound);
  EXPECT_EQ(s.message(), "session 'x' does not exist");
}

TEST(CallBoundary, GuardedTurnsExceptionsIntoStatuses) {
  const Status oom = guarded([]() -> Status { throw std::bad_alloc(); });
  EXPECT_EQ(oom.code(), ErrorCode::ResourceExhausted);
  EXPECT_EQ(oom.message(), "out of memory");
  const Status runtime = guarded([]() -> Status { throw std::runtime_error("boom"); });
  EXPECT_EQ(runtime.code(), ErrorCode::Internal);
  EXPECT_NE(runtime.message().find("boom"), std::string::npos);
  const Status other = guarded([]() -> Status { throw 42; });
  EXPECT_EQ(other.code(), ErrorCode::Internal);
}

std::string scrape(const Metrics& metrics) {
  std::string body, error;
  EXPECT_TRUE(client::fetch_metrics("127.0.0.1", metrics.port(), &body, &error)) << error;
  return body;
}

double rejected(const std::string& body, const std::string& code) {
  const std::string key = "deform_rejected_requests_total{code=\"" + code + "\"} ";
  const std::size_t at = body.find(key);
  return at == std::string::npos ? 0.0 : std::stod(body.substr(at + key.size()));
}

TEST(CallBoundary, FinishCallMapsAndCountsFailuresOnly) {
  Metrics metrics;
  std::string error;
  ASSERT_TRUE(metrics.serve("127.0.0.1:0", &error)) << error;

  EXPECT_TRUE(finish_call(metrics, "GetSession", Status::ok()).ok());
  const grpc::Status nf = finish_call(metrics, "GetSession", not_found("no such session"));
  EXPECT_EQ(nf.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(nf.error_message(), "no such session");
  const grpc::Status in =
      finish_call(metrics, "Edit", numerical_failure("diverged"), "0123456789abcdef");
  EXPECT_EQ(in.error_code(), grpc::StatusCode::INTERNAL);
  (void)finish_call(metrics, "Edit", not_found("gone"), "0123456789abcdef");

  const std::string body = scrape(metrics);
  EXPECT_EQ(rejected(body, error_code_name(ErrorCode::NotFound)), 2.0) << body;
  EXPECT_EQ(rejected(body, error_code_name(ErrorCode::NumericalFailure)), 1.0) << body;
  EXPECT_EQ(rejected(body, "OK"), 0.0);
}

}  // namespace
}  // namespace deform::server
