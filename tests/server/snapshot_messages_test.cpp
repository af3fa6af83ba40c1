// Corrupt snapshots through a real server: the DATA_LOSS that reaches clients names the
// session, never the data-dir path (kept apart for the log).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "client/client.h"
#include "server/server.h"
#include "server/server_test_util.h"
#include "server/snapshot.h"

namespace deform {
namespace {

namespace fs = std::filesystem;

std::string temp_folder() {
  std::string p = (fs::temp_directory_path() / "deform-snap-XXXXXX").string();
  EXPECT_NE(mkdtemp(p.data()), nullptr);
  return p;
}

void write_snapshot(server::SnapshotStore& store, const std::string& id) {
  server::snap::SessionMesh m;
  m.set_session_id(id);
  m.set_method("laplacian");
  ASSERT_TRUE(store.write_mesh(m).is_ok());
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_all(const std::string& path, const std::string& data) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << data;
}

TEST(SnapshotMessages, CorruptFilesAreNamedBySessionNotByPath) {
  const std::string dir = temp_folder();
  auto store = server::SnapshotStore::open(dir);
  ASSERT_TRUE(store.is_ok());
  const std::vector<std::pair<std::string, std::function<void(const std::string&)>>> damage = {
      {"flip",
       [](const std::string& p) {
         std::string d = read_all(p);
         d.back() ^= 0x55;
         write_all(p, d);
       }},
      {"truncate",
       [](const std::string& p) { write_all(p, read_all(p).substr(0, read_all(p).size() - 1)); }},
      {"magic",
       [](const std::string& p) {
         write_all(p, "NOTASNAPSHOT-AT-ALL-BUT-LONG-ENOUGH-FOR-A-HEADER");
       }},
      {"empty", [](const std::string& p) { write_all(p, ""); }},
  };
  for (const auto& [how, hurt] : damage) {
    const std::string id = "sess-" + how;
    write_snapshot(**store, id);
    hurt((*store)->dir() + "/" + id + ".mesh");
  }
  // A good mesh with a broken state file.
  write_snapshot(**store, "sess-state");
  write_all((*store)->dir() + "/sess-state.state", "garbage");

  const auto loaded = (*store)->load_all();
  ASSERT_EQ(loaded.size(), damage.size() + 1);
  for (const auto& l : loaded) {
    EXPECT_EQ(l.status.code(), ErrorCode::DataLoss) << l.session_id;
    const std::string& m = l.status.message();
    EXPECT_NE(m.find("session '" + l.session_id + "'"), std::string::npos) << m;
    EXPECT_EQ(m.find(dir), std::string::npos) << "the data-dir path reached the message: " << m;
    EXPECT_EQ(m.find((*store)->dir()), std::string::npos) << m;
    EXPECT_EQ(m.find('/'), std::string::npos) << m;
    // The path is still there for the server's log.
    EXPECT_EQ(l.file.rfind((*store)->dir() + "/" + l.session_id + ".", 0), 0u) << l.file;
  }
  fs::remove_all(dir);
}

TEST(SnapshotMessages, AClientAskingForACorruptSessionGetsNoServerPath) {
  const std::string dir = temp_folder();
  {
    auto store = server::SnapshotStore::open(dir);
    ASSERT_TRUE(store.is_ok());
    write_snapshot(**store, "broken-1");
    std::string d = read_all((*store)->dir() + "/broken-1.mesh");
    d.back() ^= 0x55;
    write_all((*store)->dir() + "/broken-1.mesh", d);
  }
  server::ServerOptions o;
  o.address = "127.0.0.1:0";
  o.solver_threads = 1;
  o.data_dir = dir;
  auto s = server::DeformServer::start(o);
  ASSERT_TRUE(s.is_ok()) << s.status().to_string();
  client::ConnectOptions co;
  co.address = (*s)->address();
  co.timeout = std::chrono::milliseconds(5000);
  client::DeformClient c(co);
  ASSERT_TRUE(testing::wait_until_serving(c));  // restored in the background: at most 10 s
  v1::SessionInfo info;
  const grpc::Status g = c.get_session("broken-1", &info);
  EXPECT_EQ(g.error_code(), grpc::StatusCode::DATA_LOSS) << g.error_message();
  EXPECT_NE(g.error_message().find("broken-1"), std::string::npos) << g.error_message();
  EXPECT_EQ(g.error_message().find(dir), std::string::npos) << g.error_message();
  EXPECT_EQ(g.error_message().find(fs::absolute(dir).string()), std::string::npos)
      << g.error_message();
  (*s)->shutdown(std::chrono::milliseconds(100));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace deform
