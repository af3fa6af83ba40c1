// Meshes with defects over a real server on loopback: what CreateSession's validation summary
// says was found and done (mesh/repair.h), that a one-shot Deform of each gives finite
// positions, that strict (per request, or deformd --strict-meshes) refuses them, and the
// free_components option end to end.
#include <gtest/gtest.h>

#include <cmath>

#include "client/client.h"
#include "mesh/primitives.h"
#include "server/server.h"
#include "server/server_test_util.h"

namespace deform {
namespace {

using namespace deform::testing;

// A 6 x 6 grid in the plane z = 0 (vertex i + 7 j at (i/6, j/6, 0)) with one defect added.
TriangleMesh with_face(TriangleMesh m, const Eigen::Vector3i& f) {
  m.F.conservativeResize(m.F.rows() + 1, 3);
  m.F.row(m.F.rows() - 1) = f.transpose();
  return m;
}
TriangleMesh with_vertex(TriangleMesh m, const Eigen::RowVector3d& p) {
  m.V.conservativeResize(m.V.rows() + 1, 3);
  m.V.row(m.V.rows() - 1) = p;
  return m;
}

struct Case {
  const char* name;
  TriangleMesh mesh;
  const char* kind;  // the repair expected
  int count;
};

std::vector<Case> cases() {
  const TriangleMesh g = grid(6, 6);
  std::vector<Case> out;
  out.push_back(
      {"duplicate", with_face(g, {g.F(3, 2), g.F(3, 1), g.F(3, 0)}), "duplicate_faces", 1});
  out.push_back({"zero_area", with_face(g, {0, 2, 1}), "weightless_faces", 1});
  out.push_back({"needle", with_face(with_vertex(g, {2.0 / 6, -1e-10, 0}), {0, 49, 4}),
                 "weightless_faces", 1});
  out.push_back({"non_manifold_edge", with_face(with_vertex(g, {0.2, 0.1, 0.3}), {8, 9, 49}),
                 "non_manifold_edges", 1});
  TriangleMesh flipped = g;
  flipped.F.row(20) = Eigen::RowVector3i(g.F(20, 0), g.F(20, 2), g.F(20, 1));
  out.push_back({"flipped", flipped, "inconsistently_oriented_edges", 3});
  return out;
}

// Fixed: the column x = 0; handle: the column x = 1, lifted by 0.3 in z.
std::vector<v1::VertexGroup> column_groups(const TriangleMesh& m) {
  v1::VertexGroup fixed, handle;
  fixed.set_name("fixed");
  fixed.set_role(v1::VertexGroup::ROLE_FIXED);
  handle.set_name("handle");
  handle.set_role(v1::VertexGroup::ROLE_HANDLE);
  for (int v = 0; v < 49; ++v) {
    if (m.V(v, 0) < 0.01) fixed.add_vertices(static_cast<std::uint32_t>(v));
    if (m.V(v, 0) > 0.99) handle.add_vertices(static_cast<std::uint32_t>(v));
  }
  return {fixed, handle};
}

v1::GroupTarget lift(const std::string& group, double dx, double dz) {
  v1::GroupTarget t;
  t.set_group(group);
  for (double x : {1.0, 0.0, 0.0, dx, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, dz})
    t.mutable_affine()->add_m(x);
  return t;
}

v1::DeformRequest deform_request(const TriangleMesh& m, const std::string& method) {
  v1::DeformRequest r;
  r.set_format(v1::MESH_FORMAT_ARRAYS);
  *r.mutable_arrays() = client::upload_from_mesh(m).arrays;
  r.set_method(method);
  for (const auto& g : column_groups(m)) *r.add_groups() = g;
  *r.add_targets() = lift("handle", 0, 0.3);
  return r;
}

class DefectsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = start_server({}).release();
    server::ServerOptions strict;
    strict.limits.strict_meshes = true;
    strict_server_ = start_server(strict).release();
  }
  static void TearDownTestSuite() {
    for (server::DeformServer* s : {server_, strict_server_}) {
      s->shutdown(std::chrono::milliseconds(100));
      delete s;
    }
  }
  static server::DeformServer* server_;
  static server::DeformServer* strict_server_;
};
server::DeformServer* DefectsTest::server_ = nullptr;
server::DeformServer* DefectsTest::strict_server_ = nullptr;

TEST_F(DefectsTest, EachDefectIsAcceptedTreatedAndListedInTheSummary) {
  auto c = connect_to(*server_);
  for (const Case& k : cases()) {
    v1::CreateSessionHeader h;
    for (const auto& g : column_groups(k.mesh)) *h.add_groups() = g;
    v1::CreateSessionResponse r;
    const grpc::Status s = c->create_session(client::upload_from_mesh(k.mesh), h, &r);
    ASSERT_TRUE(s.ok()) << k.name << ": " << client::describe(s);
    const v1::Repair* found = nullptr;
    for (const v1::Repair& p : r.validation().repairs())
      if (p.kind() == k.kind) found = &p;
    ASSERT_NE(found, nullptr) << k.name << ": no repair " << k.kind;
    EXPECT_EQ(found->count(), static_cast<std::uint32_t>(k.count)) << k.name;
    EXPECT_FALSE(found->treatment().empty());
    bool warned = false;
    for (const std::string& w : r.validation().warnings())
      warned = warned || w.find(k.kind) != std::string::npos;
    EXPECT_TRUE(warned) << k.name;
    if (std::string(k.kind) == "duplicate_faces") {
      EXPECT_EQ(r.face_count(), 72u) << "the duplicate is dropped";
      EXPECT_NE(found->treatment().find("dropped"), std::string::npos);
    }
    if (std::string(k.kind) == "weightless_faces") {
      EXPECT_EQ(found->first_ids(0), 72u);  // the added face
      EXPECT_NE(found->treatment().find("no cotangent weight"), std::string::npos);
    }
    EXPECT_TRUE(c->close_session(r.session_id()).ok());
  }
}

TEST_F(DefectsTest, EveryVertexMethodGivesFinitePositionsOnEachDefect) {
  auto c = connect_to(*server_);
  for (const Case& k : cases()) {
    for (const char* method : {"arap", "laplacian", "lse"}) {
      v1::DeformResponse out;
      const grpc::Status s = c->deform(deform_request(k.mesh, method), &out);
      ASSERT_TRUE(s.ok()) << k.name << " " << method << ": " << client::describe(s);
      ASSERT_EQ(out.positions_size(), 3 * k.mesh.vertex_count());
      for (double x : out.positions()) ASSERT_TRUE(std::isfinite(x)) << k.name << " " << method;
      EXPECT_NEAR(out.positions(3 * 48 + 2), 0.3, 1e-6) << k.name << " " << method;
    }
  }
}

TEST_F(DefectsTest, StrictRequestsAndAStrictServerRefuseThemAsBefore) {
  auto c = connect_to(*server_);
  auto strict = connect_to(*strict_server_);
  for (const Case& k : cases()) {
    if (std::string(k.kind) == "inconsistently_oriented_edges") continue;  // never an error
    v1::CreateSessionHeader h;
    v1::CreateSessionResponse r;
    h.set_strict(true);
    grpc::Status s = c->create_session(client::upload_from_mesh(k.mesh), h, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << k.name;
    h.set_strict(false);
    s = strict->create_session(client::upload_from_mesh(k.mesh), h, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << k.name;
    v1::DeformResponse out;
    s = strict->deform(deform_request(k.mesh, "arap"), &out);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << k.name;
  }
}

TEST_F(DefectsTest, FreeComponentsFollowRestOrAreRefused) {
  // Two grids, the second 0.1 above the first with no constrained vertex; both columns of
  // the first are handles translated by (0.5, 0, 0.2).
  const TriangleMesh g = grid(6, 6);
  TriangleMesh m;
  m.V.resize(98, 3);
  m.V << g.V, (g.V.rowwise() + Eigen::RowVector3d(0, 0, 0.1));
  m.F.resize(144, 3);
  m.F << g.F, (g.F.array() + 49).matrix();
  auto c = connect_to(*server_);
  for (const char* mode : {"follow", "rest", "refuse"}) {
    v1::DeformRequest r = deform_request(m, "arap");
    r.clear_targets();
    r.mutable_groups(0)->set_role(v1::VertexGroup::ROLE_HANDLE);
    *r.add_targets() = lift("fixed", 0.5, 0.2);
    *r.add_targets() = lift("handle", 0.5, 0.2);
    (*r.mutable_options())["free_components"] = mode;
    v1::DeformResponse out;
    const grpc::Status s = c->deform(r, &out);
    if (std::string(mode) == "refuse") {
      EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << client::describe(s);
      EXPECT_NE(s.error_message().find("49 vertices starting at vertex 49"), std::string::npos)
          << s.error_message();
      continue;
    }
    ASSERT_TRUE(s.ok()) << mode << ": " << client::describe(s);
    const Eigen::RowVector3d shift = std::string(mode) == "follow" ? Eigen::RowVector3d(0.5, 0, 0.2)
                                                                   : Eigen::RowVector3d(0, 0, 0);
    for (int v = 49; v < 98; ++v)
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(out.positions(3 * v + k), m.V(v, k) + shift[k], 1e-6) << mode << " " << v;
  }
}

}  // namespace
}  // namespace deform
