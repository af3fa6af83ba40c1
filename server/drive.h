// What drives a session's solves beside its group targets (HandleUpdate.drive,
// DeformRequest.drive), read from the wire and checked against the method once.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/v1/deform.pb.h"

namespace deform::server {

/// What drives a session's solves beside its targets (HandleUpdate.drive), held as the
/// session's newest: Drive::Kind::None, a parameter or a whole pose (shared, immutable).
struct SessionDrive {
  Drive::Kind kind = Drive::Kind::None;
  double parameter = 0;
  std::shared_ptr<const Eigen::MatrixX3d> pose;

  bool operator==(const SessionDrive& o) const {
    return kind == o.kind && parameter == o.parameter &&
           (pose == o.pose || (pose && o.pose && *pose == *o.pose));
  }
  /// The core's view, valid while this object lives.
  Drive view() const { return Drive{kind, parameter, pose.get()}; }
};

/// Reads a message's `drive` oneof (parameter or pose; HandleUpdate and DeformRequest share
/// it). Errors: InvalidArgument when `method` is not driven by it (naming its drives), for a
/// non-finite parameter, or a pose that is empty, not 3 numbers per vertex or not finite.
Result<SessionDrive> read_drive(bool has_parameter, double parameter, const v1::Positions* pose,
                                const std::string& method);

template <class Message>
Result<SessionDrive> read_drive(const Message& m, const std::string& method) {
  return read_drive(m.drive_case() == Message::kParameter, m.parameter(),
                    m.drive_case() == Message::kPose ? &m.pose() : nullptr, method);
}

}  // namespace deform::server
