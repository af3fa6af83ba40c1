// Status and Result: how core/ reports failure. core/ never lets an exception escape and never
// logs; every fallible function returns a Status or a Result<T> whose message names the offending
// field, element, line or byte offset.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace deform {

/// A short, closed set of failure categories. server/ maps each to one gRPC status code
/// (server/status_map.cpp is the only place that does).
enum class ErrorCode {
  Ok,
  InvalidArgument,     ///< the caller's input is wrong (bad file, index out of range, bad option)
  FailedPrecondition,  ///< the request is valid but not in this state (solve before factorize)
  NotFound,            ///< a named thing does not exist (session, group, method)
  ResourceExhausted,   ///< a size, count or memory limit would be exceeded
  NumericalFailure,    ///< a factorization or solve broke down on input that passed validation
  Cancelled,           ///< the caller asked to stop
  DataLoss,            ///< stored data is corrupt or truncated
  Unimplemented,       ///< the feature is not built in
  Unavailable,         ///< the service cannot take requests now (shutting down, restoring)
  Unauthenticated,     ///< the caller did not prove who it is
  PermissionDenied,    ///< the caller may not touch this (another client's session)
  AlreadyExists,       ///< the name asked for is taken (a proposed session id)
  Internal,            ///< a bug: an invariant did not hold
};

/// Short upper-case name of a code, as gRPC spells its nearest status ("INVALID_ARGUMENT").
const char* error_code_name(ErrorCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // ok
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status ok() { return {}; }
  bool is_ok() const { return code_ == ErrorCode::Ok; }
  explicit operator bool() const { return is_ok(); }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }
  /// "INVALID_ARGUMENT: face 12 references vertex 99 but the mesh has 40 vertices"
  std::string to_string() const;
  /// Returns a copy whose message is prefixed with `context: `.
  Status with_context(const std::string& context) const;

 private:
  ErrorCode code_ = ErrorCode::Ok;
  std::string message_;
};

inline Status invalid_argument(std::string m) {
  return {ErrorCode::InvalidArgument, std::move(m)};
}
inline Status failed_precondition(std::string m) {
  return {ErrorCode::FailedPrecondition, std::move(m)};
}
inline Status not_found(std::string m) {
  return {ErrorCode::NotFound, std::move(m)};
}
inline Status resource_exhausted(std::string m) {
  return {ErrorCode::ResourceExhausted, std::move(m)};
}
inline Status numerical_failure(std::string m) {
  return {ErrorCode::NumericalFailure, std::move(m)};
}
inline Status cancelled(std::string m) {
  return {ErrorCode::Cancelled, std::move(m)};
}
inline Status data_loss(std::string m) {
  return {ErrorCode::DataLoss, std::move(m)};
}
inline Status unimplemented(std::string m) {
  return {ErrorCode::Unimplemented, std::move(m)};
}
inline Status unavailable(std::string m) {
  return {ErrorCode::Unavailable, std::move(m)};
}
inline Status unauthenticated(std::string m) {
  return {ErrorCode::Unauthenticated, std::move(m)};
}
inline Status permission_denied(std::string m) {
  return {ErrorCode::PermissionDenied, std::move(m)};
}
inline Status already_exists(std::string m) {
  return Status(ErrorCode::AlreadyExists, std::move(m));
}
inline Status internal_error(std::string m) {
  return {ErrorCode::Internal, std::move(m)};
}

/// A value or the Status that explains why there is none.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}        // NOLINT(google-explicit-constructor)
  Result(Status status) : v_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    assert(!std::get<Status>(v_).is_ok() && "Result constructed from an ok Status");
  }

  bool is_ok() const { return v_.index() == 0; }
  explicit operator bool() const { return is_ok(); }
  const Status& status() const {
    static const Status kOk;
    return is_ok() ? kOk : std::get<Status>(v_);
  }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::variant<T, Status> v_;
};

}  // namespace deform

/// Propagates a failed Status from an expression returning Status.
#define DEFORM_RETURN_IF_ERROR(expr)                    \
  do {                                                  \
    ::deform::Status deform_status_ = (expr);           \
    if (!deform_status_.is_ok()) return deform_status_; \
  } while (0)

#define DEFORM_CONCAT_INNER_(a, b) a##b
#define DEFORM_CONCAT_(a, b) DEFORM_CONCAT_INNER_(a, b)
/// `DEFORM_ASSIGN_OR_RETURN(auto mesh, read_obj(bytes));`
#define DEFORM_ASSIGN_OR_RETURN(lhs, expr)                    \
  auto DEFORM_CONCAT_(deform_result_, __LINE__) = (expr);     \
  if (!DEFORM_CONCAT_(deform_result_, __LINE__).is_ok())      \
    return DEFORM_CONCAT_(deform_result_, __LINE__).status(); \
  lhs = std::move(DEFORM_CONCAT_(deform_result_, __LINE__)).value()
