// The Edit stream's wire state and flow: exact integer state over thousands of frames, keyframe
// recovery, resume on reconnect, refinement frames, credits and the stalled-client cut-off.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <numbers>
#include <thread>

#include "client/client.h"
#include "deform/groups.h"
#include "deform/methods.h"
#include "io/frame_codec.h"
#include "mesh/primitives.h"
#include "server/server.h"
#include "server/server_test_util.h"

namespace deform {
namespace {

using namespace deform::testing;  // the client names and the server test helpers

class StreamingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server::ServerOptions o;
    o.solver_threads = 2;
    o.stream.max_lag_ms = 400;
    o.stream.refine_delay_ms = 20;
    configure(o);
    server_ = testing::start_server(o);
    ASSERT_TRUE(server_);
    client_ = testing::connect_to(*server_);
  }
  virtual void configure(server::ServerOptions&) {}
  void TearDown() override {
    client_.reset();
    server_->shutdown(std::chrono::milliseconds(200));
  }

  // A bar of 16 x 20 rings: base fixed, top a handle.
  TriangleMesh mesh_ = cylinder(16, 20, 0.2, 2.0);

  // ARAP of group 1 moved by `A`, solved here from rest: 20000 iterations at most, stopping at
  // `tolerance` (relative change; 0 runs them all).
  Eigen::MatrixX3d offline_arap(const Affine& A, double tolerance) const {
    auto model = prepare_model("arap", Mesh(mesh_), {});
    EXPECT_TRUE(model.is_ok());
    auto set = GroupSet::create(groups(), mesh_.vertex_count());
    auto deformer = (*model)->factorize(set->constrained());
    EXPECT_TRUE(deformer.is_ok());
    Eigen::MatrixX3d X = mesh_.V, targets = set->rest_targets(mesh_.V);
    EXPECT_TRUE(set->set_affine(1, A, mesh_.V, targets).is_ok());
    auto state = (*deformer)->make_state();
    SolveOptions so;
    so.max_iterations = 20000;
    so.tolerance = tolerance;
    EXPECT_TRUE((*deformer)->solve(targets, X, so, *state).is_ok());
    return X;
  }
  std::vector<VertexGroup> groups() const {
    VertexGroup base{"base", GroupRole::Fixed, {}}, top{"top", GroupRole::Handle, {}};
    for (int v = 0; v < mesh_.vertex_count(); ++v) {
      if (mesh_.V(v, 2) < 0.1) base.vertices.push_back(v);
      if (mesh_.V(v, 2) > 1.9) top.vertices.push_back(v);
    }
    return {base, top};
  }

  std::string create(const std::string& method, const MethodOptions& options = {}) {
    v1::CreateSessionHeader h;
    h.set_method(method);
    for (const auto& [k, v] : options) (*h.mutable_options())[k] = v;
    for (const auto& g : groups()) {
      v1::VertexGroup* w = h.add_groups();
      w->set_name(g.name);
      w->set_role(g.role == GroupRole::Fixed ? v1::VertexGroup::ROLE_FIXED
                                             : v1::VertexGroup::ROLE_HANDLE);
      for (int v : g.vertices) w->add_vertices(static_cast<std::uint32_t>(v));
    }
    v1::CreateSessionResponse r;
    const grpc::Status s = client_->create_session(client::upload_from_mesh(mesh_), h, &r);
    EXPECT_TRUE(s.ok()) << client::describe(s);
    return r.session_id();
  }

  std::unique_ptr<EditClient> attach(const std::string& id, int iterations = 0,
                                     const client::ResumePoint* resume = nullptr) {
    std::unique_ptr<EditClient> e;
    const grpc::Status s =
        testing::open_edit(*client_, id, &e, static_cast<std::uint32_t>(iterations), resume);
    EXPECT_TRUE(s.ok()) << client::describe(s);
    return e;
  }

  // Frame k of a smooth drag: the top swings about y and slides.
  static Affine drag(int k, int total) {
    const double t = static_cast<double>(k) / total;
    const double angle = 0.6 * std::sin(2 * std::numbers::pi * t);
    Affine A;
    A.leftCols<3>() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
    A.col(3) = Eigen::Vector3d(0.4 * std::sin(4 * std::numbers::pi * t), 0.1 * t, 0.0);
    return A;
  }

  static v1::HandleUpdate update(std::uint64_t seq, const Affine& A) {
    return testing::group_update(seq, "top", A);
  }

  // Reads until a frame covering `seq` arrives.
  static ReceivedFrame wait_for(EditClient& e, std::uint64_t seq) {
    ReceivedFrame f;
    do {
      EXPECT_TRUE(e.read(&f));
    } while (f.frame.sequence() < seq);
    return f;
  }

  std::unique_ptr<server::DeformServer> server_;
  std::unique_ptr<DeformClient> client_;
};

TEST_F(StreamingTest, TwoThousandFramesStayExactAndMatchAnInProcessSolve) {
  const std::string id = create("arap");
  auto edit = attach(id, 2);
  const int total = 2000;
  int late_keyframes = 0, deltas = 0, frames = 0;
  for (int k = 1; k <= total; ++k) {
    ASSERT_TRUE(edit->send(update(static_cast<std::uint64_t>(k), drag(k, total))));
    ReceivedFrame f;
    do {
      ASSERT_TRUE(edit->read(&f));
      ASSERT_TRUE(f.checksum_ok) << "client state differs from the server's at frame "
                                 << f.frame.frame_id();
      // The first two frames may be keyframes (the second can be encoded before the first Ack).
      if (++frames > 2) (f.frame.kind() == v1::Frame::KIND_KEYFRAME ? late_keyframes : deltas)++;
    } while (f.frame.sequence() < static_cast<std::uint64_t>(k));
  }
  EXPECT_EQ(late_keyframes, 0) << "only deltas once the stream runs";
  EXPECT_GE(deltas, total - 2);
  const GridState received = edit->state();
  ASSERT_TRUE(edit->finish().ok());

  // The same 2000 solves here, quantized on the same grid: the integers must be identical.
  auto model = prepare_model("arap", Mesh(mesh_), {});
  ASSERT_TRUE(model.is_ok());
  auto set = GroupSet::create(groups(), mesh_.vertex_count());
  auto deformer = (*model)->factorize(set->constrained());
  ASSERT_TRUE(deformer.is_ok());
  Eigen::MatrixX3d X = mesh_.V, targets = set->rest_targets(mesh_.V);
  auto state = (*deformer)->make_state();
  SolveOptions so;
  so.max_iterations = 2;
  ASSERT_TRUE((*deformer)->solve(targets, X, so, *state).is_ok());  // the attach frame
  for (int k = 1; k <= total; ++k) {
    ASSERT_TRUE(set->set_affine(1, drag(k, total), mesh_.V, targets).is_ok());
    ASSERT_TRUE((*deformer)->solve(targets, X, so, *state).is_ok());
  }
  auto grid = QuantizationGrid::for_bounds(bounding_box(mesh_.V), kDefaultQuantization);
  GridState expected;
  grid->quantize(X, expected);
  std::size_t differing = 0;
  for (std::size_t i = 0; i < expected.size(); ++i)
    differing += std::abs(expected[i] - received[i]) > 1;
  EXPECT_EQ(differing, 0u) << "coordinates more than one grid step from the in-process solve";
}

// Frames split into parts (Frame.payload_parts), coded and decoded concurrently: every kind of
// frame stays exact, and the parts hold consecutive ranges.
class StreamingPartsTest : public StreamingTest {
 protected:
  void configure(server::ServerOptions& o) override {
    o.stream.frame_part_vertices = 40;  // the 320-vertex bar: 8 -> at most 3 parts
    o.stream.frame_max_parts = 3;
  }
};

TEST_F(StreamingPartsTest, FramesInPartsStayExact) {
  const std::string id = create("arap");
  auto edit = attach(id, 1);
  std::map<v1::Frame::Kind, int> kinds, parted;
  const int total = 300;
  for (int k = 1; k <= total; ++k) {
    // A drag, with pauses (sparse deltas while the refinement settles) every 50 frames.
    if (k % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(60));
    ASSERT_TRUE(edit->send(update(static_cast<std::uint64_t>(k), drag(k, total))));
    ReceivedFrame f;
    do {
      ASSERT_TRUE(edit->read(&f));
      ASSERT_TRUE(f.checksum_ok) << "frame " << f.frame.frame_id() << " kind " << f.frame.kind();
      ++kinds[f.frame.kind()];
      if (f.frame.payload_parts_size() > 0) {
        EXPECT_TRUE(f.frame.payload().empty());
        EXPECT_LE(f.frame.payload_parts_size(), 3);
        ++parted[f.frame.kind()];
      }
    } while (f.frame.sequence() < static_cast<std::uint64_t>(k));
  }
  EXPECT_GT(parted[v1::Frame::KIND_KEYFRAME], 0);
  EXPECT_GT(parted[v1::Frame::KIND_DELTA_DENSE] + parted[v1::Frame::KIND_DELTA_SPARSE], total / 2);
  ASSERT_TRUE(edit->finish().ok());
}

TEST_F(StreamingPartsTest, ClientsThatDoNotAcceptPartsGetOnePayload) {
  const std::string id = create("arap");
  // A raw Edit stream without accept_parts (EditClient always accepts them).
  grpc::ClientContext ctx;
  auto stream = client_->stub().Edit(&ctx);
  v1::EditRequest attach;
  attach.mutable_attach()->set_session_id(id);
  ASSERT_TRUE(stream->Write(attach));
  v1::EditResponse r;
  ASSERT_TRUE(stream->Read(&r));
  ASSERT_TRUE(r.has_attached());
  ASSERT_TRUE(stream->Read(&r));
  ASSERT_TRUE(r.has_frame());
  EXPECT_EQ(r.frame().kind(), v1::Frame::KIND_KEYFRAME);
  EXPECT_EQ(r.frame().payload_parts_size(), 0);
  std::vector<std::int32_t> q;
  EXPECT_TRUE(decode_draco_points(r.frame().payload(), mesh_.vertex_count(), q).is_ok());
  EXPECT_EQ(state_checksum(q), r.frame().checksum());
  ctx.TryCancel();
}

TEST_F(StreamingTest, ChecksumMismatchIsRepairedByAKeyframe) {
  const std::string id = create("laplacian");
  auto edit = attach(id);
  ReceivedFrame f = wait_for(*edit, 0);
  for (int k = 1; k <= 3; ++k) {
    ASSERT_TRUE(edit->send(update(static_cast<std::uint64_t>(k), drag(k, 20))));
    f = wait_for(*edit, static_cast<std::uint64_t>(k));
    EXPECT_TRUE(f.checksum_ok);
  }
  edit->corrupt_state_for_testing();
  ASSERT_TRUE(edit->send(update(4, drag(4, 20))));
  f = wait_for(*edit, 4);
  EXPECT_FALSE(f.checksum_ok) << "a delta on a corrupted state must fail its checksum";
  ASSERT_TRUE(edit->send(update(5, drag(5, 20))));
  f = wait_for(*edit, 5);
  EXPECT_EQ(f.frame.kind(), v1::Frame::KIND_KEYFRAME);
  EXPECT_TRUE(f.checksum_ok);
  ASSERT_TRUE(edit->send(update(6, drag(6, 20))));
  f = wait_for(*edit, 6);
  EXPECT_TRUE(f.checksum_ok);
  EXPECT_NE(f.frame.kind(), v1::Frame::KIND_KEYFRAME);
  EXPECT_TRUE(edit->finish().ok());
}

TEST_F(StreamingTest, AReconnectingClientResumesWithDeltas) {
  const std::string id = create("laplacian");
  client::ResumePoint resume;
  {
    auto edit = attach(id);
    for (int k = 1; k <= 5; ++k) {
      ASSERT_TRUE(edit->send(update(static_cast<std::uint64_t>(k), drag(k, 20))));
      wait_for(*edit, static_cast<std::uint64_t>(k));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // let the last Ack land
    resume = edit->resume_point();
    edit->cancel();  // the connection drops
  }
  auto again = attach(id, 0, &resume);
  EXPECT_TRUE(again->attached().resumed());
  EXPECT_EQ(again->attached().last_sequence(), 5u);
  ASSERT_TRUE(again->send(update(6, drag(6, 20))));
  ReceivedFrame f = wait_for(*again, 6);
  EXPECT_TRUE(f.checksum_ok);
  EXPECT_NE(f.frame.kind(), v1::Frame::KIND_KEYFRAME);
  EXPECT_TRUE(again->finish().ok());

  // A resume point the server does not know starts over with a keyframe.
  resume.frame_id += 1000;
  auto stranger = attach(id, 0, &resume);
  EXPECT_FALSE(stranger->attached().resumed());
  ReceivedFrame g;
  ASSERT_TRUE(stranger->read(&g));
  EXPECT_EQ(g.frame.kind(), v1::Frame::KIND_KEYFRAME);
  EXPECT_TRUE(g.checksum_ok);
  EXPECT_TRUE(stranger->finish().ok());
}

TEST_F(StreamingTest, HeldHandlesRefineToTheConvergedSolution) {
  const std::string id = create("arap", {{"tolerance", "1e-7"}});
  auto edit = attach(id, 1);
  const Affine A = drag(5, 20);
  ASSERT_TRUE(edit->send(update(1, A)));
  ReceivedFrame f = wait_for(*edit, 1);
  int refinements = 0, refined_iterations = 0;
  // The server refines until converged or until its budget (2000 iterations) is spent.
  while (!(f.frame.refinement() && f.frame.stats().converged())) {
    ASSERT_LT(refined_iterations, 2000) << "the refinement budget ran out before converging";
    ASSERT_TRUE(edit->read(&f)) << "the stream ended before converging";
    ASSERT_TRUE(f.checksum_ok);
    EXPECT_TRUE(f.frame.refinement());
    ++refinements;
    refined_iterations += static_cast<int>(f.frame.stats().iterations());
  }
  EXPECT_GT(refinements, 1);
  std::printf("refined to convergence in %d frames, %d iterations\n", refinements,
              refined_iterations);
  const Eigen::MatrixX3d served = edit->positions();
  EXPECT_TRUE(edit->finish().ok());

  // A long offline solve of the same targets from rest.
  const Eigen::MatrixX3d X = offline_arap(A, 1e-12);
  const double diag = bounding_box(mesh_.V).diagonal();
  const double diff = (X - served).rowwise().norm().maxCoeff();
  EXPECT_LE(diff, 2e-3 * diag) << "refined result is " << diff / diag
                               << " diagonals from the converged one";
}

// A drag solve that met the method's own (loose) tolerance is refined too, once the handles
// rested: to within a fraction of a grid step of the fixed point, where an offline solve of
// 20000 plain iterations lands.
TEST_F(StreamingTest, ASolveThatMetItsOwnToleranceSettlesOnTheGrid) {
  const std::string id = create("arap", {{"tolerance", "1e-2"}});
  auto edit = attach(id, 100);
  const Affine A = drag(5, 20);
  ASSERT_TRUE(edit->send(update(1, A)));
  ReceivedFrame f = wait_for(*edit, 1);
  EXPECT_FALSE(f.frame.refinement());
  EXPECT_TRUE(f.frame.stats().converged()) << "the drag's solve should meet its loose tolerance";
  int refinements = 0;
  while (!(f.frame.refinement() && f.frame.stats().converged())) {
    ASSERT_LT(refinements, 250) << "the refinement budget ran out before converging";
    ASSERT_TRUE(edit->read(&f)) << "the stream ended before converging";
    EXPECT_TRUE(f.frame.refinement());
    ++refinements;
  }
  const Eigen::MatrixX3d served = edit->positions();
  EXPECT_TRUE(edit->finish().ok());

  const Eigen::MatrixX3d X = offline_arap(A, 0);
  auto grid = QuantizationGrid::for_bounds(bounding_box(mesh_.V), kDefaultQuantization);
  ASSERT_TRUE(grid.is_ok());
  const double steps = (X - served).rowwise().norm().maxCoeff() / grid->step;
  std::printf("settled in %d refinement frames, %.2f grid steps from the fixed point\n",
              refinements, steps);
  EXPECT_LE(steps, 1.0);  // the quantization's own error is up to 0.87 of a step
}

// A refinement delay shorter than what a solve still does after its frame is published (the
// encoding, the deferred rotation fit: ~35 ms at 692k vertices, more than a millisecond here):
// the refinement timer fires while that solve's task runs, and the refinement must still come.
class ImmediateRefinementTest : public StreamingTest {
 protected:
  ImmediateRefinementTest() { mesh_ = cylinder(128, 200, 0.2, 2.0); }
  void configure(server::ServerOptions& o) override { o.stream.refine_delay_ms = 0; }
};

TEST_F(ImmediateRefinementTest, ARefinementDueWhileTheSolveFinishesStillComes) {
  const std::string id = create("arap", {});
  auto edit = attach(id, 1);
  ASSERT_TRUE(edit->send(update(1, drag(5, 20))));
  ReceivedFrame f = wait_for(*edit, 1);
  EXPECT_FALSE(f.frame.refinement());
  // Without refinement frames the stream would stay open: end it after 30 s, failing the test.
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::thread watchdog([&] {
    std::unique_lock lock(mu);
    if (!cv.wait_for(lock, std::chrono::seconds(30), [&] { return done; })) edit->close_writes();
  });
  while (!f.frame.refinement() && edit->read(&f)) {
  }
  {
    std::lock_guard lock(mu);
    done = true;
  }
  cv.notify_one();
  watchdog.join();
  EXPECT_TRUE(f.frame.refinement()) << "no refinement frame came";
  edit->close_writes();
  while (edit->read(&f)) {
  }
  EXPECT_TRUE(edit->finish().ok());
}

// A refinement that would run for many seconds in one chunk (plain iterations, no tolerance).
class LongRefinementTest : public StreamingTest {
 protected:
  LongRefinementTest() { mesh_ = cylinder(32, 100, 0.2, 2.0); }
  void configure(server::ServerOptions& o) override {
    o.stream.refine_chunk_iterations = 100000;
    o.stream.refine_anderson = 0;
    o.stream.refine_tolerance = 0;
    o.stream.refine_grid_steps = 0;
  }
};

TEST_F(LongRefinementTest, AnUpdateCutsTheRefinementInProgressShort) {
  const std::string id = create("arap", {{"tolerance", "0"}});
  auto edit = attach(id, 1);
  ASSERT_TRUE(edit->send(update(1, drag(5, 20))));
  ReceivedFrame f = wait_for(*edit, 1);
  EXPECT_FALSE(f.frame.refinement());
  // Past the 20 ms refinement delay: the long chunk is running.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(edit->send(update(2, drag(6, 20))));
  ASSERT_TRUE(edit->read(&f));
  // The chunk ended at the new update: the next frame is its solve, not the old targets'
  // refinement (which, run to its end, would have come first, seconds later).
  EXPECT_EQ(f.frame.sequence(), 2u);
  EXPECT_FALSE(f.frame.refinement());
  EXPECT_TRUE(f.checksum_ok);
  edit->cancel();
}

TEST_F(StreamingTest, AClientThatStopsReadingGetsTwoFramesThenIsCutOff) {
  const std::string id = create("laplacian");
  auto edit = attach(id);
  edit->set_auto_ack(false);
  for (int k = 1; k <= 300; ++k) {
    if (!edit->send(update(static_cast<std::uint64_t>(k), drag(k, 300)))) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  // Without acks the server wrote at most credit_window = 2 frames, then stopped; after the
  // 400 ms lag limit it closed the stream.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  int frames = 0;
  ReceivedFrame f;
  while (edit->read(&f)) ++frames;
  EXPECT_LE(frames, 2);
  const grpc::Status s = edit->finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
  EXPECT_NE(s.error_message().find("stopped reading"), std::string::npos);
  v1::SessionInfo info;
  ASSERT_TRUE(client_->get_session(id, &info).ok());
  EXPECT_LE(info.frames_sent(), 2u);
  EXPECT_GT(info.updates_dropped(), 100u)
      << "updates while the stream was blocked were not coalesced";
}

}  // namespace
}  // namespace deform

namespace deform {
namespace {

using namespace deform::testing;  // the client names and the server test helpers

struct LimitsFixture {
  explicit LimitsFixture(server::ServerOptions o) {
    o.solver_threads = 1;
    server = testing::start_server(o);
    if (server) client = testing::connect_to(*server);
  }
  ~LimitsFixture() {
    if (server) server->shutdown(std::chrono::milliseconds(100));
  }

  grpc::Status create(const TriangleMesh& m, const std::string& method, bool groups,
                      std::string* id) {
    v1::CreateSessionHeader h;
    h.set_method(method);
    if (groups) {
      v1::VertexGroup* g = h.add_groups();
      g->set_name("base");
      g->set_role(v1::VertexGroup::ROLE_FIXED);
      v1::VertexGroup* t = h.add_groups();
      t->set_name("top");
      t->set_role(v1::VertexGroup::ROLE_HANDLE);
      for (int v = 0; v < m.vertex_count(); ++v) {
        if (m.V(v, 2) < 0.1) g->add_vertices(static_cast<std::uint32_t>(v));
        if (m.V(v, 2) > 1.9) t->add_vertices(static_cast<std::uint32_t>(v));
      }
    }
    v1::CreateSessionResponse r;
    const grpc::Status s = client->create_session(client::upload_from_mesh(m), h, &r);
    if (id) *id = r.session_id();
    return s;
  }

  std::unique_ptr<server::DeformServer> server;
  std::unique_ptr<DeformClient> client;
};

std::uint64_t listed_memory(DeformClient& c, const std::string& id) {
  v1::ListSessionsResponse r;  // listing does not count as activity
  EXPECT_TRUE(c.list_sessions(&r).ok());
  for (const auto& s : r.sessions())
    if (s.session_id() == id) return s.memory_bytes();
  return 0;
}

TEST(Limits, IdleSessionsLoseTheirFactorizationThenExpire) {
  server::ServerOptions o;
  o.limits.factorization_ttl_s = 0.3;
  o.limits.session_ttl_s = 1.5;
  LimitsFixture f(o);
  std::string id;
  ASSERT_TRUE(f.create(cylinder(16, 20, 0.2, 2.0), "arap", true, &id).ok());
  const std::uint64_t full = listed_memory(*f.client, id);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const std::uint64_t released = listed_memory(*f.client, id);
  EXPECT_GT(released, 0u);
  EXPECT_LT(released, full) << "the factorization should have been freed";

  // Editing again refactorizes transparently.
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(testing::open_edit(*f.client, id, &edit).ok());
  ASSERT_TRUE(edit->send(testing::translate_update(1, "top", 0.2)));
  client::ReceivedFrame frame;
  do {
    ASSERT_TRUE(edit->read(&frame));
  } while (frame.frame.sequence() < 1);
  EXPECT_TRUE(frame.checksum_ok);
  EXPECT_TRUE(edit->finish().ok());
  EXPECT_GE(listed_memory(*f.client, id), full);

  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  v1::SessionInfo info;
  EXPECT_EQ(f.client->get_session(id, &info).error_code(), grpc::StatusCode::NOT_FOUND)
      << "the session should have expired";
}

TEST(Limits, TheMemoryBudgetRefusesNewSessionsWithAClearMessage) {
  server::ServerOptions o;
  o.limits.max_memory_bytes = 3u << 20;
  LimitsFixture f(o);
  grpc::Status s;
  int created = 0;
  for (; created < 200; ++created) {
    s = f.create(icosphere(4), "arap", false, nullptr);
    if (!s.ok()) break;
  }
  EXPECT_GT(created, 0);
  EXPECT_LT(created, 200);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
  EXPECT_NE(s.error_message().find("budget"), std::string::npos) << s.error_message();
}

TEST(Limits, TooManyConcurrentFactorizationsAreRefused) {
  server::ServerOptions o;
  o.limits.max_concurrent_factorizations = 1;
  o.limits.max_queued_factorizations = 0;
  LimitsFixture f(o);
  const TriangleMesh big = icosphere(6);
  std::atomic<bool> slow_done{false};
  std::thread slow([&] {
    // Retried when one of the probes below holds the one slot at the moment it asks.
    while (f.create(big, "laplacian", false, nullptr).error_code() ==
           grpc::StatusCode::RESOURCE_EXHAUSTED) {
    }
    slow_done = true;
  });
  grpc::Status s;
  // Until the slow creation ends (its upload alone can take seconds under a sanitizer).
  while (!slow_done) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    v1::DeformRequest req;
    req.set_format(v1::MESH_FORMAT_ARRAYS);
    *req.mutable_arrays() = client::upload_from_mesh(grid(2, 2)).arrays;
    v1::DeformResponse r;
    s = f.client->deform(req, &r);
    if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) break;
  }
  slow.join();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
  EXPECT_NE(s.error_message().find("retry later"), std::string::npos);
}

}  // namespace
}  // namespace deform
