// SnapshotStore (server/snapshot.h): snapshots written to a temporary folder read back equal;
// corrupt, truncated and foreign files are reported as DataLoss; a failed write leaves the
// previous file.
#include "server/snapshot.h"

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform::server {
namespace {

using deform::testing::TempDir;
using google::protobuf::util::MessageDifferencer;
namespace fs = std::filesystem;

snap::SessionMesh sample_mesh(const std::string& id) {
  snap::SessionMesh m;
  m.set_session_id(id);
  m.set_label("bar " + id);
  m.set_method("arap");
  (*m.mutable_options())["iterations"] = "12";
  (*m.mutable_options())["energy"] = "spokes_and_rims";
  m.set_quantization(1.0 / 4096);
  m.set_strict(true);
  m.set_owner("client-a");
  m.set_created_unix_ms(1700000000123);
  auto* arrays = m.mutable_mesh();
  for (double x : {0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0})
    arrays->add_positions(x);
  for (unsigned v : {0u, 2u, 1u, 0u, 1u, 3u, 1u, 2u, 3u, 0u, 3u, 2u}) arrays->add_triangles(v);
  return m;
}

snap::SessionState sample_state() {
  snap::SessionState s;
  auto* g = s.add_groups();
  g->set_name("tip");
  g->set_role(::deform::v1::VertexGroup::ROLE_HANDLE);
  g->add_vertices(3);
  for (double x : {0.1, 0.2, 1.3}) s.add_targets(x);
  s.set_last_sequence(42);
  s.set_saved_unix_ms(1700000000456);
  return s;
}

std::unique_ptr<SnapshotStore> open_store(const std::string& dir) {
  auto s = SnapshotStore::open(dir);
  EXPECT_TRUE(s.is_ok()) << s.status().to_string();
  return s.is_ok() ? std::move(s).value() : nullptr;
}

std::string bytes_of(const std::string& path) {
  return deform::testing::read_file(path);
}

void overwrite(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// The one session a folder holds, after load_all.
SnapshotStore::Loaded load_only(const SnapshotStore& store) {
  auto all = store.load_all();
  EXPECT_EQ(all.size(), 1u);
  return all.empty() ? SnapshotStore::Loaded{} : all.front();
}

void expect_data_loss(const SnapshotStore::Loaded& l, const std::string& needle) {
  EXPECT_EQ(l.status.code(), ErrorCode::DataLoss) << l.status.to_string();
  EXPECT_NE(l.status.message().find(needle), std::string::npos) << l.status.message();
  EXPECT_FALSE(l.has_state);
}

// A store on a fresh temporary folder.
class Snapshot : public ::testing::Test {
 protected:
  void SetUp() override {
    store = open_store(dir.path());
    ASSERT_TRUE(store);
  }
  TempDir dir{"deform-snapshot"};
  std::unique_ptr<SnapshotStore> store;
};

TEST_F(Snapshot, WrittenSessionsReadBackEqualSortedById) {
  store = open_store(dir.file("data"));  // a folder that open creates
  ASSERT_TRUE(store);
  EXPECT_TRUE(fs::is_directory(dir.file("data")));
  for (const char* id : {"s-2", "s_1", "A3"})
    ASSERT_TRUE(store->write_mesh(sample_mesh(id)).is_ok());
  ASSERT_TRUE(store->write_state("s_1", sample_state()).is_ok());
  // Only the final files: no temporary is left behind.
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(store->dir()))
    files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"A3.mesh", "s-2.mesh", "s_1.mesh", "s_1.state"}));

  const auto all = store->load_all();
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].session_id, "A3");
  EXPECT_EQ(all[1].session_id, "s-2");
  EXPECT_EQ(all[2].session_id, "s_1");
  for (const auto& l : all) {
    EXPECT_TRUE(l.status.is_ok()) << l.status.to_string();
    EXPECT_TRUE(MessageDifferencer::Equals(l.mesh, sample_mesh(l.session_id))) << l.session_id;
  }
  EXPECT_FALSE(all[0].has_state);
  EXPECT_TRUE(all[2].has_state);
  EXPECT_TRUE(MessageDifferencer::Equals(all[2].state, sample_state()));

  // A second store on the same folder sees the same sessions (they are on disk).
  auto again = open_store(store->dir());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->load_all().size(), 3u);
}

TEST_F(Snapshot, TheFileIsFramedWithTheLengthOfThePayload) {
  const snap::SessionMesh m = sample_mesh("framed");
  ASSERT_TRUE(store->write_mesh(m).is_ok());
  const std::string data = bytes_of(dir.file("framed.mesh"));
  const std::string payload = m.SerializeAsString();
  // magic, version, reserved, length, checksum (32 bytes), then the payload.
  ASSERT_EQ(data.size(), 32 + payload.size());
  EXPECT_EQ(data.substr(0, 8), "DEFORMSS");
  std::uint64_t length = 0;
  std::memcpy(&length, data.data() + 16, sizeof length);
  EXPECT_EQ(length, payload.size());
}

TEST_F(Snapshot, AFlippedByteIsCaughtByTheChecksum) {
  ASSERT_TRUE(store->write_mesh(sample_mesh("s1")).is_ok());
  const std::string good = bytes_of(dir.file("s1.mesh"));
  // Every payload byte, one bit at a time in turn: the checksum changes with each.
  for (std::size_t i = 32; i < good.size(); ++i) {
    std::string bad = good;
    bad[i] = static_cast<char>(bad[i] ^ (1 << (i % 8)));
    overwrite(dir.file("s1.mesh"), bad);
    const auto l = load_only(*store);
    expect_data_loss(l, "checksum mismatch");
    // The message names the session; the file is kept apart, for the server's log.
    ASSERT_NE(l.status.message().find("session 's1' mesh snapshot"), std::string::npos)
        << l.status.message();
    EXPECT_NE(l.file.find("s1.mesh"), std::string::npos) << l.file;
  }
  // A flipped byte in the state file too.
  overwrite(dir.file("s1.mesh"), good);
  ASSERT_TRUE(store->write_state("s1", sample_state()).is_ok());
  std::string state = bytes_of(dir.file("s1.state"));
  state.back() = static_cast<char>(state.back() ^ 0x40);
  overwrite(dir.file("s1.state"), state);
  expect_data_loss(load_only(*store), "session 's1' state snapshot: checksum mismatch");
}

TEST_F(Snapshot, TruncatedAndForeignFilesAreRefused) {
  ASSERT_TRUE(store->write_mesh(sample_mesh("t")).is_ok());
  const std::string good = bytes_of(dir.file("t.mesh"));
  // Cut anywhere in the payload: the length in the header tells.
  for (std::size_t keep : {good.size() - 1, good.size() / 2, std::size_t{33}, std::size_t{32}}) {
    overwrite(dir.file("t.mesh"), good.substr(0, keep));
    expect_data_loss(load_only(*store), "truncated");
  }
  // Cut in the header, or not a snapshot at all.
  for (const std::string& bad : {good.substr(0, 31), std::string(), std::string(100, 'x')}) {
    overwrite(dir.file("t.mesh"), bad);
    expect_data_loss(load_only(*store), "not a deformd snapshot");
  }
  // Another format version.
  std::string v2 = good;
  v2[8] = 2;
  overwrite(dir.file("t.mesh"), v2);
  expect_data_loss(load_only(*store), "snapshot format 2 is not supported");
  // Bytes appended after the payload are not ignored either.
  overwrite(dir.file("t.mesh"), good + "x");
  expect_data_loss(load_only(*store), "truncated");
}

TEST_F(Snapshot, AFileHoldingAnotherSessionIsRefused) {
  ASSERT_TRUE(store->write_mesh(sample_mesh("one")).is_ok());
  fs::rename(dir.file("one.mesh"), dir.file("two.mesh"));
  const auto l = load_only(*store);
  EXPECT_EQ(l.session_id, "two");
  expect_data_loss(l, "holds session 'one'");
}

TEST_F(Snapshot, AFailedWriteLeavesThePreviousFile) {
  const snap::SessionMesh old_mesh = sample_mesh("keep");
  ASSERT_TRUE(store->write_mesh(old_mesh).is_ok());
  ASSERT_TRUE(store->write_state("keep", sample_state()).is_ok());
  const std::string old_bytes = bytes_of(dir.file("keep.mesh"));
  // A folder where the temporary file would go makes the write fail before the rename.
  fs::create_directory(dir.file("keep.mesh.tmp"));
  fs::create_directory(dir.file("keep.state.tmp"));
  snap::SessionMesh new_mesh = old_mesh;
  new_mesh.set_label("changed");
  const Status s = store->write_mesh(new_mesh);
  EXPECT_EQ(s.code(), ErrorCode::Internal) << s.to_string();
  EXPECT_NE(s.message().find("keep.mesh.tmp"), std::string::npos) << s.message();
  snap::SessionState new_state = sample_state();
  new_state.set_last_sequence(43);
  EXPECT_EQ(store->write_state("keep", new_state).code(), ErrorCode::Internal);

  EXPECT_EQ(bytes_of(dir.file("keep.mesh")), old_bytes);
  const auto l = load_only(*store);
  ASSERT_TRUE(l.status.is_ok()) << l.status.to_string();
  EXPECT_TRUE(MessageDifferencer::Equals(l.mesh, old_mesh));
  EXPECT_TRUE(l.has_state);
  EXPECT_EQ(l.state.last_sequence(), 42u);
}

TEST_F(Snapshot, ALeftoverTemporaryFileIsNotASession) {
  ASSERT_TRUE(store->write_mesh(sample_mesh("a")).is_ok());
  // A write torn before its rename leaves only <id>.mesh.tmp, with part of the data.
  overwrite(dir.file("b.mesh.tmp"), bytes_of(dir.file("a.mesh")).substr(0, 20));
  const auto l = load_only(*store);
  EXPECT_EQ(l.session_id, "a");
  EXPECT_TRUE(l.status.is_ok()) << l.status.to_string();
}

TEST_F(Snapshot, ConcurrentWritesOfOneSessionAllSucceed) {
  // A CreateSession and the periodic snapshot write the same session's state at once; a shared
  // temporary file made one of them fail its rename (seen as CreateSession UNAVAILABLE).
  ASSERT_TRUE(store->write_mesh(sample_mesh("busy")).is_ok());
  std::vector<std::thread> writers;
  std::atomic<int> failures{0};
  for (int t = 0; t < 4; ++t) {
    writers.emplace_back([&] {
      for (int k = 0; k < 50; ++k) {
        if (!store->write_state("busy", sample_state()).is_ok()) ++failures;
        if (!store->write_mesh(sample_mesh("busy")).is_ok()) ++failures;
      }
    });
  }
  for (auto& w : writers) w.join();
  EXPECT_EQ(failures.load(), 0);
  const auto l = load_only(*store);
  EXPECT_TRUE(l.status.is_ok()) << l.status.to_string();
  EXPECT_TRUE(l.has_state);
}

TEST_F(Snapshot, RemoveDeletesBothFiles) {
  ASSERT_TRUE(store->write_mesh(sample_mesh("gone")).is_ok());
  ASSERT_TRUE(store->write_state("gone", sample_state()).is_ok());
  ASSERT_TRUE(store->write_mesh(sample_mesh("stays")).is_ok());
  store->remove("gone");
  EXPECT_FALSE(fs::exists(dir.file("gone.mesh")));
  EXPECT_FALSE(fs::exists(dir.file("gone.state")));
  EXPECT_EQ(load_only(*store).session_id, "stays");
  store->remove("../stays");  // not an id: nothing happens
  EXPECT_TRUE(fs::exists(dir.file("stays.mesh")));
}

TEST_F(Snapshot, SessionIdsThatAreNotFileNamesAreRefused) {
  for (const std::string& id : {std::string(), std::string("../x"), std::string("a/b"),
                                std::string("a.b"), std::string(65, 'a')}) {
    EXPECT_EQ(store->write_mesh(sample_mesh(id)).code(), ErrorCode::Internal) << id;
    EXPECT_EQ(store->write_state(id, sample_state()).code(), ErrorCode::Internal) << id;
  }
  EXPECT_TRUE(store->write_mesh(sample_mesh(std::string(64, 'a'))).is_ok());
  EXPECT_EQ(dir.entries(), std::vector<std::string>{std::string(64, 'a') + ".mesh"});
}

TEST_F(Snapshot, AFolderThatCannotBeCreatedIsAFailedPrecondition) {
  overwrite(dir.file("file"), "not a folder");
  auto s = SnapshotStore::open(dir.file("file") + "/data");
  EXPECT_EQ(s.status().code(), ErrorCode::FailedPrecondition) << s.status().to_string();
  EXPECT_NE(s.status().message().find("cannot create --data-dir"), std::string::npos);
}

}  // namespace
}  // namespace deform::server
