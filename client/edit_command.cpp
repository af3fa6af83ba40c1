#include "client/edit_command.h"

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <numbers>

#include "client/replay.h"
#include "client/scenario.h"
#include "io/asset.h"
#include "io/mesh_io.h"

namespace deform::client {
namespace {

grpc::Status invalid(const std::string& message) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message);
}

// The single update of --group: the absolute affine map of the group's rest positions.
v1::HandleUpdate group_update(const EditCall& c, const Eigen::Vector3d& pivot) {
  const Eigen::Vector3d axis(c.axis[0], c.axis[1], c.axis[2]);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(c.rotate_deg * std::numbers::pi / 180.0, axis.normalized())
          .toRotationMatrix();
  Eigen::Vector3d t = pivot - R * pivot;
  if (!c.translate.empty()) t += Eigen::Vector3d(c.translate[0], c.translate[1], c.translate[2]);
  v1::HandleUpdate u;
  v1::GroupTarget* target = u.add_targets();
  target->set_group(c.group);
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) target->mutable_affine()->add_m(R(r, k));
    target->mutable_affine()->add_m(t[r]);
  }
  return u;
}

grpc::Status write_positions(const EditCall& c, const Eigen::MatrixX3d& X) {
  Status s;
  if (!c.mesh.empty()) {
    auto asset = read_mesh_asset_file(c.mesh);
    if (!asset.is_ok()) return invalid("--mesh: " + asset.status().to_string());
    if (vertex_count(asset->mesh) != X.rows()) {
      return invalid("--mesh '" + c.mesh + "' has " + std::to_string(vertex_count(asset->mesh)) +
                     " vertices, the session " + std::to_string(X.rows()));
    }
    s = write_mesh_asset_file(*asset, X, c.out);
  } else {
    TriangleMesh points;  // no faces: the session does not hand out its mesh
    points.V = X;
    s = write_mesh_file(Mesh(points), c.out);
  }
  if (!s.is_ok()) return grpc::Status(grpc::StatusCode::INTERNAL, s.to_string());
  return grpc::Status::OK;
}

}  // namespace

CLI::App* add_edit_command(CLI::App& app, EditCall& call) {
  CLI::App* edit = app.add_subcommand(
      "edit",
      "stream to an existing session: move one handle group (--group NAME --translate x,y,z "
      "[--rotate DEG --axis x,y,z --pivot x,y,z]) or play a scenario's frames (--scenario FILE); "
      "prints the solver's figures and the frame checksum of each answer");
  edit->add_option("session", call.session_id, "session id (deformctl create, sessions)")
      ->required();
  edit->add_option("--group", call.group, "handle group to move");
  edit->add_option("--translate", call.translate, "translation x,y,z")->delimiter(',')->expected(3);
  edit->add_option("--rotate", call.rotate_deg, "rotation in degrees about --axis through --pivot");
  edit->add_option("--axis", call.axis, "rotation axis x,y,z")
      ->delimiter(',')
      ->expected(3)
      ->capture_default_str();
  edit->add_option("--pivot", call.pivot,
                   "rotation centre x,y,z (default: the centre of the session's bounding box)")
      ->delimiter(',')
      ->expected(3);
  edit->add_option("--scenario", call.scenario,
                   "stream this scenario's frames instead (its groups must be the session's, "
                   "e.g. created with --groups-from)")
      ->check(CLI::ExistingFile);
  edit->add_option("--iterations", call.iterations, "iterations per frame (0 = the session's)")
      ->check(CLI::Range(0, 100'000));
  edit->add_option("--codec", call.codec, "frame codec")
      ->check(CLI::IsMember({"draco", "raw"}))
      ->capture_default_str();
  edit->add_option("--out", call.out,
                   "write the final positions (.obj .off .ply .stl .mesh .drc): with --mesh as "
                   "that file with new positions, else as points");
  edit->add_option("--mesh", call.mesh, "the session's mesh file, whose faces --out keeps")
      ->check(CLI::ExistingFile);
  edit->add_flag("--quiet", call.quiet, "print nothing but errors");
  return edit;
}

grpc::Status run_edit(const ConnectOptions& connect, const EditCall& c) {
  // Every flag is checked before the first call.
  if (c.scenario.empty() == c.group.empty())
    return invalid("give --group NAME (with --translate and/or --rotate) or --scenario FILE");
  if (!c.group.empty() && c.translate.empty() && c.rotate_deg == 0)
    return invalid("--group " + c.group + ": give --translate x,y,z and/or --rotate DEG");
  if (Eigen::Vector3d(c.axis[0], c.axis[1], c.axis[2]).norm() == 0)
    return invalid("--axis must not be zero");
  if (!c.out.empty()) {
    v1::MeshFormat format;
    if (grpc::Status s = mesh_format_of(c.out, &format); !s.ok()) return s;
  }
  std::vector<v1::HandleUpdate> updates;
  std::string what;
  if (!c.scenario.empty()) {
    auto scenario = load_scenario(c.scenario);
    if (!scenario.is_ok()) return invalid(scenario.status().to_string());
    if (grpc::Status s = check_scenario_frames(*scenario); !s.ok()) return s;
    for (int k = 0; k < static_cast<int>(scenario->frames.size()); ++k)
      updates.push_back(scenario_update(*scenario, k));
    what = "scenario " + scenario->name;
  }

  DeformClient client(connect);
  v1::SessionInfo info;
  if (grpc::Status s = client.get_session(c.session_id, &info); !s.ok()) return s;
  if (!c.group.empty()) {
    Eigen::Vector3d pivot;
    if (c.pivot.empty()) {
      const auto& box = info.bounding_box();
      pivot = 0.5 * Eigen::Vector3d(box.min().x() + box.max().x(), box.min().y() + box.max().y(),
                                    box.min().z() + box.max().z());
    } else {
      pivot = Eigen::Vector3d(c.pivot[0], c.pivot[1], c.pivot[2]);
    }
    updates.push_back(group_update(c, pivot));
    what = "group " + c.group;
  }
  // Sequences continue the session's, so that every answer is told apart from earlier frames.
  const std::uint64_t base = info.last_sequence();
  for (std::size_t k = 0; k < updates.size(); ++k) updates[k].set_sequence(base + k + 1);

  v1::Attach attach;
  attach.set_session_id(c.session_id);
  attach.set_iterations(static_cast<std::uint32_t>(std::max(0, c.iterations)));
  attach.set_codec(c.codec == "raw" ? v1::CODEC_RAW_FLOAT32 : v1::CODEC_DRACO);
  std::unique_ptr<EditClient> edit;
  if (grpc::Status s = EditClient::open(client, attach, &edit); !s.ok()) return s;

  std::vector<double> latency;
  ReceivedFrame f;
  int mismatches = 0;  // frames whose checksum failed (the client asks for a keyframe then)
  for (const v1::HandleUpdate& u : updates) {
    const auto sent = Clock::now();
    if (!edit->send(u)) return edit->finish();
    do {
      if (!edit->read(&f)) return edit->finish();
      if (!f.checksum_ok) ++mismatches;
    } while (f.frame.sequence() < u.sequence());
    latency.push_back(std::chrono::duration<double, std::milli>(f.decoded - sent).count());
    const v1::SolveStats& st = f.frame.stats();
    if (!c.quiet && updates.size() == 1) {
      std::printf(
          "session %s, %s: update %llu answered in %.2f ms: %u iterations, energy %.6g%s, solve "
          "%.2f ms; checksum %016llx %s\n",
          c.session_id.c_str(), what.c_str(), static_cast<unsigned long long>(u.sequence()),
          latency.back(), st.iterations(), st.energy(), st.converged() ? " (converged)" : "",
          st.solve_ms(), static_cast<unsigned long long>(f.frame.checksum()),
          f.checksum_ok ? "ok" : "MISMATCH");
    }
  }
  const Eigen::MatrixX3d X = edit->positions();
  if (grpc::Status s = edit->finish(); !s.ok()) return s;
  if (!c.quiet && updates.size() != 1) {
    const LatencySummary lat = summarize(latency);
    std::printf(
        "session %s, %s: %zu updates answered, latency p50 %.2f ms, p99 %.2f ms, max %.2f ms; "
        "final energy %.6g; last checksum %016llx %s; %d checksum mismatches\n",
        c.session_id.c_str(), what.c_str(), updates.size(), lat.p50, lat.p99, lat.max,
        f.frame.stats().energy(), static_cast<unsigned long long>(f.frame.checksum()),
        f.checksum_ok ? "ok" : "MISMATCH", mismatches);
  }
  // The final positions are only trustworthy when the last answer checked out.
  if (!f.checksum_ok)
    return grpc::Status(grpc::StatusCode::DATA_LOSS, "the last frame failed its checksum");
  if (!c.out.empty()) {
    if (grpc::Status s = write_positions(c, X); !s.ok()) return s;
    if (!c.quiet) std::printf("wrote %s\n", c.out.c_str());
  }
  return grpc::Status::OK;
}

}  // namespace deform::client
