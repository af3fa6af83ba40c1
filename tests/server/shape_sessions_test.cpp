// Shape-to-shape sessions on a real server on loopback.
// Marker pairs over the wire (CreateSessionHeader.markers, DeformRequest.markers), with the
// paper's horse -> camel transfer (../shared/meshes/transfer): the session built with the 107
// markers carries a horse pose onto the camel as the core does with the same markers, a restart
// keeps the markers (the restored session rebuilds the same correspondence), and bad markers are
// INVALID_ARGUMENT naming the pair, refused by methods that take none.
// Register's convergence streamed over Edit: one outer iteration per frame, the total never
// rising at a fixed weight, the last frame the core's answer after as many iterations.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <numeric>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "core/deform/deform_test_util.h"
#include "io/marker_pairs.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "mesh/repair.h"
#include "mesh/validate.h"
#include "server_test_util.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform::testing {
namespace {

namespace v1 = ::deform::v1;

using Markers = std::vector<std::pair<int, int>>;

std::string transfer_path(const std::string& name) {
  return shared_path("meshes/transfer/" + name);
}

client::MeshUpload upload(const std::string& path) {
  client::MeshUpload up;
  const grpc::Status s = client::load_upload(path, &up);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return up;
}

TriangleMesh load(const std::string& name) {
  auto m = read_mesh_file(transfer_path(name));
  EXPECT_TRUE(m.is_ok()) << m.status().to_string();
  return m.is_ok() ? std::get<TriangleMesh>(m.value()) : TriangleMesh{};
}

// horse_camel.cons lists (horse, camel) = (source, target); the wire's order is (session
// vertex, input vertex) = (camel, horse).
Markers camel_horse_markers() {
  auto file = read_marker_pairs_file(transfer_path("horse_camel.cons"));
  EXPECT_TRUE(file.is_ok()) << file.status().to_string();
  Markers out;
  if (file.is_ok())
    for (const auto& [horse, camel] : *file) out.emplace_back(camel, horse);
  return out;
}

void add_markers(const Markers& markers, google::protobuf::RepeatedPtrField<v1::MarkerPair>* out) {
  for (const auto& [s, i] : markers) {
    v1::MarkerPair* m = out->Add();
    m->set_session_vertex(static_cast<std::uint32_t>(s));
    m->set_input_vertex(static_cast<std::uint32_t>(i));
  }
}

v1::Positions pose_of(const Eigen::MatrixX3d& P) {
  v1::Positions out;
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    for (int c = 0; c < 3; ++c) out.add_xyz(P(i, c));
  return out;
}

v1::CreateSessionHeader transfer_header(const Markers& markers) {
  v1::CreateSessionHeader h;
  h.set_method("transfer");
  add_markers(markers, h.mutable_markers());
  return h;
}

std::vector<client::AuxUpload> horse_input() {
  return {client::AuxUpload{"source_rest", upload(transfer_path("horse_ref.obj"))}};
}

// Streams one pose and returns the frame answering it (quantized positions).
Eigen::MatrixX3d frame_for_pose(DeformClient& c, const std::string& id, const Eigen::MatrixX3d& P) {
  std::unique_ptr<EditClient> edit;
  EXPECT_TRUE(open_edit(c, id, &edit).ok());
  if (!edit) return {};
  v1::HandleUpdate u;
  u.set_sequence(1);
  *u.mutable_pose() = pose_of(P);
  EXPECT_TRUE(edit->send(u));
  ReceivedFrame f;
  while (edit->read(&f)) {
    EXPECT_TRUE(f.checksum_ok);
    if (f.frame.sequence() >= 1) break;
  }
  Eigen::MatrixX3d X = edit->positions();
  edit->cancel();
  return X;
}

class ShapeMarkers : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (shared_path("meshes/transfer/camel_ref.obj").empty()) return;
    // The camel as the server accepts it: its 14 duplicate faces dropped (README
    // "Definitions"; repair_for_editing is the server's treatment).
    camel_ = new TriangleMesh(load("camel_ref.obj"));
    repair_for_editing(*camel_, validate_mesh(*camel_));
    EXPECT_EQ(camel_->face_count(), 43800);
    horse_ = new TriangleMesh(load("horse_ref.obj"));
    pose_ = new Eigen::MatrixX3d(load("horse-04.obj").V);
    markers_ = new Markers(camel_horse_markers());
    // The core's answer with the same markers: prepare_model as a session builds it.
    ModelInputs in;
    in.source_rest = horse_;
    in.markers = markers_;
    Rig r = rig_of(prepare_model("transfer", Mesh{*camel_}, {}, in));
    if (!r.deformer) return;
    SolveOptions o;
    o.drive.kind = Drive::Kind::Pose;
    o.drive.pose = pose_;
    core_ = new Eigen::MatrixX3d(Eigen::MatrixX3d::Zero(camel_->vertex_count(), 3));
    auto s = r.deformer->solve(Eigen::MatrixX3d(0, 3), *core_, o, *r.state);
    EXPECT_TRUE(s.is_ok()) << s.status().to_string();
  }
  static void TearDownTestSuite() {
    delete camel_;
    delete horse_;
    delete pose_;
    delete markers_;
    delete core_;
  }
  void SetUp() override {
    DEFORM_REQUIRE_SHARED("meshes/transfer/camel_ref.obj");
    ASSERT_TRUE(core_) << "the core's transfer failed";
  }

  static server::ServerOptions options() {
    server::ServerOptions o;
    o.solver_threads = 2;
    return o;
  }

  static TriangleMesh* camel_;
  static TriangleMesh* horse_;
  static Eigen::MatrixX3d* pose_;
  static Markers* markers_;
  static Eigen::MatrixX3d* core_;
};
TriangleMesh* ShapeMarkers::camel_ = nullptr;
TriangleMesh* ShapeMarkers::horse_ = nullptr;
Eigen::MatrixX3d* ShapeMarkers::pose_ = nullptr;
Markers* ShapeMarkers::markers_ = nullptr;
Eigen::MatrixX3d* ShapeMarkers::core_ = nullptr;

// One Deform call carries doubles: the server's positions are the core's to 1e-9.
TEST_F(ShapeMarkers, DeformWithMarkersGivesTheCoresTransfer) {
  auto server = start_server(options());
  ASSERT_TRUE(server);
  auto c = connect_to(*server);
  v1::DeformRequest req;
  req.set_format(v1::MESH_FORMAT_OBJ);
  req.set_mesh(upload(transfer_path("camel_ref.obj")).bytes);
  req.set_method("transfer");
  v1::AuxFile* horse = req.add_inputs();
  horse->set_role("source_rest");
  horse->set_format(v1::MESH_FORMAT_OBJ);
  horse->set_data(upload(transfer_path("horse_ref.obj")).bytes);
  add_markers(*markers_, req.mutable_markers());
  *req.mutable_pose() = pose_of(*pose_);
  v1::DeformResponse out;
  const grpc::Status s = c->deform(req, &out);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(out.positions_size(), 3 * camel_->vertex_count());
  double err = 0, moved = 0;
  for (int i = 0; i < camel_->vertex_count(); ++i) {
    for (int k = 0; k < 3; ++k) {
      err = std::max(err, std::abs(out.positions(3 * i + k) - (*core_)(i, k)));
      moved = std::max(moved, std::abs(out.positions(3 * i + k) - camel_->V(i, k)));
    }
  }
  EXPECT_LT(err, 1e-9);
  EXPECT_GT(moved, 0.05);  // the pose did move the camel (diagonal 1.4)
}

// A session created with the markers streams the core's transfer (up to the frame grid), and
// after a restart from its snapshot the restored session (which needs the markers to rebuild
// its correspondence: the meshes' triangles differ) streams the same frame.
TEST_F(ShapeMarkers, ASessionWithMarkersStreamsTheCoresTransferAndSurvivesARestart) {
  TempDir dir("markers-snapshot");
  server::ServerOptions o = options();
  o.data_dir = dir.path();
  std::string id;
  Eigen::MatrixX3d before;
  {
    auto server = start_server(o);
    ASSERT_TRUE(server);
    auto c = connect_to(*server);
    v1::CreateSessionResponse r;
    const grpc::Status s =
        c->create_session(upload(transfer_path("camel_ref.obj")), transfer_header(*markers_), &r,
                          1u << 20, horse_input());
    ASSERT_TRUE(s.ok()) << s.error_message();
    id = r.session_id();
    EXPECT_EQ(r.controls().precompute_figures().count("closest_distance"), 1u)
        << "the correspondence phase ran (not the one-to-one rule)";
    before = frame_for_pose(*c, id, *pose_);
    ASSERT_EQ(before.rows(), camel_->vertex_count());
    const double half_step = 0.5 * r.grid().step();
    EXPECT_LE((before - *core_).cwiseAbs().maxCoeff(), half_step * (1 + 1e-9) + 1e-12);
    EXPECT_TRUE(server->shutdown(std::chrono::milliseconds(500)));
  }
  auto server = start_server(o);
  ASSERT_TRUE(server);
  auto c = connect_to(*server);
  ASSERT_TRUE(wait_until_serving(*c, 600));
  std::unique_ptr<EditClient> edit;
  const grpc::Status attached = open_edit(*c, id, &edit);
  ASSERT_TRUE(attached.ok()) << attached.error_message();
  ReceivedFrame f;
  ASSERT_TRUE(edit->read(&f));  // the restored pose's keyframe
  EXPECT_EQ(edit->positions(), before);
  edit->cancel();
  EXPECT_TRUE(server->shutdown(std::chrono::milliseconds(500)));
}

TEST_F(ShapeMarkers, BadMarkersAreInvalidArgumentNamingThePair) {
  auto server = start_server(options());
  ASSERT_TRUE(server);
  auto c = connect_to(*server);
  auto expect_invalid = [](const grpc::Status& s, const std::string& needle) {
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_NE(s.error_message().find(needle), std::string::npos) << s.error_message();
  };
  const client::MeshUpload camel = upload(transfer_path("camel_ref.obj"));
  v1::CreateSessionResponse r;
  // A horse id past the horse's 8431 vertices, and a camel id past the camel's 21887.
  Markers bad = *markers_;
  bad[5].second = 8431;
  expect_invalid(c->create_session(camel, transfer_header(bad), &r, 1u << 20, horse_input()),
                 "marker 5 (" + std::to_string(bad[5].first) + ", 8431): input vertex 8431");
  bad = *markers_;
  bad[0].first = 1 << 30;
  expect_invalid(c->create_session(camel, transfer_header(bad), &r, 1u << 20, horse_input()),
                 "marker 0 (1073741824, ");
  // The one-shot call checks them the same way.
  v1::DeformRequest req;
  req.set_format(v1::MESH_FORMAT_OBJ);
  req.set_mesh(camel.bytes);
  req.set_method("transfer");
  v1::AuxFile* horse = req.add_inputs();
  horse->set_role("source_rest");
  horse->set_format(v1::MESH_FORMAT_OBJ);
  horse->set_data(upload(transfer_path("horse_ref.obj")).bytes);
  add_markers({{0, 9000}}, req.mutable_markers());
  *req.mutable_pose() = pose_of(*pose_);
  v1::DeformResponse out;
  expect_invalid(c->deform(req, &out), "marker 0 (0, 9000)");
  // A method that takes no markers refuses them with the header, before any upload is read.
  v1::CreateSessionHeader h;
  h.set_method("interpolate");
  add_markers({{0, 0}}, h.mutable_markers());
  expect_invalid(c->create_session(camel, h, &r, 1u << 20, {client::AuxUpload{"pose", camel}}),
                 "method 'interpolate' takes no markers");
  // Markers are not an auxiliary upload.
  expect_invalid(c->create_session(camel, transfer_header({}), &r, 1u << 20,
                                   {horse_input()[0], client::AuxUpload{"markers", camel}}),
                 "markers field");
}

// ListMethods says who takes markers: transfer and register, as optional inputs.
TEST(ShapeMarkersListed, ListMethodsTellsWhichMethodsTakeMarkers) {
  server::ServerOptions o;
  o.solver_threads = 1;
  auto server = start_server(o);
  ASSERT_TRUE(server);
  auto c = connect_to(*server);
  v1::ListMethodsResponse r;
  ASSERT_TRUE(c->list_methods(&r).ok());
  std::vector<std::string> taking;
  for (const v1::Method& m : r.methods())
    for (const std::string& i : m.optional_inputs())
      if (i == "markers") taking.push_back(m.name());
  std::sort(taking.begin(), taking.end());
  EXPECT_EQ(taking, (std::vector<std::string>{"register", "transfer"}));
}

// Register over Edit: a drive of parameter 1 is one outer iteration per solve, and the session
// keeps solving (refinement frames, one iteration each) until the fit converges or the
// server's refinement budget is spent. With no rejection (max_distance 0, max_normal_angle 180)
// and point-to-point matching, each iteration is an exact block minimization, so the total
// (SolveStats.energy) never increases while the weight stays (registration.h); the weight
// changes every stage_iterations iterations. The last frame is the core's fit after the same
// number of iterations, up to the frame grid.
TEST(ShapeRegister, StreamsOneOuterIterationPerFrameAndConvergesToTheCoresFit) {
  TriangleMesh mesh = icosphere(3);
  mesh.V = mesh.V * Eigen::Vector3d(1.0, 0.7, 0.5).asDiagonal();
  // The target: the mesh bent about y, twisted about x and moved (smooth, non-rigid).
  TriangleMesh target = mesh;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    const Eigen::Vector3d p = mesh.V.row(v);
    const Eigen::Vector3d q = Eigen::AngleAxisd(0.4 * p.x(), Eigen::Vector3d::UnitX()) * p;
    target.V.row(v) = (q + Eigen::Vector3d(0.05, 0.0, 0.15 * p.x() * p.x() + 0.02)).transpose();
  }
  const MethodOptions options = {{"stages", "2"},           {"stage_iterations", "3"},
                                 {"max_distance", "0"},     {"max_normal_angle", "180"},
                                 {"tolerance", "1e-3"},     {"stiffness", "1"},
                                 {"stiffness_final", "0.1"}};
  const int kStageIterations = 3, kStages = 2, kBudget = 24;
  server::ServerOptions o;
  o.solver_threads = 2;
  o.stream.refine_max_iterations = kBudget;
  auto server = start_server(o);
  ASSERT_TRUE(server);
  auto c = connect_to(*server);
  v1::CreateSessionHeader h;
  h.set_method("register");
  h.set_quantization(1e-7);
  for (const auto& [k, v] : options) (*h.mutable_options())[k] = v;
  v1::CreateSessionResponse r;
  const grpc::Status created = c->create_session(
      file_upload(Mesh(mesh), MeshFormat::Obj, v1::MESH_FORMAT_OBJ), h, &r, 1u << 20,
      {client::AuxUpload{"target",
                         file_upload(Mesh(target), MeshFormat::Obj, v1::MESH_FORMAT_OBJ)}});
  ASSERT_TRUE(created.ok()) << created.error_message();
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(open_edit(*c, r.session_id(), &edit).ok());
  // A watchdog: a stream that stops short of the expected end fails instead of hanging.
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::thread watchdog([&] {
    std::unique_lock lock(mu);
    if (!cv.wait_for(lock, std::chrono::seconds(120), [&] { return done; })) edit->cancel();
  });
  v1::HandleUpdate u;
  u.set_sequence(1);
  u.set_parameter(1);
  ASSERT_TRUE(edit->send(u));
  // Each frame after the update: (iterations so far, its energy).
  std::vector<std::pair<int, double>> frames;
  int iterations = 0;
  bool converged = false;
  ReceivedFrame f;
  while (!converged && iterations < 1 + kBudget && edit->read(&f)) {
    ASSERT_TRUE(f.checksum_ok);
    if (f.frame.sequence() < 1) continue;  // the attach keyframe (rest)
    EXPECT_EQ(f.frame.stats().iterations(), 1u) << "frame " << frames.size();
    iterations += static_cast<int>(f.frame.stats().iterations());
    frames.emplace_back(iterations, f.frame.stats().energy());
    converged = f.frame.stats().converged();
  }
  const Eigen::MatrixX3d last = edit->positions();
  {
    std::lock_guard lock(mu);
    done = true;
  }
  cv.notify_one();
  watchdog.join();
  edit->cancel();
  ASSERT_GE(frames.size(), 8u) << "the fit was not streamed frame by frame";
  auto stage = [&](int k) { return std::min(k / kStageIterations, kStages - 1); };  // 0-based k
  int compared = 0;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const int k = frames[i].first - 1, prev = frames[i - 1].first - 1;
    if (stage(k) != stage(prev)) continue;
    EXPECT_LE(frames[i].second, frames[i - 1].second * (1 + 1e-12))
        << "iteration " << k << " raised the total at a fixed weight";
    ++compared;
  }
  EXPECT_GE(compared, 5);
  EXPECT_LT(frames.back().second, 0.5 * frames.front().second) << "the fit did not progress";

  // The core: the same options, the same number of outer iterations in one solve.
  ModelInputs in;
  in.target = &target;
  Rig core = rig_of(prepare_model("register", Mesh{mesh}, options, in));
  ASSERT_TRUE(core.deformer);
  SolveOptions so;
  so.drive.kind = Drive::Kind::Parameter;
  so.drive.parameter = iterations;
  Eigen::MatrixX3d X = mesh.V;
  auto report = core.deformer->solve(Eigen::MatrixX3d(0, 3), X, so, *core.state);
  ASSERT_TRUE(report.is_ok()) << report.status().to_string();
  EXPECT_EQ(report->iterations, iterations);
  EXPECT_NEAR(report->energy, frames.back().second, 1e-12 * std::abs(report->energy));
  ASSERT_EQ(last.rows(), X.rows());
  EXPECT_LE((last - X).cwiseAbs().maxCoeff(), 0.5 * r.grid().step() * (1 + 1e-9) + 1e-12);
}

// Register's markers over Deform, in the wire's order (session vertex, target vertex): the
// target is the mesh turned and moved with its vertices listed in another order, so only the
// right pairs pull each vertex toward its own image. The one-shot answer is the core's with the
// same pairs (to 1e-9), and the marked vertices end near their images.
TEST(ShapeRegister, DeformWithMarkersFitsThePairsInTheWiresOrder) {
  TriangleMesh mesh = icosphere(2);
  mesh.V = mesh.V * Eigen::Vector3d(1.0, 0.7, 0.5).asDiagonal();
  const int n = mesh.vertex_count();
  // perm[k]: the mesh vertex listed k-th in the target.
  std::vector<int> perm(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) perm[static_cast<std::size_t>(k)] = (7 * k + 3) % n;
  ASSERT_EQ(std::gcd(7, n), 1);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()).matrix();
  TriangleMesh target;
  target.V.resize(n, 3);
  std::vector<int> where(static_cast<std::size_t>(n));  // target index of mesh vertex i
  for (int k = 0; k < n; ++k) {
    const int i = perm[static_cast<std::size_t>(k)];
    target.V.row(k) =
        (R * mesh.V.row(i).transpose() + Eigen::Vector3d(0.1, -0.05, 0.2)).transpose();
    where[static_cast<std::size_t>(i)] = k;
  }
  target.F = mesh.F;
  for (Eigen::Index f = 0; f < target.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) target.F(f, c) = where[static_cast<std::size_t>(mesh.F(f, c))];
  Markers markers;
  for (int i = 0; i < n; i += 4) markers.emplace_back(i, where[static_cast<std::size_t>(i)]);
  const MethodOptions options = {{"matching", "markers"}, {"stages", "1"}, {"stiffness", "0.1"}};

  server::ServerOptions o;
  o.solver_threads = 1;
  auto server = start_server(o);
  ASSERT_TRUE(server);
  auto c = connect_to(*server);
  v1::DeformRequest req;
  req.set_format(v1::MESH_FORMAT_OBJ);
  req.set_mesh(file_upload(Mesh(mesh), MeshFormat::Obj, v1::MESH_FORMAT_OBJ).bytes);
  req.set_method("register");
  for (const auto& [k, v] : options) (*req.mutable_options())[k] = v;
  v1::AuxFile* t = req.add_inputs();
  t->set_role("target");
  t->set_format(v1::MESH_FORMAT_OBJ);
  t->set_data(file_upload(Mesh(target), MeshFormat::Obj, v1::MESH_FORMAT_OBJ).bytes);
  add_markers(markers, req.mutable_markers());
  req.set_parameter(10);
  v1::DeformResponse out;
  const grpc::Status s = c->deform(req, &out);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(out.positions_size(), 3 * n);
  Eigen::MatrixX3d X(n, 3);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) X(i, k) = out.positions(3 * i + k);

  ModelInputs in;
  in.target = &target;
  in.markers = &markers;
  Rig core = rig_of(prepare_model("register", Mesh{mesh}, options, in));
  ASSERT_TRUE(core.deformer);
  SolveOptions so;
  so.drive.kind = Drive::Kind::Parameter;
  so.drive.parameter = 10;
  Eigen::MatrixX3d Y = mesh.V;
  ASSERT_TRUE(core.deformer->solve(Eigen::MatrixX3d(0, 3), Y, so, *core.state).is_ok());
  EXPECT_LT((X - Y).cwiseAbs().maxCoeff(), 1e-9);

  double before = 0, after = 0;
  for (const auto& [i, k] : markers) {
    before += (mesh.V.row(i) - target.V.row(k)).norm();
    after += (X.row(i) - target.V.row(k)).norm();
  }
  EXPECT_LT(after, 0.1 * before) << "the marked vertices did not approach their images";
}

}  // namespace
}  // namespace deform::testing
