// `deformctl edit ID`: streams to a session that already exists (made by `deformctl create`, a
// script or another client): one group moved by a translation and rotation, or a scenario's
// frames, over an Edit stream attached to it; prints each answer's solver figures and checksum.
#pragma once

#include <grpcpp/support/status.h>

#include <string>
#include <vector>

#include "client/client.h"

namespace CLI {
class App;
}

namespace deform::client {

struct EditCall {
  std::string session_id;
  /// One update: the handle group to move and its absolute motion from the rest pose (not
  /// cumulative): targets = R * (rest - pivot) + pivot + translate, R a rotation by rotate_deg
  /// about `axis`, the pivot by default the centre of the session's bounding box.
  std::string group;
  std::vector<double> translate;  ///< x,y,z; empty = no translation
  double rotate_deg = 0;
  std::vector<double> axis = {0, 0, 1};
  std::vector<double> pivot;  ///< empty: the bounding box centre (GetSession)
  /// Or a scenario whose frames are streamed closed loop (its groups must be the session's).
  std::string scenario;
  int iterations = 0;  ///< per frame; 0 = the session's option
  std::string codec = "draco";
  std::string out;   ///< write the final positions (.obj .off .ply .stl .mesh .drc)
  std::string mesh;  ///< the session's mesh file: --out then has its faces (else points only)
  bool quiet = false;
};

/// Registers the `edit` subcommand on `app`, filling `call`.
CLI::App* add_edit_command(CLI::App& app, EditCall& call);

/// Runs it. Errors: INVALID_ARGUMENT for bad flags (before any call), the server's status
/// otherwise (NOT_FOUND for an unknown session or group, FAILED_PRECONDITION...).
grpc::Status run_edit(const ConnectOptions& connect, const EditCall& call);

}  // namespace deform::client
