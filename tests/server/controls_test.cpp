// Sessions moved through a control structure (a cage uploaded as an auxiliary input, a lattice
// in the header) over a real server on loopback: ListMethods tells what each method takes, the
// groups select control points, the Edit stream's targets move them, frames carry the mesh's
// vertices, snapshots keep the inputs, the one-shot Deform takes them too, and every misuse is
// a clear INVALID_ARGUMENT. The coordinates themselves are tested in tests/core/ffd.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <thread>

#include "ffd/mvc.h"
#include "mesh/primitives.h"
#include "server_test_util.h"
#include "support/temp_dir.h"

namespace deform::testing {
namespace {

namespace v1 = ::deform::v1;

// A sphere of radius 1 about the origin, inside the box cage [-2, 2]^3 (8 points, 12 outward
// triangles).
TriangleMesh sphere() {
  return icosphere(2);
}
TriangleMesh box_cage() {
  TriangleMesh c = cube_surface();
  c.V = (4.0 * c.V.array() - 2.0).matrix();
  return c;
}

client::MeshUpload obj(const TriangleMesh& m) {
  return file_upload(Mesh(m), MeshFormat::Obj, v1::MESH_FORMAT_OBJ);
}

v1::VertexGroup group(const std::string& name, v1::VertexGroup::Role role,
                      const std::vector<int>& ids) {
  v1::VertexGroup g;
  g.set_name(name);
  g.set_role(role);
  for (int i : ids) g.add_vertices(static_cast<std::uint32_t>(i));
  return g;
}

class ControlsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server::ServerOptions o;
    o.solver_threads = 2;
    server_ = start_server(o);
    ASSERT_TRUE(server_);
    client_ = connect_to(*server_);
  }

  grpc::Status create(const std::string& method, const TriangleMesh& mesh,
                      const std::vector<client::AuxUpload>& inputs,
                      const std::vector<v1::VertexGroup>& groups, v1::CreateSessionResponse* r,
                      const v1::Lattice* lattice = nullptr) {
    v1::CreateSessionHeader h;
    h.set_method(method);
    for (const auto& g : groups) *h.add_groups() = g;
    if (lattice) *h.mutable_lattice() = *lattice;
    return client_->create_session(obj(mesh), h, r, 1u << 20, inputs);
  }

  // Streams one update and returns the mesh positions of the frame that answers it.
  Eigen::MatrixX3d frame_after(const std::string& id, const v1::HandleUpdate& u) {
    std::unique_ptr<EditClient> edit;
    EXPECT_TRUE(open_edit(*client_, id, &edit).ok());
    if (!edit) return {};
    EXPECT_TRUE(edit->send(u));
    ReceivedFrame f;
    while (edit->read(&f)) {
      EXPECT_TRUE(f.checksum_ok);
      if (f.frame.sequence() >= u.sequence()) break;
    }
    Eigen::MatrixX3d X = edit->positions();
    edit->cancel();
    return X;
  }

  std::unique_ptr<server::DeformServer> server_;
  std::unique_ptr<DeformClient> client_;
};

std::vector<client::AuxUpload> cage_input(const TriangleMesh& cage) {
  return {client::AuxUpload{"cage", obj(cage)}};
}

TEST_F(ControlsTest, ListMethodsTellsWhatEachMethodSelectsAndTakes) {
  v1::ListMethodsResponse r;
  ASSERT_TRUE(client_->list_methods(&r).ok());
  std::map<std::string, const v1::Method*> by_name;
  for (const auto& m : r.methods()) by_name[m.name()] = &m;
  for (const char* name : {"mvc", "harmonic", "wachspress", "barycentric"}) {
    ASSERT_TRUE(by_name.count(name)) << name;
    EXPECT_EQ(by_name[name]->controls(), "cage") << name;
    ASSERT_EQ(by_name[name]->inputs_size(), 1) << name;
    EXPECT_EQ(by_name[name]->inputs(0), "cage");
  }
  ASSERT_TRUE(by_name.count("lattice"));
  EXPECT_EQ(by_name["lattice"]->controls(), "lattice");
  EXPECT_EQ(by_name["lattice"]->inputs_size(), 0);
  EXPECT_EQ(by_name["arap"]->controls(), "vertices");
  ASSERT_EQ(by_name["arap"]->drives_size(), 1);
  EXPECT_EQ(by_name["arap"]->drives(0), "targets");
}

TEST_F(ControlsTest, TranslatingTheWholeCageTranslatesTheMesh) {
  const TriangleMesh mesh = sphere();
  v1::CreateSessionResponse r;
  ASSERT_TRUE(create("mvc", mesh, cage_input(box_cage()),
                     {group("all", v1::VertexGroup::ROLE_HANDLE, {0, 1, 2, 3, 4, 5, 6, 7})}, &r)
                  .ok());
  EXPECT_EQ(r.vertex_count(), static_cast<std::uint32_t>(mesh.vertex_count()));
  EXPECT_EQ(r.controls().kind(), "cage");
  EXPECT_EQ(r.controls().point_count(), 8u);
  ASSERT_EQ(r.controls().rest_positions_size(), 24);
  EXPECT_EQ(r.controls().rest_positions(3), box_cage().V(1, 0));
  EXPECT_EQ(r.controls().precompute_figures().at("weights_bytes"), 8.0 * 8 * mesh.vertex_count());
  const Eigen::MatrixX3d X = frame_after(r.session_id(), translate_update(1, "all", 0.5));
  ASSERT_EQ(X.rows(), mesh.vertex_count());
  Eigen::MatrixX3d want = mesh.V;
  want.col(0).array() += 0.5;
  EXPECT_LT((X - want).cwiseAbs().maxCoeff(), r.grid().step());
  v1::SessionInfo info;
  ASSERT_TRUE(client_->get_session(r.session_id(), &info).ok());
  EXPECT_EQ(info.controls().kind(), "cage");
  EXPECT_EQ(info.controls().rest_positions_size(), 0);  // omitted from GetSession
}

TEST_F(ControlsTest, MovingOneCagePointMovesEachVertexByItsWeight) {
  const TriangleMesh mesh = sphere();
  v1::CreateSessionResponse r;
  ASSERT_TRUE(create("mvc", mesh, cage_input(box_cage()),
                     {group("corner", v1::VertexGroup::ROLE_HANDLE, {6}),
                      group("rest", v1::VertexGroup::ROLE_FIXED, {0, 1})},
                     &r)
                  .ok());
  const Eigen::MatrixX3d X = frame_after(r.session_id(), translate_update(1, "corner", 1.0));
  Cage cage{box_cage().V, box_cage().F, {}};
  auto w = mean_value_coordinates(cage, mesh.V, 1);
  ASSERT_TRUE(w.is_ok());
  Eigen::MatrixX3d want = mesh.V;
  want.col(0) += w->W.col(6);
  EXPECT_LT((X - want).cwiseAbs().maxCoeff(), r.grid().step());
  EXPECT_GT((X - mesh.V).cwiseAbs().maxCoeff(), 0.05);  // it did move
}

TEST_F(ControlsTest, ALatticeRotatedRigidlyRotatesTheMesh) {
  const TriangleMesh mesh = sphere();
  v1::Lattice lattice;
  for (unsigned d : {2u, 3u, 2u}) lattice.add_degree(d);
  std::vector<int> all(3 * 4 * 3);
  for (int i = 0; i < static_cast<int>(all.size()); ++i) all[static_cast<std::size_t>(i)] = i;
  v1::CreateSessionResponse r;
  ASSERT_TRUE(
      create("lattice", mesh, {}, {group("all", v1::VertexGroup::ROLE_HANDLE, all)}, &r, &lattice)
          .ok());
  EXPECT_EQ(r.controls().kind(), "lattice");
  EXPECT_EQ(r.controls().point_count(), 36u);
  ASSERT_EQ(r.controls().lattice().degree_size(), 3);
  EXPECT_EQ(r.controls().lattice().degree(1), 3u);
  const double c = std::cos(0.7), s = std::sin(0.7);
  Affine A = Affine::Zero();
  A(0, 0) = c, A(0, 1) = -s, A(1, 0) = s, A(1, 1) = c, A(2, 2) = 1, A(2, 3) = 0.25;
  const Eigen::MatrixX3d X = frame_after(r.session_id(), group_update(1, "all", A));
  const Eigen::MatrixX3d want =
      (mesh.V * A.leftCols<3>().transpose()).rowwise() + A.col(3).transpose();
  EXPECT_LT((X - want).cwiseAbs().maxCoeff(), r.grid().step());
}

TEST_F(ControlsTest, MisusedInputsAreInvalidArgumentNamingTheProblem) {
  const TriangleMesh mesh = sphere();
  v1::CreateSessionResponse r;
  auto expect_invalid = [](const grpc::Status& s, const std::string& needle) {
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_NE(s.error_message().find(needle), std::string::npos) << s.error_message();
  };
  expect_invalid(create("mvc", mesh, {}, {}, &r), "needs the auxiliary input 'cage'");
  expect_invalid(create("arap", mesh, cage_input(box_cage()), {}, &r),
                 "takes no auxiliary input 'cage'");
  expect_invalid(create("mvc", mesh, {client::AuxUpload{"texture", obj(mesh)}}, {}, &r),
                 "unknown auxiliary input 'texture'");
  expect_invalid(create("mvc", mesh, {client::AuxUpload{"target", obj(mesh)}}, {}, &r),
                 "takes no auxiliary input 'target'");
  expect_invalid(create("interpolate", mesh, {}, {}, &r), "needs the auxiliary input 'pose'");
  v1::Lattice lattice;
  expect_invalid(create("arap", mesh, {}, {}, &r, &lattice), "takes no lattice");
  lattice.add_degree(2);
  expect_invalid(create("lattice", mesh, {}, {}, &r, &lattice), "three");
  // A cage that leaves part of the mesh outside, for coordinates defined inside only.
  TriangleMesh small = box_cage();
  small.V *= 0.2;
  expect_invalid(create("wachspress", mesh, cage_input(small), {}, &r), "outside");
  // A cage with a flipped triangle.
  TriangleMesh flipped = box_cage();
  std::swap(flipped.F(3, 1), flipped.F(3, 2));
  expect_invalid(create("mvc", mesh, cage_input(flipped), {}, &r), "not consistently oriented");
  // Groups index the 8 cage points, not the mesh's vertices.
  expect_invalid(create("mvc", mesh, cage_input(box_cage()),
                        {group("far", v1::VertexGroup::ROLE_HANDLE, {8})}, &r),
                 "8");
}

TEST_F(ControlsTest, AnAuxChunkForAnUndeclaredInputIsRefused) {
  grpc::ClientContext context;
  client_->prepare(context);
  v1::CreateSessionResponse r;
  auto writer = client_->stub().CreateSession(&context, &r);
  v1::CreateSessionRequest req;
  req.mutable_header()->set_method("mvc");
  req.mutable_header()->set_format(v1::MESH_FORMAT_OBJ);
  v1::AuxInput* in = req.mutable_header()->add_inputs();
  in->set_role("cage");
  in->set_format(v1::MESH_FORMAT_OBJ);
  ASSERT_TRUE(writer->Write(req));
  req.Clear();
  req.mutable_aux()->set_role("pose");
  req.mutable_aux()->set_data("v 0 0 0\n");
  writer->Write(req);
  writer->WritesDone();
  const grpc::Status s = writer->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("'pose'"), std::string::npos) << s.error_message();
}

TEST_F(ControlsTest, UpdatesWithADriveTheMethodDoesNotTakeAreRefused) {
  v1::CreateSessionResponse r;
  ASSERT_TRUE(create("mvc", sphere(), cage_input(box_cage()),
                     {group("all", v1::VertexGroup::ROLE_HANDLE, {0, 1, 2, 3, 4, 5, 6, 7})}, &r)
                  .ok());
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(open_edit(*client_, r.session_id(), &edit).ok());
  v1::HandleUpdate u = translate_update(1, "all", 0.1);
  u.set_parameter(0.5);
  edit->send(u);
  ReceivedFrame f;
  while (edit->read(&f)) {
  }
  const grpc::Status s = edit->finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("not driven by a parameter"), std::string::npos)
      << s.error_message();
}

TEST_F(ControlsTest, DeformTakesTheCageInOneCall) {
  const TriangleMesh mesh = sphere();
  v1::DeformRequest req;
  req.set_format(v1::MESH_FORMAT_OBJ);
  req.set_mesh(obj(mesh).bytes);
  req.set_method("mvc");
  v1::AuxFile* cage = req.add_inputs();
  cage->set_role("cage");
  cage->set_format(v1::MESH_FORMAT_OBJ);
  cage->set_data(obj(box_cage()).bytes);
  *req.add_groups() = group("all", v1::VertexGroup::ROLE_HANDLE, {0, 1, 2, 3, 4, 5, 6, 7});
  *req.add_targets() = translate_update(1, "all", -0.75).targets(0);
  v1::DeformResponse out;
  ASSERT_TRUE(client_->deform(req, &out).ok());
  ASSERT_EQ(out.positions_size(), 3 * mesh.vertex_count());
  double err = 0;
  for (int i = 0; i < mesh.vertex_count(); ++i)
    for (int c = 0; c < 3; ++c)
      err = std::max(err, std::abs(out.positions(3 * i + c) - mesh.V(i, c) - (c == 0 ? -0.75 : 0)));
  EXPECT_LT(err, 1e-12);
}

// The shape-to-shape family over the wire: interpolate between the mesh and a pose (an
// auxiliary input) driven by a parameter. With pose 1 the mesh turned by 90 degrees about z
// (about its centroid, the origin), the shape at t is the mesh turned by t * 90 degrees.
TEST_F(ControlsTest, DeformInterpolatesToThePoseDrivenByAParameter) {
  const TriangleMesh mesh = sphere();
  TriangleMesh turned = mesh;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).matrix();
  turned.V = mesh.V * R.transpose();
  // The mesh and its pose as one Deform request, without a drive yet.
  auto request = [&] {
    v1::DeformRequest req;
    req.set_format(v1::MESH_FORMAT_OBJ);
    req.set_mesh(obj(mesh).bytes);
    req.set_method("interpolate");
    v1::AuxFile* pose = req.add_inputs();
    pose->set_role("pose");
    pose->set_format(v1::MESH_FORMAT_OBJ);
    pose->set_data(obj(turned).bytes);
    return req;
  };
  for (double t : {0.0, 0.5, 1.0}) {
    v1::DeformRequest req = request();
    req.set_parameter(t);
    v1::DeformResponse out;
    const grpc::Status s = client_->deform(req, &out);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_EQ(out.positions_size(), 3 * mesh.vertex_count());
    const Eigen::Matrix3d Rt = Eigen::AngleAxisd(t * M_PI / 2, Eigen::Vector3d::UnitZ()).matrix();
    double err = 0;
    for (int i = 0; i < mesh.vertex_count(); ++i) {
      const Eigen::Vector3d want = Rt * mesh.V.row(i).transpose();
      for (int c = 0; c < 3; ++c) err = std::max(err, std::abs(out.positions(3 * i + c) - want(c)));
    }
    EXPECT_LT(err, 1e-9) << "t = " << t;
  }
  // Without its drive the call is refused; so is a drive the method does not take (a pose).
  v1::DeformResponse out;
  EXPECT_EQ(client_->deform(request(), &out).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  v1::DeformRequest wrong = request();
  for (int k = 0; k < 3; ++k) wrong.mutable_pose()->add_xyz(0);
  const grpc::Status s = client_->deform(wrong, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("not driven by a pose"), std::string::npos) << s.error_message();
}

// Deformation transfer over the wire: the session's mesh is the target, the source's rest an
// auxiliary input, and each update's pose drive a whole source pose. Source and target are the
// same sphere (identical connectivity): a pose that is a rigid motion of the source moves the
// target by that motion (up to the translation the transfer pins, here none: the motion keeps
// the centroid).
TEST_F(ControlsTest, TransferCarriesASourcePoseStreamedAsTheDrive) {
  const TriangleMesh mesh = sphere();
  v1::CreateSessionHeader h;
  h.set_method("transfer");
  v1::CreateSessionResponse r;
  const grpc::Status created = client_->create_session(
      obj(mesh), h, &r, 1u << 20, {client::AuxUpload{"source_rest", obj(mesh)}});
  ASSERT_TRUE(created.ok()) << created.error_message();
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 0.5).normalized()).matrix();
  const Eigen::MatrixX3d posed = mesh.V * R.transpose();
  v1::HandleUpdate u;
  u.set_sequence(1);
  for (int i = 0; i < mesh.vertex_count(); ++i)
    for (int c = 0; c < 3; ++c) u.mutable_pose()->add_xyz(posed(i, c));
  const Eigen::MatrixX3d X = frame_after(r.session_id(), u);
  ASSERT_EQ(X.rows(), mesh.vertex_count());
  EXPECT_LT((X - posed).cwiseAbs().maxCoeff(), 2 * r.grid().step());
}

TEST(ControlsSnapshot, ACageSessionSurvivesARestartWithItsCage) {
  TempDir dir("controls-snapshot");
  server::ServerOptions o;
  o.solver_threads = 1;
  o.data_dir = dir.path();
  const TriangleMesh mesh = sphere();
  std::string id;
  Eigen::MatrixX3d before;
  {
    auto s = start_server(o);
    ASSERT_TRUE(s);
    auto c = connect_to(*s);
    v1::CreateSessionHeader h;
    h.set_method("mvc");
    *h.add_groups() = group("corner", v1::VertexGroup::ROLE_HANDLE, {6});
    v1::CreateSessionResponse r;
    ASSERT_TRUE(c->create_session(obj(mesh), h, &r, 1u << 20, cage_input(box_cage())).ok());
    id = r.session_id();
    std::unique_ptr<EditClient> edit;
    ASSERT_TRUE(open_edit(*c, id, &edit).ok());
    ASSERT_TRUE(edit->send(translate_update(1, "corner", 0.6)));
    ReceivedFrame f;
    while (edit->read(&f) && f.frame.sequence() < 1) {
    }
    before = edit->positions();
    edit->cancel();
    EXPECT_TRUE(s->shutdown(std::chrono::milliseconds(500)));
  }
  auto s = start_server(o);
  ASSERT_TRUE(s);
  auto c = connect_to(*s);
  ASSERT_TRUE(wait_until_serving(*c));  // restored in the background
  v1::SessionInfo info;
  ASSERT_TRUE(c->get_session(id, &info).ok());
  EXPECT_EQ(info.controls().kind(), "cage");
  EXPECT_EQ(info.controls().point_count(), 8u);
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(open_edit(*c, id, &edit).ok());
  EXPECT_EQ(edit->attached().last_sequence(), 1u);
  ReceivedFrame f;
  ASSERT_TRUE(edit->read(&f));  // the restored targets' keyframe
  EXPECT_EQ(edit->positions(), before);
  edit->cancel();
  EXPECT_TRUE(s->shutdown(std::chrono::milliseconds(500)));
}

// A session driven by a parameter keeps its drive across a restart: interpolate at t = 0.5,
// restarted from its snapshot, streams the same halfway shape (not pose 0).
TEST(ControlsSnapshot, AnInterpolationSurvivesARestartWithItsParameter) {
  TempDir dir("drive-snapshot");
  server::ServerOptions o;
  o.solver_threads = 1;
  o.data_dir = dir.path();
  const TriangleMesh mesh = sphere();
  TriangleMesh turned = mesh;
  turned.V = mesh.V * Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitY()).matrix().transpose();
  std::string id;
  Eigen::MatrixX3d before;
  {
    auto s = start_server(o);
    ASSERT_TRUE(s);
    auto c = connect_to(*s);
    v1::CreateSessionHeader h;
    h.set_method("interpolate");
    v1::CreateSessionResponse r;
    ASSERT_TRUE(
        c->create_session(obj(mesh), h, &r, 1u << 20, {client::AuxUpload{"pose", obj(turned)}})
            .ok());
    id = r.session_id();
    std::unique_ptr<EditClient> edit;
    ASSERT_TRUE(open_edit(*c, id, &edit).ok());
    v1::HandleUpdate u;
    u.set_sequence(1);
    u.set_parameter(0.5);
    ASSERT_TRUE(edit->send(u));
    ReceivedFrame f;
    while (edit->read(&f) && f.frame.sequence() < 1) {
    }
    before = edit->positions();
    edit->cancel();
    EXPECT_TRUE(s->shutdown(std::chrono::milliseconds(500)));
  }
  ASSERT_EQ(before.rows(), mesh.vertex_count());
  EXPECT_GT((before - mesh.V).cwiseAbs().maxCoeff(), 0.1);  // it did move
  auto s = start_server(o);
  ASSERT_TRUE(s);
  auto c = connect_to(*s);
  ASSERT_TRUE(wait_until_serving(*c));
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(open_edit(*c, id, &edit).ok());
  EXPECT_EQ(edit->attached().last_sequence(), 1u);
  ReceivedFrame f;
  ASSERT_TRUE(edit->read(&f));
  EXPECT_EQ(edit->positions(), before);
  edit->cancel();
  EXPECT_TRUE(s->shutdown(std::chrono::milliseconds(500)));
}

}  // namespace
}  // namespace deform::testing
