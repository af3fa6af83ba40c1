#include "client/shape_commands.h"

#include <cstdio>
#include <functional>
#include <memory>

#include "io/asset.h"
#include "io/marker_pairs.h"
#include "io/mesh_io.h"

namespace deform::client {
namespace {

// A failed call, its status described (only the message is printed).
Status rpc_error(const std::string& call, const grpc::Status& s) {
  return Status(ErrorCode::Unavailable, call + ": " + describe(s));
}

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// One drive's answer: the frame's positions and what it cost.
struct Step {
  Eigen::MatrixX3d X;
  double round_trip_ms = 0;  // update sent -> its frame decoded
  double solve_ms = 0;       // the server's solve (SolveStats.solve_ms)
};

// Sends `u` and waits for the frame that includes it: drives are sent one at a time, since the
// newest update by arrival wins and an earlier one would be skipped.
Result<Step> drive_once(EditClient& edit, const v1::HandleUpdate& u) {
  const auto start = Clock::now();
  if (edit.send(u)) {
    ReceivedFrame f;
    while (edit.read(&f)) {
      if (!f.checksum_ok) return Status(ErrorCode::DataLoss, "a frame's checksum did not match");
      if (f.frame.sequence() < u.sequence()) continue;
      return Step{edit.positions(), ms_between(start, f.decoded), f.frame.stats().solve_ms()};
    }
  }
  return rpc_error("Edit", edit.finish());
}

// One session on `mesh_path` streamed by `steps` drives. `update(k, u)` fills drive k of
// update u; step k's positions are written over `mesh_path`'s file as outputs[k].
struct DrivenRun {
  std::string mesh_path;
  v1::CreateSessionHeader header;
  std::vector<AuxUpload> inputs;
  std::vector<std::string> labels, outputs;  // one per step
  std::function<Status(std::size_t k, v1::HandleUpdate& u)> update;
  bool keep = false;
};

Status run_driven(const ConnectOptions& connect, const DrivenRun& run) {
  DEFORM_ASSIGN_OR_RETURN(const MeshAsset asset, read_mesh_asset_file(run.mesh_path));
  MeshUpload mesh;
  if (auto s = load_upload(run.mesh_path, &mesh); !s.ok()) return rpc_error(run.mesh_path, s);
  DeformClient client(connect);
  v1::CreateSessionResponse created;
  const auto start = Clock::now();
  if (auto s = client.create_session(mesh, run.header, &created, 1u << 20, run.inputs); !s.ok())
    return rpc_error("CreateSession", s);
  const double create_ms = ms_between(start, Clock::now());
  std::fprintf(stderr, "session %s: %u vertices, %s; created in %.1f ms (precompute %.1f ms",
               created.session_id().c_str(), created.vertex_count(), created.method().c_str(),
               create_ms, created.timings().precompute_ms());
  const auto& figures = created.controls().precompute_figures();
  if (auto c = figures.find("correspondence_ms"); c != figures.end())
    std::fprintf(stderr, ", correspondence %.1f ms", c->second);
  std::fprintf(stderr, ", factorize %.1f ms)\n", created.timings().factorize_ms());
  Status status = [&]() -> Status {
    v1::Attach attach;
    attach.set_session_id(created.session_id());
    std::unique_ptr<EditClient> edit;
    if (auto s = EditClient::open(client, attach, &edit); !s.ok()) return rpc_error("Edit", s);
    double round_trip = 0, solve = 0;
    for (std::size_t k = 0; k < run.outputs.size(); ++k) {
      v1::HandleUpdate u;
      u.set_sequence(k + 1);
      DEFORM_RETURN_IF_ERROR(run.update(k, u));
      DEFORM_ASSIGN_OR_RETURN(const Step step, drive_once(*edit, u));
      if (step.X.rows() != vertex_count(asset.mesh))
        return internal_error("the frame's vertex count differs from the mesh file's");
      DEFORM_RETURN_IF_ERROR(write_mesh_asset_file(asset, step.X, run.outputs[k]));
      std::printf("%s -> %s: %.2f ms (server solve %.2f ms)\n", run.labels[k].c_str(),
                  run.outputs[k].c_str(), step.round_trip_ms, step.solve_ms);
      round_trip += step.round_trip_ms;
      solve += step.solve_ms;
    }
    const double n = static_cast<double>(run.outputs.size());
    std::printf("%zu frames: mean %.2f ms per frame (server solve %.2f ms)\n", run.outputs.size(),
                round_trip / n, solve / n);
    // Neither method iterates after its frame: the stream ends once half-closed.
    if (auto s = edit->finish(); !s.ok()) return rpc_error("Edit", s);
    return Status::ok();
  }();
  if (run.keep) {
    std::printf("kept session %s\n", created.session_id().c_str());
  } else if (auto s = client.close_session(created.session_id()); !s.ok() && status.is_ok()) {
    status = rpc_error("CloseSession", s);
  }
  return status;
}

std::string output_name(const std::string& prefix, std::size_t k, const std::string& extension) {
  return prefix + "-" + std::to_string(k) + "." + extension;
}

Result<AuxUpload> aux_upload(const std::string& role, const std::string& path) {
  AuxUpload in{role, {}};
  if (auto s = load_upload(path, &in.upload); !s.ok()) return rpc_error(path, s);
  return in;
}

Status run_transfer(const ConnectOptions& connect, const TransferCommand& c) {
  DEFORM_ASSIGN_OR_RETURN(const Mesh source, read_mesh_file(c.source_ref));
  DrivenRun run;
  run.mesh_path = c.target_ref;
  run.header.set_method("transfer");
  run.header.set_label("transfer " + c.source_ref + " -> " + c.target_ref);
  run.header.set_quantization(c.quantization);
  DEFORM_RETURN_IF_ERROR(add_markers("transfer", c.markers, run.header.mutable_markers()));
  DEFORM_ASSIGN_OR_RETURN(AuxUpload rest, aux_upload("source_rest", c.source_ref));
  run.inputs.push_back(std::move(rest));
  for (std::size_t k = 0; k < c.poses.size(); ++k) {
    run.labels.push_back(c.poses[k]);
    run.outputs.push_back(output_name(c.prefix, k, "obj"));
  }
  const int source_vertices = vertex_count(source);
  run.update = [&c, source_vertices](std::size_t k, v1::HandleUpdate& u) -> Status {
    DEFORM_ASSIGN_OR_RETURN(const Mesh pose, read_mesh_file(c.poses[k]));
    const Eigen::MatrixX3d& P = positions(pose);
    if (P.rows() != source_vertices) {
      return invalid_argument("pose '" + c.poses[k] + "' has " + std::to_string(P.rows()) +
                              " vertices; the source '" + c.source_ref + "' has " +
                              std::to_string(source_vertices));
    }
    auto* xyz = u.mutable_pose()->mutable_xyz();
    xyz->Reserve(static_cast<int>(3 * P.rows()));
    for (Eigen::Index i = 0; i < P.rows(); ++i)
      for (int a = 0; a < 3; ++a) xyz->Add(P(i, a));
    return Status::ok();
  };
  run.keep = c.keep;
  return run_driven(connect, run);
}

Status run_interpolate(const ConnectOptions& connect, const InterpolateCommand& c) {
  if (c.steps < 2) {
    return invalid_argument("--steps " + std::to_string(c.steps) +
                            ": give at least 2 (both ends count)");
  }
  DrivenRun run;
  run.mesh_path = c.mesh_a;
  run.header.set_method("interpolate");
  run.header.set_label("interpolate " + c.mesh_a + " -> " + c.mesh_b);
  run.header.set_quantization(c.quantization);
  DEFORM_ASSIGN_OR_RETURN(AuxUpload pose, aux_upload("pose", c.mesh_b));
  run.inputs.push_back(std::move(pose));
  std::vector<double> ts;
  for (int k = 0; k < c.steps; ++k) {
    // k / (N - 1), with the last exactly 1.
    ts.push_back(k == c.steps - 1 ? 1.0 : static_cast<double>(k) / (c.steps - 1));
    char label[32];
    std::snprintf(label, sizeof label, "t = %.6g", ts.back());
    run.labels.emplace_back(label);
    run.outputs.push_back(output_name(c.prefix, static_cast<std::size_t>(k), c.extension));
  }
  run.update = [ts](std::size_t k, v1::HandleUpdate& u) {
    u.set_parameter(ts[k]);
    return Status::ok();
  };
  run.keep = c.keep;
  return run_driven(connect, run);
}

// --out, --quantization and --keep of a command that streams one session into files.
void add_session_flags(CLI::App& app, const char* out_help, std::string& prefix,
                       double& quantization, bool& keep) {
  app.add_option("--out", prefix, out_help)->capture_default_str();
  app.add_option("--quantization", quantization,
                 "frame grid step as a fraction of the mesh's bounding-box diagonal; the files "
                 "written are on that grid (0 = the server's default, 2^-14; e.g. 1e-8 for "
                 "near-exact output)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--keep", keep, "keep the session open afterwards (prints its id)");
}

}  // namespace

const char* const kMarkersHelp =
    "marker pairs, a .cons file (first line the count, then 'a, b' per line, 0-based): each "
    "line 'source vertex, target vertex' in the method's words, as horse_camel.cons lists "
    "'horse, camel': transfer's source is source_rest and its target the mesh; register's "
    "source is the mesh and its target the input target";

Result<std::vector<std::pair<int, int>>> markers_for_method(const std::string& method,
                                                            const std::string& path) {
  if (method != "transfer" && method != "register") {
    return invalid_argument("--markers: method '" + method +
                            "' takes no markers (transfer and register do)");
  }
  using Pairs = std::vector<std::pair<int, int>>;
  DEFORM_ASSIGN_OR_RETURN(Pairs pairs, read_marker_pairs_file(path));
  if (method == "transfer")
    for (auto& [a, b] : pairs) std::swap(a, b);
  return pairs;
}

Status add_markers(const std::string& method, const std::string& path,
                   google::protobuf::RepeatedPtrField<v1::MarkerPair>* out) {
  if (path.empty()) return Status::ok();
  DEFORM_ASSIGN_OR_RETURN(const auto pairs, markers_for_method(method, path));
  for (const auto& [session, input] : pairs) {
    v1::MarkerPair* m = out->Add();
    m->set_session_vertex(static_cast<std::uint32_t>(session));
    m->set_input_vertex(static_cast<std::uint32_t>(input));
  }
  return Status::ok();
}

void add_shape_commands(CLI::App& app, ShapeCommands& out) {
  TransferCommand& t = out.transfer;
  t.app = app.add_subcommand(
      "transfer",
      "deformation transfer: carry each pose of a source onto a target over one session "
      "(method transfer: one correspondence and factorization, then one solve per pose); "
      "writes PREFIX-0.obj, PREFIX-1.obj, ... in the order of the poses and prints ms per pose");
  t.app->add_option("--source-ref", t.source_ref, "the source in its reference pose")
      ->required()
      ->check(CLI::ExistingFile);
  t.app->add_option("--target-ref", t.target_ref, "the target in its reference pose (the mesh)")
      ->required()
      ->check(CLI::ExistingFile);
  t.app->add_option("--markers", t.markers, kMarkersHelp)->check(CLI::ExistingFile);
  add_session_flags(*t.app, "output prefix: PREFIX-k.obj for pose k (from 0)", t.prefix,
                    t.quantization, t.keep);
  t.app
      ->add_option("poses", t.poses,
                   "source poses (mesh files with the source's vertices, in its order)")
      ->required()
      ->check(CLI::ExistingFile);

  InterpolateCommand& i = out.interpolate;
  i.app = app.add_subcommand(
      "interpolate",
      "as-rigid-as-possible interpolation from MESH_A to MESH_B (the same vertices and elements) "
      "over one session (method interpolate): writes PREFIX-0 (t = 0, MESH_A) to PREFIX-(N-1) "
      "(t = 1, MESH_B), t = k / (N - 1)");
  i.app->add_option("mesh_a", i.mesh_a, "pose 0 (the session's mesh)")
      ->required()
      ->check(CLI::ExistingFile);
  i.app->add_option("mesh_b", i.mesh_b, "pose 1: MESH_A's vertices and elements at other positions")
      ->required()
      ->check(CLI::ExistingFile);
  i.app->add_option("--steps", i.steps, "N: frames written, both ends included (N >= 2)")
      ->required()
      ->check(CLI::Range(2, 100000));
  add_session_flags(*i.app, "output prefix: PREFIX-k.EXT for step k (from 0)", i.prefix,
                    i.quantization, i.keep);
  i.app
      ->add_option("--ext", i.extension,
                   "output format by extension (obj off ply stl mesh drc), written over MESH_A's "
                   "file")
      ->capture_default_str();
}

bool run_shape_commands(const ShapeCommands& commands, const ConnectOptions& connect, int* rc) {
  Status s;
  if (*commands.transfer.app) {
    s = run_transfer(connect, commands.transfer);
  } else if (*commands.interpolate.app) {
    s = run_interpolate(connect, commands.interpolate);
  } else {
    return false;
  }
  if (!s.is_ok()) std::fprintf(stderr, "error: %s\n", s.message().c_str());
  *rc = s.is_ok() ? 0 : 1;
  return true;
}

}  // namespace deform::client
