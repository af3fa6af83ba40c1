// Requests that must not hold the server without bound or poison its state, each against a real
// server on loopback: iteration caps, solves that end with their call, shutdown with a solve
// running, targets out of range, the sequence rule, point clouds, cancelled uploads and
// snapshots that cannot be written.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include "client/client.h"
#include "deform/methods.h"
#include "mesh/primitives.h"
#include "server/server.h"
#include "server/server_test_util.h"

namespace deform {
namespace {

using client::DeformClient;
using client::EditClient;
using client::ReceivedFrame;
namespace v1 = ::deform::v1;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::unique_ptr<server::DeformServer> start_server(server::ServerOptions o = {}) {
  o.solver_threads = 2;
  return testing::start_server(o);
}

DeformClient connect(const server::DeformServer& server,
                     std::chrono::milliseconds timeout = std::chrono::milliseconds(30'000)) {
  client::ConnectOptions c;
  c.address = server.address();
  c.timeout = timeout;
  return DeformClient(c);
}

// A cylinder of `height` with its base ring fixed and its top ring a handle.
std::vector<v1::VertexGroup> base_and_top(const TriangleMesh& m, double height) {
  return testing::base_and_top(m.V, 0.05 * height, 0.95 * height);
}

v1::GroupTarget translate(const std::string& group, double dx) {
  v1::GroupTarget t;
  t.set_group(group);
  const double m[12] = {1, 0, 0, dx, 0, 1, 0, 0, 0, 0, 1, 0};
  for (double x : m) t.mutable_affine()->add_m(x);
  return t;
}

// A one-shot ARAP Deform of a cylinder of about 13k vertices, asking for `iterations` with the
// tolerance test off: 100000 iterations take minutes.
v1::DeformRequest long_deform(std::uint32_t iterations) {
  const TriangleMesh m = cylinder(64, 200, 0.2, 2.0);
  v1::DeformRequest r;
  r.set_format(v1::MESH_FORMAT_ARRAYS);
  *r.mutable_arrays() = client::upload_from_mesh(m).arrays;
  r.set_method("arap");
  (*r.mutable_options())["tolerance"] = "0";
  for (const auto& g : base_and_top(m, 2.0)) *r.add_groups() = g;
  *r.add_targets() = translate("top", 0.5);
  r.set_iterations(iterations);
  return r;
}

v1::DeformRequest small_deform() {
  const TriangleMesh m = cylinder(16, 20, 0.2, 2.0);
  v1::DeformRequest r;
  r.set_format(v1::MESH_FORMAT_ARRAYS);
  *r.mutable_arrays() = client::upload_from_mesh(m).arrays;
  for (const auto& g : base_and_top(m, 2.0)) *r.add_groups() = g;
  *r.add_targets() = translate("top", 0.3);
  return r;
}

std::string create_bar(DeformClient& c, grpc::Status* status = nullptr) {
  const TriangleMesh m = cylinder(16, 20, 0.2, 2.0);
  v1::CreateSessionHeader h;
  h.set_method("arap");
  for (const auto& g : base_and_top(m, 2.0)) *h.add_groups() = g;
  v1::CreateSessionResponse r;
  const grpc::Status s = c.create_session(client::upload_from_mesh(m), h, &r);
  if (status) *status = s;
  return r.session_id();
}

TEST(Hardening, DeformRefusesIterationsAboveTheCap) {
  auto server = start_server();
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  v1::DeformRequest r = small_deform();
  r.set_iterations(2147483647u);
  v1::DeformResponse out;
  const grpc::Status s = c.deform(r, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << client::describe(s);
  EXPECT_NE(s.error_message().find("100000"), std::string::npos) << s.error_message();
}

TEST(Hardening, ACancelledDeformReleasesItsSlot) {
  server::ServerOptions o;
  o.limits.max_concurrent_factorizations = 1;
  auto server = start_server(o);
  ASSERT_TRUE(server);
  // Minutes of work behind a 1 s deadline.
  DeformClient impatient = connect(*server, std::chrono::milliseconds(1000));
  v1::DeformResponse out;
  const grpc::Status s = impatient.deform(long_deform(100000), &out);
  // The client's own deadline (DEADLINE_EXCEEDED), or the server's answer when its solve
  // noticed the deadline first (CANCELLED, "... its deadline passed"): a race either may win.
  EXPECT_TRUE(s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED ||
              (s.error_code() == grpc::StatusCode::CANCELLED &&
               s.error_message().find("deadline") != std::string::npos))
      << client::describe(s);
  // The only heavy-work slot comes back: the next one-shot call is served, not queued behind
  // the abandoned solve.
  const auto start = Clock::now();
  DeformClient next = connect(*server, std::chrono::milliseconds(20'000));
  const grpc::Status t = next.deform(small_deform(), &out);
  EXPECT_TRUE(t.ok()) << client::describe(t);
  const double released = seconds_since(start);
  RecordProperty("slot_released_ms", std::to_string(static_cast<int>(released * 1000)));
  std::printf("the next Deform was answered %.0f ms after the cancelled one's deadline\n",
              released * 1000);
  EXPECT_LT(released, 10.0);
  EXPECT_EQ(server->service().solver_threads().running(), 0);
}

TEST(Hardening, ShutdownEndsARunningSolveWithinTheGrace) {
  auto server = start_server();
  ASSERT_TRUE(server);
  grpc::Status deform_status;
  std::thread call([&] {
    DeformClient c = connect(*server, std::chrono::milliseconds(300'000));
    v1::DeformResponse out;
    deform_status = c.deform(long_deform(100000), &out);
  });
  // Wait until the solve runs (parse, precompute and factorization come first).
  const auto wait_start = Clock::now();
  while (server->service().solver_threads().running() == 0 && seconds_since(wait_start) < 30) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(server->service().solver_threads().running(), 1);
  const auto start = Clock::now();
  EXPECT_TRUE(server->shutdown(std::chrono::milliseconds(200)));
  const double took = seconds_since(start);
  call.join();
  std::printf("shutdown with a solve running took %.0f ms (grace 200 ms)\n", took * 1000);
  EXPECT_LT(took, 5.0);
  EXPECT_FALSE(deform_status.ok());
}

// Reads frames until one reports `sequence` (at most `limit` frames).
bool read_until_sequence(EditClient& e, std::uint64_t sequence, int limit = 200) {
  ReceivedFrame f;
  for (int i = 0; i < limit && e.read(&f); ++i) {
    if (f.frame.sequence() == sequence) return true;
  }
  return false;
}

TEST(Hardening, TargetsFarOutsideTheMeshAreRefusedAndNotKept) {
  auto server = start_server();
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  const std::string id = create_bar(c);
  ASSERT_FALSE(id.empty());
  for (double dx : {1e20, 1e200, 1e308}) {
    v1::Attach a;
    a.set_session_id(id);
    std::unique_ptr<EditClient> e;
    ASSERT_TRUE(EditClient::open(c, a, &e).ok());
    v1::HandleUpdate u;
    u.set_sequence(1);
    *u.add_targets() = translate("top", dx);
    e->send(u);
    ReceivedFrame f;
    while (e->read(&f)) {
    }
    const grpc::Status s = e->finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << dx << ": " << client::describe(s);
    EXPECT_NE(s.error_message().find("'top'"), std::string::npos) << s.error_message();
  }
  // Nothing bad was stored: a new stream solves and streams the rest pose.
  v1::Attach a;
  a.set_session_id(id);
  std::unique_ptr<EditClient> e;
  ASSERT_TRUE(EditClient::open(c, a, &e).ok());
  ReceivedFrame f;
  ASSERT_TRUE(e->read(&f));
  const Eigen::MatrixX3d X = e->positions();
  EXPECT_TRUE(X.allFinite());
  EXPECT_LT(X.cwiseAbs().maxCoeff(), 3.0);
  e->cancel();
}

TEST(Hardening, FramesReportTheSequenceOfTheUpdateAppliedLast) {
  auto server = start_server();
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  const std::string id = create_bar(c);
  v1::Attach a;
  a.set_session_id(id);
  std::unique_ptr<EditClient> e;
  ASSERT_TRUE(EditClient::open(c, a, &e).ok());
  for (std::uint64_t seq : {10u, 5u, 7u}) {
    v1::HandleUpdate u;
    u.set_sequence(seq);
    *u.add_targets() = translate("top", 0.01 * static_cast<double>(seq));
    ASSERT_TRUE(e->send(u));
    EXPECT_TRUE(read_until_sequence(*e, seq)) << "no frame reported sequence " << seq;
  }
  v1::SessionInfo info;
  ASSERT_TRUE(c.get_session(id, &info).ok());
  EXPECT_EQ(info.last_sequence(), 7u);
  e->cancel();
}

TEST(Hardening, APointCloudIsRefusedAtUploadForMethodsThatNeedFaces) {
  auto server = start_server();
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  client::MeshUpload upload;
  upload.format = v1::MESH_FORMAT_OBJ;
  upload.bytes = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
  for (const char* method : {"arap", "laplacian", "lse"}) {
    v1::CreateSessionHeader h;
    h.set_method(method);
    v1::CreateSessionResponse r;
    const grpc::Status s = c.create_session(upload, h, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << method << ": " << client::describe(s);
    EXPECT_NE(s.error_message().find("no faces"), std::string::npos) << s.error_message();
    EXPECT_NE(s.error_message().find(method), std::string::npos) << s.error_message();
  }
}

TEST(Hardening, ACreateSessionWhoseClientGaveUpLeavesNoSession) {
  auto server = start_server();
  ASSERT_TRUE(server);
  const TriangleMesh m = cylinder(64, 200, 0.2, 2.0);
  const client::MeshUpload upload = client::upload_from_mesh(m);
  v1::CreateSessionHeader h;
  h.set_method("arap");
  for (const auto& g : base_and_top(m, 2.0)) *h.add_groups() = g;
  struct Call {
    double deadline_ms;  // 0 = none
    grpc::StatusCode code;
    double elapsed_ms;
  };
  std::map<std::string, Call> calls;  // by the session label each call asks for
  auto call = [&](const std::string& label, double deadline_ms) {
    DeformClient c = deadline_ms > 0 ? connect(*server, std::chrono::milliseconds(std::max(
                                                            1, static_cast<int>(deadline_ms))))
                                     : connect(*server);
    h.set_label(label);
    v1::CreateSessionResponse r;
    const auto t = Clock::now();
    const grpc::StatusCode code = c.create_session(upload, h, &r).error_code();
    calls[label] = {deadline_ms, code, 1e3 * seconds_since(t)};
    return calls[label];
  };
  // The time a creation takes here (upload, precompute, factorization), without a deadline.
  std::vector<double> unlimited;
  for (int i = 0; i < 3; ++i) {
    const Call c = call("unlimited-" + std::to_string(i), 0);
    ASSERT_EQ(c.code, grpc::StatusCode::OK);
    unlimited.push_back(c.elapsed_ms);
  }
  const double base_ms = *std::min_element(unlimited.begin(), unlimited.end());
  // Deadlines that expire early in the build, around the moment it is published, and after.
  for (double f : {0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.6, 0.8, 0.9, 1.0, 1.1, 1.2, 1.5, 2.0, 10.0}) {
    call("deadline-x" + std::to_string(f), f * base_ms);
  }
  // Let every abandoned build finish, then look at what exists.
  const auto start = Clock::now();
  while (server->service().inflight() > 0 && seconds_since(start) < 30) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::set<std::string> exist;
  for (const auto& s : server->service().sessions().list()) exist.insert(s->label());

  // The fastest creation seen, with or without a deadline.
  double fastest_ms = base_ms;
  int created_with_deadline = 0;
  for (const auto& [label, c] : calls) {
    if (c.code != grpc::StatusCode::OK) continue;
    EXPECT_TRUE(exist.count(label)) << label << ": its creator got an id, and it is gone";
    fastest_ms = std::min(fastest_ms, c.elapsed_ms);
    if (c.deadline_ms > 0) ++created_with_deadline;
  }
  // A call whose deadline passes while the server's answer is on its way is the one case the two
  // ends can see differently: the server wrote OK before the deadline, and the client's deadline
  // fired before it read the answer; no server can tell that from a delivered answer. That needs
  // a build at least as fast as the deadline, so a call that gave up in less than half the
  // fastest creation seen gave up during its build, and must have left nothing.
  int gave_up_early = 0;
  for (const auto& [label, c] : calls) {
    if (c.code == grpc::StatusCode::OK) continue;
    const bool early = c.deadline_ms < 0.5 * fastest_ms;
    if (early) ++gave_up_early;
    if (!exist.count(label)) continue;
    EXPECT_FALSE(early) << label << " gave up after " << c.deadline_ms
                        << " ms (the fastest creation took " << fastest_ms
                        << " ms) and its session exists";
    EXPECT_EQ(c.code, grpc::StatusCode::DEADLINE_EXCEEDED)
        << label << " was refused and its session exists";
  }
  EXPECT_GE(gave_up_early, 2) << "too few calls gave up during their build; creations took "
                              << base_ms << " ms without a deadline, " << fastest_ms
                              << " ms at the fastest";
  EXPECT_GE(created_with_deadline, 1) << "no deadline was long enough to create a session";
}

// Writes of files larger than `bytes` fail (EFBIG) while this lives; SIGXFSZ is ignored so that
// the write returns an error instead of killing the process.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &saved_);
    previous_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit l = saved_;
    l.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &l);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &saved_);
    std::signal(SIGXFSZ, previous_);
  }

 private:
  rlimit saved_{};
  void (*previous_)(int) = nullptr;
};

TEST(Hardening, ASnapshotThatCannotBeWrittenIsAnErrorNotASilentLoss) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("deform-hardening-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  server::ServerOptions o;
  o.data_dir = dir.string();
  auto server = start_server(o);
  ASSERT_TRUE(server);
  // Restoring an empty folder takes a moment; wait for it.
  client::ConnectOptions once;  // the failure itself, not retries of it
  once.address = server->address();
  once.retry_for = std::chrono::milliseconds(0);
  DeformClient c(once);
  ASSERT_TRUE(testing::wait_until_serving(c, 200, std::chrono::milliseconds(10)));
  {
    FileSizeLimit full(64);  // smaller than any snapshot: as on a full disk
    grpc::Status s;
    create_bar(c, &s);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << client::describe(s);
    EXPECT_EQ(s.error_message().find(dir.string()), std::string::npos) << s.error_message();
  }
  EXPECT_EQ(server->service().sessions().size(), 0u);
  v1::ServerInfo info;
  ASSERT_TRUE(c.server_info(&info).ok());
  EXPECT_GE(info.snapshot_failures(), 1u);
  EXPECT_FALSE(info.last_snapshot_error().empty());

  // A session saved while the disk had room, whose final snapshot at shutdown fails: the
  // shutdown says so (deformd exits non-zero).
  grpc::Status s;
  ASSERT_FALSE(create_bar(c, &s).empty()) << client::describe(s);
  {
    FileSizeLimit full(64);
    EXPECT_FALSE(server->shutdown(std::chrono::milliseconds(100)));
  }
  server.reset();
  std::filesystem::remove_all(dir);
}

// Opens a CreateSession upload and sends its header; the caller keeps the stream open.
struct OpenUpload {
  grpc::ClientContext context;
  v1::CreateSessionResponse response;
  std::unique_ptr<grpc::ClientWriter<v1::CreateSessionRequest>> writer;

  OpenUpload(DeformClient& c, v1::MeshFormat format = v1::MESH_FORMAT_OBJ) {
    c.prepare(context, /*deadline=*/false);
    writer = c.stub().CreateSession(&context, &response);
    v1::CreateSessionRequest r;
    r.mutable_header()->set_format(format);
    r.mutable_header()->set_method("arap");
    writer->Write(r);
  }
  grpc::Status finish() {
    writer->WritesDone();
    return writer->Finish();
  }
};

TEST(Hardening, UploadsOpenAtOnceAreBounded) {
  server::ServerOptions o;
  o.limits.max_concurrent_uploads = 2;
  auto server = start_server(o);
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  OpenUpload a(c), b(c);
  // Both headers are taken before the third arrives.
  const auto start = Clock::now();
  while (server->service().inflight() < 2 && seconds_since(start) < 10) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  OpenUpload third(c);
  const grpc::Status s = third.finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
  EXPECT_NE(s.error_message().find("uploads"), std::string::npos) << s.error_message();
  a.context.TryCancel();
  b.context.TryCancel();
  (void)a.finish();
  (void)b.finish();
}

TEST(Hardening, AnUploadThatSendsNothingIsCancelled) {
  server::ServerOptions o;
  o.limits.upload_idle_s = 0.3;
  auto server = start_server(o);
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  const auto start = Clock::now();
  OpenUpload stalled(c);
  // The client sends nothing more; the server ends the call.
  const grpc::Status s = stalled.writer->Finish();
  const double took = seconds_since(start);
  std::printf("a stalled upload was ended after %.0f ms (idle limit 300 ms)\n", took * 1000);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::CANCELLED) << client::describe(s);
  EXPECT_LT(took, 5.0);
  EXPECT_EQ(server->service().sessions().size(), 0u);
}

TEST(Hardening, UploadBuffersCountAgainstTheMemoryBudget) {
  server::ServerOptions o;
  o.limits.max_memory_bytes = 2u << 20;
  auto server = start_server(o);
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  // About 205k vertices: 4.9 MB of positions, more than the whole budget.
  const client::MeshUpload big = client::upload_from_mesh(cylinder(256, 800, 0.2, 2.0));
  v1::CreateSessionHeader h;
  h.set_method("arap");
  v1::CreateSessionResponse r;
  const grpc::Status s = c.create_session(big, h, &r, 256u << 10);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
  EXPECT_NE(s.error_message().find("the upload"), std::string::npos) << s.error_message();
}

TEST(Hardening, AMeshWhoseEstimateDoesNotFitIsRefusedBeforeItIsBuilt) {
  server::ServerOptions o;
  o.limits.max_memory_bytes = 8u << 20;  // the 13k-vertex cylinder's estimate is ~13 MB
  auto server = start_server(o);
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  v1::CreateSessionHeader h;
  h.set_method("arap");
  v1::CreateSessionResponse r;
  const grpc::Status s =
      c.create_session(client::upload_from_mesh(cylinder(64, 200, 0.2, 2.0)), h, &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
  EXPECT_NE(s.error_message().find("estimated peak"), std::string::npos) << s.error_message();
  v1::DeformResponse out;
  const grpc::Status d = c.deform(long_deform(1), &out);
  EXPECT_EQ(d.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(d);
  // A mesh that fits is served.
  ASSERT_FALSE(create_bar(c).empty());
}

// Admission by the method's own estimate (MethodSpec::peak_bytes_per_vertex): a mesh whose
// ARAP session fits is refused for lse (11 KB per vertex), named as the method's system.
TEST(Hardening, AMethodWithALargerPeakIsAdmittedByItsOwnEstimate) {
  server::ServerOptions o;
  o.limits.max_memory_bytes = 48u << 20;  // 13k vertices: ~13 MB for arap, ~145 MB for lse
  auto server = start_server(o);
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  const TriangleMesh mesh = cylinder(64, 200, 0.2, 2.0);
  for (const char* method : {"arap", "lse"}) {
    v1::CreateSessionHeader h;
    h.set_method(method);
    for (const auto& g : base_and_top(mesh, 2.0)) *h.add_groups() = g;
    v1::CreateSessionResponse r;
    const grpc::Status s = c.create_session(client::upload_from_mesh(mesh), h, &r);
    if (std::string(method) == "arap") {
      EXPECT_TRUE(s.ok()) << client::describe(s);
      if (s.ok()) {
        EXPECT_TRUE(c.close_session(r.session_id()).ok());
      }
    } else {
      EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
      EXPECT_NE(s.error_message().find("the method's system"), std::string::npos)
          << s.error_message();
    }
  }
  auto lse = find_method("lse");
  ASSERT_TRUE(lse.is_ok());
  EXPECT_GT(*estimated_peak_bytes_per_vertex(**lse, {}), 1024);
  auto ms = find_method("multiscale");
  ASSERT_TRUE(ms.is_ok());
  EXPECT_GT(*estimated_peak_bytes_per_vertex(**ms, {{"base", "lse"}}),
            *estimated_peak_bytes_per_vertex(**ms, {}));
}

TEST(Hardening, RefactorizingAfterTheIdleTimeoutPassesTheMemoryBudget) {
  server::ServerOptions o;
  o.limits.max_memory_bytes = 64u << 20;
  o.limits.factorization_ttl_s = 0.2;
  auto server = start_server(o);
  ASSERT_TRUE(server);
  DeformClient c = connect(*server);
  // A session of ~13k vertices, edited once, then idle until its factorization is released.
  const TriangleMesh big = cylinder(64, 200, 0.2, 2.0);
  v1::CreateSessionHeader h;
  h.set_method("arap");
  for (const auto& g : base_and_top(big, 2.0)) *h.add_groups() = g;
  v1::CreateSessionResponse created;
  ASSERT_TRUE(c.create_session(client::upload_from_mesh(big), h, &created).ok());
  const std::string id = created.session_id();
  auto session = server->service().sessions().get(id);
  ASSERT_TRUE(session.is_ok());
  const auto start = Clock::now();
  while ((*session)->factorized() && seconds_since(start) < 30) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE((*session)->factorized());
  // Other sessions take the room it had.
  const TriangleMesh filler = cylinder(64, 100, 0.2, 1.0);
  v1::CreateSessionHeader fh;
  fh.set_method("arap");
  for (const auto& g : base_and_top(filler, 1.0)) *fh.add_groups() = g;
  int fillers = 0;
  for (; fillers < 64; ++fillers) {
    v1::CreateSessionResponse r;
    const grpc::Status s = c.create_session(client::upload_from_mesh(filler), fh, &r);
    if (!s.ok()) {
      EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
      break;
    }
  }
  ASSERT_GT(fillers, 0);
  // Then small ones, until less room is left than one of them needs (a few hundred KB).
  for (int small = 0; small < 200; ++small) {
    grpc::Status s;
    if (create_bar(c, &s).empty()) {
      EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
      break;
    }
  }
  // Editing the idle session again would build its factorization past the budget: refused.
  v1::Attach a;
  a.set_session_id(id);
  std::unique_ptr<EditClient> e;
  ASSERT_TRUE(EditClient::open(c, a, &e).ok());
  ReceivedFrame f;
  const bool framed = e->read(&f);
  EXPECT_FALSE(framed) << "the session was refactorized past the budget";
  if (framed) e->cancel();
  const grpc::Status s = e->finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << client::describe(s);
  EXPECT_NE(s.error_message().find("refactorizing"), std::string::npos) << s.error_message();
  EXPECT_FALSE((*session)->factorized());
}

TEST(Hardening, StrangersTakeNoWorkSlot) {
  const std::filesystem::path tokens =
      std::filesystem::temp_directory_path() / ("deform-tokens-" + std::to_string(getpid()));
  {
    std::FILE* f = std::fopen(tokens.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("0123456789abcdef0123 alice\n", f);
    std::fclose(f);
  }
  server::ServerOptions o;
  o.security.tokens_file = tokens.string();
  o.limits.max_concurrent_factorizations = 1;
  o.limits.max_queued_factorizations = 0;  // one slot in all
  auto server = start_server(o);
  ASSERT_TRUE(server);
  client::ConnectOptions alice_options;
  alice_options.address = server->address();
  alice_options.token = "0123456789abcdef0123";
  alice_options.timeout = std::chrono::milliseconds(1500);
  // Alice holds the only slot with a long solve; strangers are refused for who they are, not
  // queued or turned away for lack of room.
  std::thread hold([&] {
    DeformClient alice(alice_options);
    v1::DeformResponse out;
    (void)alice.deform(long_deform(100000), &out);
  });
  const auto start = Clock::now();
  while (server->service().solver_threads().running() == 0 && seconds_since(start) < 30) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  DeformClient stranger = connect(*server);
  for (int i = 0; i < 5; ++i) {
    v1::DeformResponse out;
    const grpc::Status s = stranger.deform(small_deform(), &out);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << client::describe(s);
    v1::SetGroupsResponse g;
    const grpc::Status t = stranger.set_groups("0123456789abcdef", {}, &g);
    EXPECT_EQ(t.error_code(), grpc::StatusCode::UNAUTHENTICATED) << client::describe(t);
  }
  hold.join();
  std::filesystem::remove(tokens);
}

}  // namespace
}  // namespace deform
