// Free-form deformation benchmarks on the shared cages (skipped when ../shared is absent):
//   BM_MakeCage/<cage>            validating the cage (make_cage: edges, orientation, volume,
//                                 self-intersection)
//   BM_Mvc/<case>/threads:<t>     mean value coordinates of the mesh's vertices (W, #V x #cage)
//   BM_Wachspress/<case>/threads:<t>  Wachspress coordinates of the same
//   BM_Harmonic/armadillo/resolution:<r>  harmonic coordinates on a grid of r cells along the
//                                 cage box's longest side; counters factor_bytes,
//                                 linear_precision_error, unknowns
//   BM_CageFrame/<method>/threads:<t>  one frame of armadillo-cage-bend: the product of the
//                                 weights with the moved cage points (41 of 98), cycling through
//                                 the scenario's frames so that every solve moves them
// Cases: armadillo (43243 vertices in its 98-vertex, 192-triangle box cage) and woody-2d (694
// vertices in a 20-point polygon). Counters: ms (wall time per call), points, controls,
// ns_per_weight (wall time per entry of W).
#include <benchmark/benchmark.h>

#include <chrono>
#include <map>
#include <memory>
#include <string>

#include "bench/bench_support.h"
#include "client/scenario.h"
#include "deform/methods.h"
#include "ffd/controls.h"
#include "ffd/harmonic.h"
#include "ffd/mvc.h"
#include "ffd/wachspress.h"
#include "io/mesh_io.h"

namespace deform::bench {
namespace {

struct CageCase {
  Eigen::MatrixX3d points;  // the mesh's vertices
  TriangleMesh cage_mesh;
  Cage cage;
};

// The mesh and its cage, loaded once per process; nullptr when absent or refused.
const CageCase* cage_case(const std::string& name) {
  static std::map<std::string, std::unique_ptr<CageCase>> cache;
  if (auto it = cache.find(name); it != cache.end()) return it->second.get();
  const bool woody = name == "woody-2d";
  const std::string mesh_path = shared_path(woody ? "meshes/woody-2d.obj" : "meshes/armadillo.obj");
  const std::string cage_path =
      shared_path(woody ? "meshes/cages/woody-2d-cage.obj" : "meshes/cages/armadillo-box-cage.obj");
  std::unique_ptr<CageCase> c;
  if (!mesh_path.empty() && !cage_path.empty()) {
    auto mesh = read_mesh_file(mesh_path);
    auto cage_mesh = read_mesh_file(cage_path);
    if (mesh.is_ok() && cage_mesh.is_ok() && std::holds_alternative<TriangleMesh>(*cage_mesh)) {
      auto cage = make_cage(std::get<TriangleMesh>(*cage_mesh));
      if (cage.is_ok()) {
        c = std::make_unique<CageCase>(CageCase{
            positions(*mesh), std::get<TriangleMesh>(*cage_mesh), std::move(cage).value()});
      }
    }
  }
  return (cache[name] = std::move(c)).get();
}

void BM_MakeCage(benchmark::State& state, const std::string& name) {
  const CageCase* c = cage_case(name);
  if (!c) return state.SkipWithError("shared mesh or cage not available");
  for (auto _ : state) {
    auto cage = make_cage(c->cage_mesh);
    if (!cage.is_ok()) return state.SkipWithError(cage.status().to_string().c_str());
    benchmark::DoNotOptimize(cage->V.data());
  }
  state.counters["controls"] = static_cast<double>(c->cage.point_count());
}

template <class CoordinatesFn>
void run_coordinates(benchmark::State& state, const std::string& name, CoordinatesFn fn) {
  const CageCase* c = cage_case(name);
  if (!c) return state.SkipWithError("shared mesh or cage not available");
  const int threads = static_cast<int>(state.range(0));
  double seconds = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    auto coordinates = fn(c->cage, c->points, threads);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!coordinates.is_ok()) return state.SkipWithError(coordinates.status().to_string().c_str());
    benchmark::DoNotOptimize(coordinates->W.data());
  }
  const double points = static_cast<double>(c->points.rows());
  const double controls = static_cast<double>(c->cage.point_count());
  const double calls = static_cast<double>(state.iterations());
  state.counters["points"] = points;
  state.counters["controls"] = controls;
  state.counters["ms"] = 1e3 * seconds / calls;
  state.counters["ns_per_weight"] = 1e9 * seconds / (calls * points * controls);
}

void BM_Mvc(benchmark::State& state, const std::string& name) {
  run_coordinates(state, name, mean_value_coordinates);
}

void BM_Wachspress(benchmark::State& state, const std::string& name) {
  run_coordinates(state, name, wachspress_coordinates);
}

void BM_Harmonic(benchmark::State& state) {
  const CageCase* c = cage_case("armadillo");
  if (!c) return state.SkipWithError("shared mesh or cage not available");
  HarmonicOptions o;
  o.resolution = static_cast<int>(state.range(0));
  std::map<std::string, double> figures;
  for (auto _ : state) {
    auto coordinates = harmonic_coordinates(c->cage, c->points, o);
    if (!coordinates.is_ok()) return state.SkipWithError(coordinates.status().to_string().c_str());
    figures = coordinates->figures;
    benchmark::DoNotOptimize(coordinates->W.data());
  }
  for (const char* key : {"factor_bytes", "linear_precision_error", "unknowns"})
    if (figures.count(key)) state.counters[key] = figures[key];
}

// One frame of armadillo-cage-bend with `method`'s model: the targets of scenario frame k
// (cycling), solved from the previous frame's state as a session does.
void BM_CageFrame(benchmark::State& state, const std::string& method) {
  const CageCase* c = cage_case("armadillo");
  const std::string path = shared_path("scenarios/armadillo-cage-bend.json");
  if (!c || path.empty()) return state.SkipWithError("shared scenario not available");
  auto scenario = load_scenario(path);
  if (!scenario.is_ok()) return state.SkipWithError(scenario.status().to_string().c_str());
  TriangleMesh mesh;
  mesh.V = c->points;
  ModelInputs inputs;
  inputs.cage = &c->cage_mesh;
  auto model = prepare_model(method, Mesh(mesh), {}, inputs);
  if (!model.is_ok()) return state.SkipWithError(model.status().to_string().c_str());
  auto groups = GroupSet::create(scenario->groups, (*model)->control_count());
  auto deformer = (*model)->factorize(groups->constrained());
  if (!deformer.is_ok()) return state.SkipWithError(deformer.status().to_string().c_str());
  const Eigen::MatrixX3d& rest = *(*model)->control_rest();
  std::vector<Eigen::MatrixX3d> frames;
  Eigen::MatrixX3d targets = groups->rest_targets(rest);
  for (int k = 0; k < static_cast<int>(scenario->frames.size()); ++k) {
    (void)apply_frame(*scenario, k, *groups, rest, targets);
    frames.push_back(targets);
  }
  auto solve_state = (*deformer)->make_state();
  SolveOptions options;
  options.threads = static_cast<int>(state.range(0));
  Eigen::MatrixX3d X = mesh.V;
  std::size_t k = 0;
  for (auto _ : state) {
    auto r = (*deformer)->solve(frames[k], X, options, *solve_state);
    if (!r.is_ok()) return state.SkipWithError(r.status().to_string().c_str());
    k = (k + 1) % frames.size();
    benchmark::DoNotOptimize(X.data());
  }
  state.counters["vertices"] = static_cast<double>(X.rows());
}

BENCHMARK(BM_Harmonic)
    ->ArgName("resolution")
    ->Arg(16)
    ->Arg(32)
    ->Arg(48)
    ->Arg(64)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_CageFrame, mvc, std::string("mvc"))
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_MakeCage, armadillo, std::string("armadillo"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MakeCage, woody_2d, std::string("woody-2d"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Mvc, armadillo, std::string("armadillo"))
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Mvc, woody_2d, std::string("woody-2d"))
    ->ArgName("threads")
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Wachspress, armadillo, std::string("armadillo"))
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Wachspress, woody_2d, std::string("woody-2d"))
    ->ArgName("threads")
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace deform::bench

BENCHMARK_MAIN();
