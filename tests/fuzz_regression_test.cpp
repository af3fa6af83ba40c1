// Every file of every fuzz seed corpus (tests/fuzz/corpus/<target>/) through the body of its
// fuzz target (tests/fuzz): a body returns 0, or aborts with a "fuzz finding" message when an
// input breaks a contract (this test then dies with that message). Crash inputs the fuzzers
// found are kept in the corpora, so this is also the regression test of their fixes.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fuzz_common.h"
#if DEFORM_FUZZ_SERVER_TARGETS
#include "draco_upload_body.h"
#include "request_body.h"
#endif

namespace {

namespace fs = std::filesystem;
using Body = int (*)(const std::uint8_t*, std::size_t);

template <deform::MeshFormat F>
int read_as(const std::uint8_t* data, std::size_t size) {
  return deform::fuzz::read_one(data, size, F);
}

// Corpus folder -> the body of fuzz_<folder>.
const std::map<std::string, Body>& bodies() {
  static const std::map<std::string, Body> b = {
    {"obj", read_as<deform::MeshFormat::Obj>},
    {"off", read_as<deform::MeshFormat::Off>},
    {"ply", read_as<deform::MeshFormat::Ply>},
    {"stl", read_as<deform::MeshFormat::Stl>},
    {"medit", read_as<deform::MeshFormat::Medit>},
    {"draco", read_as<deform::MeshFormat::Draco>},
#if DEFORM_FUZZ_SERVER_TARGETS
    {"draco_upload", deform::fuzz::draco_upload_one},
    {"request", deform::fuzz::request_one},
#endif
  };
  return b;
}

const std::set<std::string> kServerTargets = {"draco_upload", "request"};

std::vector<std::uint8_t> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in),
                                   std::istreambuf_iterator<char>());
}

class FuzzCorpus : public testing::TestWithParam<std::string> {};

TEST_P(FuzzCorpus, EverySeedPasses) {
  const fs::path dir = fs::path(DEFORM_FUZZ_CORPUS_DIR) / GetParam();
  ASSERT_TRUE(fs::is_directory(dir)) << dir << " is missing";
  const Body body = bodies().at(GetParam());
  int inputs = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::vector<std::uint8_t> bytes = read_bytes(e.path());
    SCOPED_TRACE(e.path().string());
    EXPECT_EQ(body(bytes.data(), bytes.size()), 0);
    ++inputs;
  }
  EXPECT_GT(inputs, 0) << dir << " holds no seed";
}

std::vector<std::string> targets() {
  std::vector<std::string> out;
  for (const auto& [name, body] : bodies()) out.push_back(name);
  return out;
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzCorpus, testing::ValuesIn(targets()),
                         [](const testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

// A corpus without a body (or a body without a corpus) would go untested.
TEST(FuzzCorpus, EveryCorpusHasATarget) {
  int dirs = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(DEFORM_FUZZ_CORPUS_DIR)) {
    if (!e.is_directory()) continue;
    const std::string name = e.path().filename().string();
    ++dirs;
    if (!DEFORM_FUZZ_SERVER_TARGETS && kServerTargets.count(name)) continue;
    EXPECT_TRUE(bodies().count(name)) << "corpus/" << name << " has no fuzz body here";
  }
  EXPECT_EQ(dirs, 8);
}

}  // namespace
