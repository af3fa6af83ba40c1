// Simulated sessions (methods driven by "time": shape_matching) over a real server on loopback:
// the session steps by itself once attached and streams every frame; pause, resume, step and
// reset come over the stream; a slow client gets fewer frames while the simulation keeps its
// time; a restart continues from the snapshot's body; point clouds are accepted by it alone.
// The physics itself is tested in tests/core/shape_matching; here the wire must give exactly
// the core's simulation.
#include <gtest/gtest.h>

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include "deform/methods.h"
#include "mesh/primitives.h"
#include "server_test_util.h"
#include "support/temp_dir.h"

namespace deform::testing {
namespace {

namespace v1 = ::deform::v1;
using Action = v1::SimulationControl;
constexpr double kFrame = 1.0 / 60;  // shape_matching's default time_step

TriangleMesh ball() {
  return icosphere(2);  // 162 vertices on the unit sphere
}

// The handle: the cap z > 0.8.
v1::VertexGroup cap(const TriangleMesh& m) {
  v1::VertexGroup g;
  g.set_name("cap");
  g.set_role(v1::VertexGroup::ROLE_HANDLE);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    if (m.V(v, 2) > 0.8) g.add_vertices(static_cast<std::uint32_t>(v));
  return g;
}

// Reads an Edit stream on its own thread and keeps every frame's stats and positions.
class Collector {
 public:
  struct Got {
    v1::SolveStats stats;
    std::uint64_t sequence = 0;
    Eigen::MatrixX3d X;
  };
  explicit Collector(EditClient& edit) : edit_(edit), thread_([this] { run(); }) {}
  ~Collector() {
    edit_.cancel();
    thread_.join();
  }
  // Waits (at most `timeout`) for a frame that satisfies `pred`, received after the first
  // `after` frames; returns it.
  std::optional<Got> wait_for(const std::function<bool(const Got&)>& pred, std::size_t after = 0,
                              std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    std::unique_lock lock(mu_);
    std::optional<Got> found;
    cv_.wait_for(lock, timeout, [&] {
      for (std::size_t i = after; i < got_.size(); ++i) {
        if (pred(got_[i])) {
          found = got_[i];
          return true;
        }
      }
      return ended_;
    });
    return found;
  }
  std::size_t count() {
    std::lock_guard lock(mu_);
    return got_.size();
  }
  std::vector<Got> frames() {
    std::lock_guard lock(mu_);
    return got_;
  }

 private:
  void run() {
    ReceivedFrame f;
    while (edit_.read(&f)) {
      EXPECT_TRUE(f.checksum_ok);
      std::lock_guard lock(mu_);
      got_.push_back(Got{f.frame.stats(), f.frame.sequence(), edit_.positions()});
      cv_.notify_all();
    }
    std::lock_guard lock(mu_);
    ended_ = true;
    cv_.notify_all();
  }
  EditClient& edit_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Got> got_;
  bool ended_ = false;
  std::thread thread_;
};

class SimulationTest : public ::testing::Test {
 protected:
  void SetUp() override { start(server::ServerOptions{}); }
  void start(server::ServerOptions o) {
    o.solver_threads = 2;
    server_ = start_server(o);
    ASSERT_TRUE(server_);
    client_ = connect_to(*server_);
  }
  std::string create(const TriangleMesh& m, const std::string& method = "shape_matching") {
    v1::CreateSessionHeader h;
    h.set_method(method);
    *h.add_groups() = cap(m);
    v1::CreateSessionResponse r;
    const grpc::Status s =
        client_->create_session(file_upload(Mesh(m), MeshFormat::Obj, v1::MESH_FORMAT_OBJ), h, &r);
    EXPECT_TRUE(s.ok()) << client::describe(s);
    return r.session_id();
  }
  grpc::Status attach(const std::string& id, bool paused, std::unique_ptr<EditClient>* edit) {
    v1::Attach a;
    a.set_session_id(id);
    a.set_paused(paused);
    return EditClient::open(*client_, a, edit);
  }
  v1::Simulation clock(const std::string& id) {
    v1::SessionInfo info;
    EXPECT_TRUE(client_->get_session(id, &info).ok());
    return info.simulation();
  }

  std::unique_ptr<server::DeformServer> server_;
  std::unique_ptr<DeformClient> client_;
};

Eigen::Vector3d centroid(const Eigen::MatrixX3d& X) {
  return X.colwise().mean().transpose();
}

// Paused, every step is one frame of simulated time: the frames are exactly the core's
// simulation of the same mesh, options and handle target, step for step.
TEST_F(SimulationTest, StepsOfAPausedSessionAreTheCoreSimulationStepForStep) {
  const TriangleMesh m = ball();
  const std::string id = create(m);
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(attach(id, /*paused=*/true, &edit).ok());
  Collector frames(*edit);
  ASSERT_TRUE(frames.wait_for([](const auto&) { return true; }));  // the attach frame
  ASSERT_TRUE(edit->send(translate_update(1, "cap", 0.5)));
  ASSERT_TRUE(frames.wait_for([](const auto& g) { return g.sequence == 1; }));

  // The core, independently: same model, same constrained ids, targets = rest cap + 0.5 x.
  auto model = prepare_model("shape_matching", Mesh(m), {});
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  std::vector<int> ids;
  const v1::VertexGroup handle = cap(m);
  for (auto v : handle.vertices()) ids.push_back(static_cast<int>(v));
  auto deformer = (*model)->factorize(ids);
  ASSERT_TRUE(deformer.is_ok());
  auto state = (*deformer)->make_state();
  Eigen::MatrixX3d targets(static_cast<Eigen::Index>(ids.size()), 3);
  for (std::size_t i = 0; i < ids.size(); ++i)
    targets.row(static_cast<Eigen::Index>(i)) = m.V.row(ids[i]) + Eigen::RowVector3d(0.5, 0, 0);
  Eigen::MatrixX3d X = m.V;
  SolveOptions opt;
  opt.drive = Drive{Drive::Kind::Time, 0, nullptr};
  ASSERT_TRUE((*deformer)->solve(targets, X, opt, *state).is_ok());  // the update's frame

  const double step = edit->grid().step;
  for (int k = 1; k <= 6; ++k) {
    const std::size_t seen = frames.count();
    ASSERT_TRUE(edit->control_simulation(Action::ACTION_STEP));
    const auto got = frames.wait_for([](const auto&) { return true; }, seen);
    ASSERT_TRUE(got) << "no frame after step " << k;
    EXPECT_EQ(got->stats.simulated_frames(), 1u);
    EXPECT_NEAR(got->stats.simulated_seconds(), k * kFrame, 1e-12);
    opt.drive.parameter = kFrame;
    ASSERT_TRUE((*deformer)->solve(targets, X, opt, *state).is_ok());
    EXPECT_LE((got->X - X).cwiseAbs().maxCoeff(), 0.5 * step + 1e-12) << "step " << k;
  }
  // The body was pulled along +x by its cap, and the clock did not run meanwhile.
  EXPECT_GT(centroid(X).x() - centroid(m.V).x(), 1e-3);
  const v1::Simulation c = clock(id);
  EXPECT_EQ(c.clock(), v1::Simulation::CLOCK_STATE_PAUSED);
  EXPECT_EQ(c.frames(), 6u);
}

// Running, the session streams frames by itself, simulated time following wall time, and a
// dragged cap pulls the body along.
TEST_F(SimulationTest, ARunningSessionStepsByItselfAndFollowsADrag) {
  const TriangleMesh m = ball();
  const std::string id = create(m);
  std::unique_ptr<EditClient> edit;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(attach(id, /*paused=*/false, &edit).ok());
  Collector frames(*edit);
  ASSERT_TRUE(edit->send(translate_update(1, "cap", 1.0)));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const v1::Simulation c = clock(id);
  EXPECT_EQ(c.clock(), v1::Simulation::CLOCK_STATE_RUNNING);
  // Time kept: integrated plus dropped frames account for the wall time (to a few frames).
  const double accounted = static_cast<double>(c.frames() + c.frames_dropped()) * kFrame;
  EXPECT_NEAR(accounted, wall, 0.1) << c.DebugString();
  EXPECT_NEAR(c.simulated_seconds(), static_cast<double>(c.frames()) * kFrame, 1e-9);
  const std::vector<Collector::Got> got = frames.frames();
  ASSERT_GE(got.size(), 20u) << "frames streamed without any request";
  for (std::size_t i = 1; i < got.size(); ++i)
    EXPECT_GE(got[i].stats.simulated_seconds(), got[i - 1].stats.simulated_seconds());
  EXPECT_EQ(got.back().sequence, 1u);
  // The cap is on its target and the rest of the body followed it part of the way.
  const Eigen::MatrixX3d& X = got.back().X;
  EXPECT_GT(centroid(X).x() - centroid(m.V).x(), 0.2);
  const v1::VertexGroup handle = cap(m);
  for (auto v : handle.vertices()) EXPECT_NEAR(X(v, 0), m.V(v, 0) + 1.0, edit->grid().step);
}

TEST_F(SimulationTest, PauseStopsTheClockResetPutsTheBodyAtRestAndResumeGoesOn) {
  const TriangleMesh m = ball();
  const std::string id = create(m);
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(attach(id, /*paused=*/false, &edit).ok());
  Collector frames(*edit);
  ASSERT_TRUE(edit->send(translate_update(1, "cap", 0.8)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(edit->control_simulation(Action::ACTION_PAUSE));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const v1::Simulation paused = clock(id);
  EXPECT_EQ(paused.clock(), v1::Simulation::CLOCK_STATE_PAUSED);
  EXPECT_GT(paused.frames(), 5u);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(clock(id).frames(), paused.frames()) << "the clock ran while paused";

  const std::size_t seen = frames.count();
  ASSERT_TRUE(edit->control_simulation(Action::ACTION_RESET));
  const auto reset =
      frames.wait_for([](const auto& g) { return g.stats.simulated_seconds() == 0; }, seen);
  ASSERT_TRUE(reset);
  EXPECT_LE((reset->X - m.V).cwiseAbs().maxCoeff(), 0.5 * edit->grid().step + 1e-12);
  EXPECT_EQ(clock(id).clock(), v1::Simulation::CLOCK_STATE_PAUSED);

  ASSERT_TRUE(edit->control_simulation(Action::ACTION_RESUME));
  const auto resumed = frames.wait_for(
      [](const auto& g) { return g.stats.simulated_seconds() >= 10 * kFrame; }, seen);
  ASSERT_TRUE(resumed) << "no frames after resume";
  EXPECT_EQ(clock(id).clock(), v1::Simulation::CLOCK_STATE_RUNNING);
}

// A client that stops reading gets no more frames than its credit, while the simulation keeps
// stepping in time; when it reads again it gets the newest body, not a backlog.
TEST_F(SimulationTest, ASlowClientGetsFewerFramesWhileTheSimulationKeepsItsTime) {
  const TriangleMesh m = ball();
  const std::string id = create(m);
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(attach(id, /*paused=*/false, &edit).ok());
  edit->set_auto_ack(false);
  ASSERT_TRUE(edit->send(translate_update(1, "cap", 0.8)));
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  v1::SessionInfo info;
  ASSERT_TRUE(client_->get_session(id, &info).ok());
  EXPECT_GE(info.simulation().frames(), 30u) << "the simulation waited for the client";
  EXPECT_LE(info.frames_sent(), 4u) << "frames were written beyond the client's credit";
  edit->set_auto_ack(true);
  ReceivedFrame f;
  double newest = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (newest < info.simulation().simulated_seconds() &&
         std::chrono::steady_clock::now() < until && edit->read(&f))
    newest = f.frame.stats().simulated_seconds();
  EXPECT_GE(newest, info.simulation().simulated_seconds());
  edit->cancel();
}

TEST_F(SimulationTest, SessionsThatAreNotSimulatedRefuseClockControls) {
  const TriangleMesh m = ball();
  const std::string id = create(m, "arap");
  std::unique_ptr<EditClient> edit;
  const grpc::Status paused = attach(id, /*paused=*/true, &edit);
  EXPECT_EQ(paused.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << client::describe(paused);
  ASSERT_TRUE(attach(id, /*paused=*/false, &edit).ok());
  ReceivedFrame f;
  ASSERT_TRUE(edit->read(&f));
  ASSERT_TRUE(edit->control_simulation(Action::ACTION_PAUSE));
  while (edit->read(&f)) {
  }
  const grpc::Status s = edit->finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << client::describe(s);
  EXPECT_NE(s.error_message().find("not simulated"), std::string::npos) << s.error_message();
}

TEST_F(SimulationTest, PointCloudsAreAcceptedByShapeMatchingAlone) {
  TriangleMesh cloud = ball();
  cloud.F.resize(0, 3);
  const client::MeshUpload up = client::upload_from_mesh(cloud);
  v1::CreateSessionHeader h;
  h.set_method("shape_matching");
  *h.add_groups() = cap(cloud);
  v1::CreateSessionResponse r;
  const grpc::Status ok = client_->create_session(up, h, &r);
  ASSERT_TRUE(ok.ok()) << client::describe(ok);
  EXPECT_EQ(r.vertex_count(), 162u);
  EXPECT_EQ(r.face_count(), 0u);
  EXPECT_TRUE(r.validation().warnings().empty()) << r.validation().DebugString();
  std::unique_ptr<EditClient> edit;
  ASSERT_TRUE(attach(r.session_id(), /*paused=*/true, &edit).ok());
  ASSERT_TRUE(edit->send(translate_update(1, "cap", 0.5)));
  ASSERT_TRUE(edit->control_simulation(Action::ACTION_STEP));
  ReceivedFrame f;
  while (edit->read(&f) && f.frame.stats().simulated_frames() == 0) {
  }
  EXPECT_EQ(f.frame.stats().simulated_frames(), 1u);
  edit->cancel();

  h.set_method("arap");
  const grpc::Status refused = client_->create_session(up, h, &r);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(refused.error_message().find("no faces"), std::string::npos) << refused.error_message();
}

// Steps a paused session `steps` times after a drag, each answered before the next; returns
// the last frame's positions.
Eigen::MatrixX3d step_paused(EditClient& edit, Collector& frames, int steps) {
  for (int k = 0; k < steps; ++k) {
    const std::size_t seen = frames.count();
    EXPECT_TRUE(edit.control_simulation(Action::ACTION_STEP));
    EXPECT_TRUE(frames.wait_for([](const auto&) { return true; }, seen));
  }
  return frames.frames().back().X;
}

// A simulated session's body (positions and velocities) and clock are in its snapshot: after a
// restart it goes on exactly as a session that was never interrupted.
TEST(SimulationSnapshot, ARestartedSimulationContinuesExactlyWhereItStopped) {
  const TriangleMesh m = ball();
  const auto upload = file_upload(Mesh(m), MeshFormat::Obj, v1::MESH_FORMAT_OBJ);
  v1::CreateSessionHeader h;
  h.set_method("shape_matching");
  *h.add_groups() = cap(m);
  auto run = [&](server::DeformServer& s, std::string* id, int steps, bool drag) {
    auto c = connect_to(s);
    EXPECT_TRUE(wait_until_serving(*c));
    if (id->empty()) {
      v1::CreateSessionResponse r;
      EXPECT_TRUE(c->create_session(upload, h, &r).ok());
      *id = r.session_id();
    }
    v1::Attach a;
    a.set_session_id(*id);
    a.set_paused(true);
    std::unique_ptr<EditClient> edit;
    EXPECT_TRUE(EditClient::open(*c, a, &edit).ok());
    Collector frames(*edit);
    EXPECT_TRUE(frames.wait_for([](const auto&) { return true; }));
    if (drag) {
      EXPECT_TRUE(edit->send(translate_update(1, "cap", 0.6)));
      EXPECT_TRUE(frames.wait_for([](const auto& g) { return g.sequence == 1; }));
    }
    return step_paused(*edit, frames, steps);
  };

  server::ServerOptions plain;
  plain.solver_threads = 1;
  Eigen::MatrixX3d uninterrupted;
  {
    auto s = start_server(plain);
    ASSERT_TRUE(s);
    std::string id;
    uninterrupted = run(*s, &id, 8, true);
  }

  TempDir dir("simulation-snapshot");
  server::ServerOptions stored = plain;
  stored.data_dir = dir.path();
  std::string id;
  {
    auto s = start_server(stored);
    ASSERT_TRUE(s);
    (void)run(*s, &id, 3, true);
    EXPECT_TRUE(s->shutdown(std::chrono::milliseconds(500)));  // writes every snapshot
  }
  auto s = start_server(stored);
  ASSERT_TRUE(s);
  const Eigen::MatrixX3d resumed = run(*s, &id, 5, false);
  EXPECT_EQ(resumed, uninterrupted);
  auto c = connect_to(*s);
  v1::SessionInfo info;
  ASSERT_TRUE(c->get_session(id, &info).ok());
  EXPECT_EQ(info.simulation().frames(), 8u);
  EXPECT_NEAR(info.simulation().simulated_seconds(), 8 * kFrame, 1e-12);
  EXPECT_TRUE(s->shutdown(std::chrono::milliseconds(500)));
}

}  // namespace
}  // namespace deform::testing
