// check_scenario_method (client/replay.h): a scenario replayed with a method whose groups index
// other points, or that needs an input no scenario carries, is refused before anything is sent,
// with what to use instead.
#include <gtest/gtest.h>

#include <string>

#include "client/replay.h"

namespace deform::client {
namespace {

const char* const kFrames = R"("frames":[{"h":[1,0,0,0.1,0,1,0,0,0,0,1,0]}])";

Scenario parse(const std::string& controls) {
  const std::string json = R"({"name":"s","mesh":"m.obj","vertices":8,)" + controls +
                           R"("groups":[{"name":"f","motion":"fixed","vertices":[0]},)"
                           R"({"name":"h","motion":"moving","vertices":[1]}],)" +
                           kFrames + "}";
  auto s = parse_scenario(json, "/nowhere");
  EXPECT_TRUE(s.is_ok()) << s.status().to_string();
  return s.is_ok() ? *s : Scenario{};
}

const std::string kCage = R"("controls":{"kind":"cage","mesh":"c.obj","points":4},)";
const std::string kLattice =
    R"("controls":{"kind":"lattice","box_min":[0,0,0],"box_max":[1,1,1],"degree":[1,1,1],)"
    R"("points":8},)";

void expect_refused(const Scenario& s, const std::string& method,
                    const std::vector<std::string>& parts) {
  const grpc::Status st = check_scenario_method(s, method);
  ASSERT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << method;
  for (const std::string& p : parts)
    EXPECT_NE(st.error_message().find(p), std::string::npos) << st.error_message();
}

TEST(ScenarioMethod, MethodsOfTheScenariosPointsAreAccepted) {
  const Scenario vertices = parse(""), cage = parse(kCage), lattice = parse(kLattice);
  for (const char* m : {"", "arap", "laplacian", "lse", "multiscale", "shape_matching"})
    EXPECT_TRUE(check_scenario_method(vertices, m).ok()) << m;
  for (const char* m : {"", "mvc", "harmonic", "wachspress", "barycentric"})
    EXPECT_TRUE(check_scenario_method(cage, m).ok()) << m;
  for (const char* m : {"", "lattice"}) EXPECT_TRUE(check_scenario_method(lattice, m).ok()) << m;
  // A method this build does not know is the server's to judge.
  EXPECT_TRUE(check_scenario_method(vertices, "a-newer-method").ok());
}

TEST(ScenarioMethod, AMethodDrivenByOtherPointsIsRefusedNamingTheOnesThatFit) {
  const Scenario vertices = parse(""), cage = parse(kCage), lattice = parse(kLattice);
  expect_refused(vertices, "lattice", {"moves mesh vertices", "points of a lattice", "arap"});
  expect_refused(vertices, "mvc", {"points of a cage", "one of laplacian"});
  expect_refused(cage, "arap", {"moves the points of a cage", "mvc, harmonic"});
  expect_refused(lattice, "mvc", {"choose lattice,"});
}

TEST(ScenarioMethod, AMethodNeedingAnInputNoScenarioCarriesIsRefusedNamingShape) {
  const Scenario vertices = parse("");
  expect_refused(vertices, "register", {"input 'target'", "deformctl shape", "--input target:"});
  expect_refused(vertices, "interpolate", {"input 'pose'"});
  expect_refused(vertices, "transfer", {"input 'source_rest'"});
}

}  // namespace
}  // namespace deform::client
