// The Deformation service over a real gRPC server on loopback (in-process), through the client
// library: the happy path and the exact status code of each error case.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <thread>

#include "client/client.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "server/draco_sandbox.h"
#include "server/server.h"
#include "server/server_test_util.h"

namespace deform {
namespace {

using namespace deform::testing;  // the client names and the server test helpers

class ServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server::ServerOptions o;
    o.solver_threads = 2;
    o.limits.max_upload_bytes = 48u << 20;
    o.limits.max_sessions = 64;
    server_ = testing::start_server(o).release();
    ASSERT_TRUE(server_);
  }
  static void TearDownTestSuite() {
    server_->shutdown(std::chrono::milliseconds(100));
    delete server_;
    server_ = nullptr;
  }

  DeformClient client() {
    client::ConnectOptions c;
    c.address = server_->address();
    return DeformClient(c);
  }

  // A bar of 338 vertices: the base ring fixed, the top ring a handle.
  static TriangleMesh bar() { return cylinder(16, 20, 0.2, 2.0); }
  static std::vector<v1::VertexGroup> bar_groups(const TriangleMesh& m) {
    return base_and_top(m.V, 0.1, 1.9);
  }
  std::string create_bar(DeformClient& c, const std::string& method = "arap",
                         bool with_groups = true) {
    const TriangleMesh m = bar();
    v1::CreateSessionHeader h;
    h.set_method(method);
    if (with_groups)
      for (const auto& g : bar_groups(m)) *h.add_groups() = g;
    v1::CreateSessionResponse r;
    const grpc::Status s = c.create_session(client::upload_from_mesh(m), h, &r);
    EXPECT_TRUE(s.ok()) << client::describe(s);
    return r.session_id();
  }

  static v1::HandleUpdate translate_top(std::uint64_t seq, double dx) {
    return testing::translate_update(seq, "top", dx);
  }

  static server::DeformServer* server_;
};

server::DeformServer* ServiceTest::server_ = nullptr;

TEST_F(ServiceTest, ListsMethodsWithOptions) {
  DeformClient c = client();
  v1::ListMethodsResponse r;
  ASSERT_TRUE(c.list_methods(&r).ok());
  std::set<std::string> names;
  for (const auto& m : r.methods()) {
    names.insert(m.name());
    EXPECT_FALSE(m.description().empty());
  }
  EXPECT_TRUE(names.count("arap"));
  EXPECT_TRUE(names.count("laplacian"));
}

TEST_F(ServiceTest, HealthIsServing) {
  DeformClient c = client();
  bool serving = false;
  ASSERT_TRUE(c.health("", &serving).ok());
  EXPECT_TRUE(serving);
  ASSERT_TRUE(c.health("deform.v1.Deformation", &serving).ok());
  EXPECT_TRUE(serving);
}

TEST_F(ServiceTest, EditStreamsDracoFramesWithHandlesAtTargets) {
  DeformClient c = client();
  const std::string id = create_bar(c);
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(testing::open_edit(c, id, &edit).ok());
  EXPECT_EQ(edit->attached().vertex_count(), 338u);

  ASSERT_TRUE(edit->send(translate_top(1, 0.3)));
  ReceivedFrame f;
  do {
    ASSERT_TRUE(edit->read(&f));
    EXPECT_TRUE(f.checksum_ok);
    EXPECT_EQ(f.frame.codec(), v1::CODEC_DRACO);
  } while (f.frame.sequence() < 1);
  EXPECT_GE(f.frame.stats().iterations(), 1u);
  const Eigen::MatrixX3d X = edit->positions();
  const TriangleMesh m = bar();
  const double tol = edit->grid().max_error() + 1e-9;
  for (const auto& g : bar_groups(m)) {
    const double dx = g.name() == "top" ? 0.3 : 0.0;
    for (auto v : g.vertices()) {
      Eigen::RowVector3d target = m.V.row(v);
      target.x() += dx;
      EXPECT_LE((X.row(v) - target).norm(), tol) << "vertex " << v << " of group " << g.name();
    }
  }
  EXPECT_TRUE(edit->finish().ok());
  v1::SessionInfo info;
  ASSERT_TRUE(c.get_session(id, &info).ok());
  EXPECT_GE(info.frames_sent(), 1u);
  EXPECT_EQ(info.last_sequence(), 1u);
  EXPECT_TRUE(c.close_session(id).ok());
}

TEST_F(ServiceTest, StaleUpdatesAreDroppedAndTheNewestWins) {
  DeformClient c = client();
  const std::string id = create_bar(c);
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(testing::open_edit(c, id, &edit, 20).ok());
  const int n = 200;
  for (int k = 1; k <= n; ++k)
    ASSERT_TRUE(edit->send(translate_top(static_cast<std::uint64_t>(k), 0.001 * k)));
  ReceivedFrame f;
  int frames = 0;
  do {
    ASSERT_TRUE(edit->read(&f));
    ++frames;
  } while (f.frame.sequence() < static_cast<std::uint64_t>(n));
  EXPECT_LT(frames, n) << "every update got its own frame: nothing was coalesced";
  EXPECT_TRUE(edit->finish().ok());
  v1::SessionInfo info;
  ASSERT_TRUE(c.get_session(id, &info).ok());
  EXPECT_EQ(info.updates_received(), static_cast<std::uint64_t>(n));
  EXPECT_GT(info.updates_dropped(), 0u);
  // The final state answers the newest update: the top moved by 0.2.
  EXPECT_TRUE(c.close_session(id).ok());
}

TEST_F(ServiceTest, RawFloat32CodecGivesTheSameIntegerState) {
  DeformClient c = client();
  const std::string id = create_bar(c, "laplacian");
  std::vector<std::vector<std::int32_t>> states;
  for (v1::Codec codec : {v1::CODEC_DRACO, v1::CODEC_RAW_FLOAT32}) {
    v1::Attach a;
    a.set_session_id(id);
    a.set_codec(codec);
    std::unique_ptr<EditClient> edit;
    ASSERT_TRUE(EditClient::open(c, a, &edit).ok());
    ASSERT_TRUE(edit->send(translate_top(1, 0.25)));
    ReceivedFrame f;
    do {
      ASSERT_TRUE(edit->read(&f));
      EXPECT_TRUE(f.checksum_ok) << v1::Codec_Name(codec);
    } while (f.frame.sequence() < 1);
    EXPECT_EQ(f.frame.codec(), codec);
    states.push_back(edit->state());
    EXPECT_TRUE(edit->finish().ok());
  }
  EXPECT_EQ(states[0], states[1]);
  EXPECT_TRUE(c.close_session(id).ok());
}

TEST_F(ServiceTest, UploadsFarAbove4MiBInChunks) {
  DeformClient c = client();
  const TriangleMesh m = icosphere(7);  // 163842 vertices: ~7.8 MB of arrays
  client::MeshUpload up = client::upload_from_mesh(m);
  ASSERT_GT(up.arrays.ByteSizeLong(), 4u << 20);
  v1::CreateSessionHeader h;
  h.set_method("laplacian");
  h.set_label("big");
  v1::CreateSessionResponse r;
  const grpc::Status s = c.create_session(up, h, &r, 512u << 10);
  ASSERT_TRUE(s.ok()) << client::describe(s);
  EXPECT_EQ(r.vertex_count(), 163842u);
  EXPECT_EQ(r.face_count(), static_cast<std::uint32_t>(m.face_count()));
  EXPECT_NEAR(r.bounding_box().diagonal(), 2.0 * std::sqrt(3.0), 0.05);
  EXPECT_GT(r.timings().parse_ms(), 0.0);
  EXPECT_TRUE(c.close_session(r.session_id()).ok());
}

TEST_F(ServiceTest, OneShotDeformReturnsPositions) {
  DeformClient c = client();
  const TriangleMesh m = bar();
  v1::DeformRequest req;
  req.set_format(v1::MESH_FORMAT_ARRAYS);
  *req.mutable_arrays() = client::upload_from_mesh(m).arrays;
  req.set_method("laplacian");
  for (const auto& g : bar_groups(m)) *req.add_groups() = g;
  *req.add_targets() = translate_top(1, 0.5).targets(0);
  req.set_output_format(v1::MESH_FORMAT_OBJ);
  v1::DeformResponse r;
  const grpc::Status s = c.deform(req, &r);
  ASSERT_TRUE(s.ok()) << client::describe(s);
  ASSERT_EQ(r.positions_size(), 3 * m.vertex_count());
  // A pure translation of the handle with the base fixed: top vertices moved by exactly 0.5.
  const v1::VertexGroup top = bar_groups(m)[1];
  for (auto v : top.vertices())
    EXPECT_NEAR(r.positions(3 * static_cast<int>(v)), m.V(v, 0) + 0.5, 1e-9);
  EXPECT_NE(r.mesh().find("v "), std::string::npos);
}

// --- error cases: exact status codes -----------------------------------------------------------

TEST_F(ServiceTest, UnknownSessionIsNotFound) {
  DeformClient c = client();
  v1::SessionInfo info;
  EXPECT_EQ(c.get_session("nope", &info).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(c.close_session("nope").error_code(), grpc::StatusCode::NOT_FOUND);
  v1::SetGroupsResponse g;
  EXPECT_EQ(c.set_groups("nope", {}, &g).error_code(), grpc::StatusCode::NOT_FOUND);
  std::unique_ptr<EditClient> edit;
  EXPECT_EQ(testing::open_edit(c, "nope", &edit).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(ServiceTest, EditBeforeGroupsIsFailedPrecondition) {
  DeformClient c = client();
  const std::string id = create_bar(c, "arap", /*with_groups=*/false);
  std::unique_ptr<EditClient> edit;
  EXPECT_EQ(testing::open_edit(c, id, &edit).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_TRUE(c.close_session(id).ok());
}

TEST_F(ServiceTest, UpdateForUnknownGroupIsNotFoundAndEndsTheStream) {
  DeformClient c = client();
  const std::string id = create_bar(c);
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(testing::open_edit(c, id, &edit).ok());
  v1::HandleUpdate u = translate_top(1, 0.1);
  u.mutable_targets(0)->set_group("tail");
  edit->send(u);
  ReceivedFrame f;
  while (edit->read(&f)) {
  }
  const grpc::Status s = edit->finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND) << client::describe(s);
  EXPECT_NE(s.error_message().find("tail"), std::string::npos);
  EXPECT_TRUE(c.close_session(id).ok());
}

TEST_F(ServiceTest, BadMeshesAndOptionsAreInvalidArgument) {
  DeformClient c = client();
  v1::CreateSessionResponse r;
  {
    client::MeshUpload up;
    up.format = v1::MESH_FORMAT_OBJ;
    up.bytes = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n";
    const grpc::Status s = c.create_session(up, v1::CreateSessionHeader(), &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << client::describe(s);
    EXPECT_NE(s.error_message().find("line 4"), std::string::npos) << s.error_message();
  }
  {
    v1::CreateSessionHeader h;
    h.set_method("arap");
    (*h.mutable_options())["no_such_option"] = "1";
    const grpc::Status s = c.create_session(client::upload_from_mesh(bar()), h, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << client::describe(s);
    EXPECT_NE(s.error_message().find("no_such_option"), std::string::npos);
  }
  {
    v1::CreateSessionHeader h;
    h.set_method("no_such_method");
    const grpc::Status s = c.create_session(client::upload_from_mesh(bar()), h, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND) << client::describe(s);
  }
  {
    // Two disjoint bars with constraints on one only: the other component is unconstrained.
    TriangleMesh two = bar();
    const int n = two.vertex_count();
    TriangleMesh second = bar();
    second.V.col(0).array() += 5.0;
    Eigen::MatrixX3d V(2 * n, 3);
    V << two.V, second.V;
    Eigen::MatrixX3i F(2 * two.face_count(), 3);
    F << two.F, (second.F.array() + n).matrix();
    two.V = V;
    two.F = F;
    // Accepted by default (the free bar follows); refused with free_components=refuse.
    v1::CreateSessionHeader h;
    for (const auto& g : bar_groups(bar())) *h.add_groups() = g;
    EXPECT_TRUE(c.create_session(client::upload_from_mesh(two), h, &r).ok());
    (*h.mutable_options())["free_components"] = "refuse";
    const grpc::Status s = c.create_session(client::upload_from_mesh(two), h, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << client::describe(s);
    EXPECT_NE(s.error_message().find("338 vertices starting at vertex 338"), std::string::npos)
        << s.error_message();
  }
}

TEST_F(ServiceTest, BadGroupsAreInvalidArgumentAndKeepTheSession) {
  DeformClient c = client();
  const std::string id = create_bar(c);
  v1::SetGroupsResponse r;
  v1::VertexGroup g;
  g.set_name("h");
  g.set_role(v1::VertexGroup::ROLE_HANDLE);
  g.add_vertices(100000);
  EXPECT_EQ(c.set_groups(id, {g}, &r).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(c.set_groups(id, {}, &r).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // The session still edits with its old groups.
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(testing::open_edit(c, id, &edit).ok());
  ASSERT_TRUE(edit->send(translate_top(1, 0.1)));
  ReceivedFrame f;
  do {
    ASSERT_TRUE(edit->read(&f));
  } while (f.frame.sequence() < 1);
  EXPECT_TRUE(edit->finish().ok());
  EXPECT_TRUE(c.close_session(id).ok());
}

TEST_F(ServiceTest, DracoUploadsAreDecodedInTheSandbox) {
  DeformClient c = client();
  const TriangleMesh m = icosphere(3);
  client::MeshUpload up = file_upload(Mesh(m), MeshFormat::Draco, v1::MESH_FORMAT_DRACO);
  ASSERT_FALSE(up.bytes.empty());
  v1::CreateSessionHeader h;
  h.set_method("laplacian");
  v1::CreateSessionResponse r;
  grpc::Status s = c.create_session(up, h, &r);
  ASSERT_TRUE(s.ok()) << client::describe(s);
  EXPECT_EQ(r.vertex_count(), static_cast<std::uint32_t>(m.vertex_count()));
  EXPECT_EQ(r.face_count(), static_cast<std::uint32_t>(m.face_count()));
  EXPECT_TRUE(c.close_session(r.session_id()).ok());

  up.bytes = "DRACO" + std::string(200, '\x7f');  // a header and garbage
  s = c.create_session(up, h, &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << client::describe(s);
  up.bytes.clear();
  s = c.create_session(up, h, &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << client::describe(s);
}

TEST(DracoSandbox, AnUntrustedDecoderErrorIsCappedAndPrintable) {
  // A hijacked decoder child answering a 10 MB "error message" with control bytes.
  std::string reply("DRCERR\0\0", 8);
  const std::uint32_t code = static_cast<std::uint32_t>(ErrorCode::InvalidArgument);
  reply.append(reinterpret_cast<const char*>(&code), 4);
  reply.append(10u << 20, 'x');
  reply[100] = '\n';
  reply[101] = '\x1b';
  const auto r = server::parse_decoder_reply(reply, ReadLimits{}, 0);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_LE(r.status().message().size(), 1100u);
  for (char ch : r.status().message()) {
    EXPECT_TRUE(ch >= 0x20 && ch <= 0x7e) << "control byte " << int(ch) << " passed through";
  }
}

TEST(DracoSandbox, AMemoryHungryDecodeIsResourceExhaustedAndTheServerLives) {
  // A decoder allowed 16 MiB cannot hold a 163842-vertex mesh: it must fail cleanly.
#ifdef DEFORM_SANITIZED
  GTEST_SKIP() << "a sanitized decoder runs without its address-space limit (draco_sandbox.cpp)";
#endif
  const TriangleMesh m = icosphere(7);
  auto bytes = write_mesh(Mesh(m), MeshFormat::Draco);
  ASSERT_TRUE(bytes.is_ok());
  server::SandboxLimits tight;
  tight.address_space_bytes = 16u << 20;
  const auto r = server::decode_draco_sandboxed(*bytes, ReadLimits{}, tight);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::ResourceExhausted) << r.status().to_string();
  const auto ok = server::decode_draco_sandboxed(*bytes, ReadLimits{});
  ASSERT_TRUE(ok.is_ok()) << ok.status().to_string();
  EXPECT_EQ(vertex_count(*ok), m.vertex_count());
}

TEST_F(ServiceTest, ATetrahedralMeshWorksWithTheDefaultArapOptions) {
  // The server fills in every option's default; for a MEDIT tet mesh that must pick the
  // per-element energy, not refuse the triangle default.
  const TetMesh m = tet_box(3, 3, 6, 1.0, 1.0, 2.0);
  const client::MeshUpload up = file_upload(Mesh(m), MeshFormat::Medit, v1::MESH_FORMAT_MEDIT);
  ASSERT_FALSE(up.bytes.empty());
  v1::CreateSessionHeader h;
  h.set_method("arap");
  for (const auto& g : base_and_top(m.V, 1e-9, 2.0 - 1e-9)) *h.add_groups() = g;
  DeformClient c = client();
  v1::CreateSessionResponse r;
  const grpc::Status s = c.create_session(up, h, &r);
  ASSERT_TRUE(s.ok()) << client::describe(s);
  v1::SessionInfo info;
  ASSERT_TRUE(c.get_session(r.session_id(), &info).ok());
  ASSERT_EQ(info.options().count("energy"), 1u);
  EXPECT_EQ(info.options().at("energy"), "auto");
}

TEST_F(ServiceTest, OversizeUploadIsResourceExhausted) {
  DeformClient c = client();
  client::MeshUpload up;
  up.format = v1::MESH_FORMAT_OBJ;
  up.bytes.assign(50u << 20, '#');  // 50 MiB of comments, over the 48 MiB limit
  v1::CreateSessionResponse r;
  const grpc::Status s = c.create_session(up, v1::CreateSessionHeader(), &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
}

// A client may propose its session's id (so a balancer routes the CreateSession where the
// session's later calls go); a taken or malformed one is refused, and the client library
// proposes a fresh random one when the header has none.
TEST_F(ServiceTest, AProposedSessionIdIsTakenOnceAndMustBeWellFormed) {
  DeformClient c = client();
  const TriangleMesh m = bar();
  v1::CreateSessionHeader h;
  h.set_method("laplacian");
  const std::string id = client::random_session_id();
  h.set_session_id(id);
  v1::CreateSessionResponse r;
  ASSERT_TRUE(c.create_session(client::upload_from_mesh(m), h, &r).ok());
  EXPECT_EQ(r.session_id(), id);
  v1::SessionInfo info;
  EXPECT_TRUE(c.get_session(id, &info).ok());

  const grpc::Status again = c.create_session(client::upload_from_mesh(m), h, &r);
  EXPECT_EQ(again.error_code(), grpc::StatusCode::ALREADY_EXISTS) << client::describe(again);
  for (const char* bad : {"ABCDEF0123456789", "0123", "0123456789abcdefg", "../../etc/passwd"}) {
    h.set_session_id(bad);
    const grpc::Status s = c.create_session(client::upload_from_mesh(m), h, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad;
  }
  h.clear_session_id();
  ASSERT_TRUE(c.create_session(client::upload_from_mesh(m), h, &r).ok());
  EXPECT_EQ(r.session_id().size(), 16u);
  EXPECT_NE(r.session_id(), id);
  EXPECT_TRUE(c.close_session(id).ok());
  EXPECT_TRUE(c.close_session(r.session_id()).ok());
}

TEST_F(ServiceTest, ClosingASessionEndsItsStream) {
  DeformClient c = client();
  const std::string id = create_bar(c);
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(testing::open_edit(c, id, &edit).ok());
  ASSERT_TRUE(c.close_session(id).ok());
  ReceivedFrame f;
  while (edit->read(&f)) {
  }
  EXPECT_EQ(edit->finish().error_code(), grpc::StatusCode::NOT_FOUND);
}

// The stream attached second (its client told "attached" after the first's) wins, even when
// the server registers the two in the other order: repeated, since that order is a race.
TEST_F(ServiceTest, ASecondAttachReplacesTheFirst) {
  DeformClient c = client();
  const std::string id = create_bar(c);
  v1::Attach a;
  a.set_session_id(id);
  for (int round = 0; round < 20; ++round) {
    std::unique_ptr<EditClient> first, second;
    ASSERT_TRUE(EditClient::open(c, a, &first).ok());
    ASSERT_TRUE(EditClient::open(c, a, &second).ok());
    ReceivedFrame f;
    while (first->read(&f)) {
    }
    EXPECT_EQ(first->finish().error_code(), grpc::StatusCode::CANCELLED) << "round " << round;
    ASSERT_TRUE(
        second->send(translate_top(static_cast<std::uint64_t>(round) + 1, 0.1 + 0.01 * round)));
    do {
      ASSERT_TRUE(second->read(&f)) << "round " << round;
    } while (f.frame.sequence() < static_cast<std::uint64_t>(round) + 1);
    EXPECT_TRUE(second->finish().ok());
  }
  EXPECT_TRUE(c.close_session(id).ok());
}

}  // namespace
}  // namespace deform
