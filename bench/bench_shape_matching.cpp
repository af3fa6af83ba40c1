// Shape matching (core/shape_matching) on the shared scenarios' meshes: one frame of simulated
// time (time_step 1/60 s, 4 substeps: the method's defaults) per benchmark iteration, with the
// scenario's handles held at its middle frame's targets, for each integrator.
//
//   BM_ShapeMatchingFrame/<scenario>/<integrator>   items_per_second = frames per second;
//       counters: substeps_per_s, real_time_x (simulated seconds per second of computing: 1 =
//       just real time on one core), match_ms and integrate_ms per frame
//   BM_ArapFrame/<scenario>                         one ARAP iteration (surface or tetrahedral)
//       at the same targets on one thread: the same-run baseline (a drag's handle-driven frame)
// explicit_euler runs with damping 30 /s: undamped or at the default damping 1 /s it diverges
// at this step (shape_matching.h: it needs damping > alpha / h0 = 24 /s), which is why it is
// not the default.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "deform/methods.h"

namespace deform::bench {
namespace {

struct Case {
  Mesh mesh;
  std::unique_ptr<GroupSet> groups;
  Eigen::MatrixX3d targets;  // the middle frame's
};

// Any mesh kind (bunny-tet-push's is a tetrahedral mesh), cached per process.
const Case* load_case(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Case>> cache;
  if (auto it = cache.find(name); it != cache.end()) return it->second.get();
  std::unique_ptr<Case> c;
  const std::string path = shared_path("scenarios/" + name + ".json");
  auto sc = path.empty() ? Result<Scenario>(not_found(name)) : load_scenario(path);
  if (sc.is_ok()) {
    auto mesh = load_scenario_mesh(*sc);
    if (mesh.is_ok()) {
      c = std::make_unique<Case>();
      c->mesh = std::move(mesh).value();
      const Eigen::MatrixX3d& V = positions(c->mesh);
      auto g = GroupSet::create(sc->groups, static_cast<int>(V.rows()));
      if (!g.is_ok()) return (cache[name] = nullptr).get();
      c->groups = std::make_unique<GroupSet>(std::move(g).value());
      c->targets = c->groups->rest_targets(V);
      const int frames = static_cast<int>(sc->frames.size());
      for (int k = 0; k <= frames / 2; ++k) (void)apply_frame(*sc, k, *c->groups, V, c->targets);
    }
  }
  return (cache[name] = std::move(c)).get();
}

void BM_ShapeMatchingFrame(benchmark::State& state, const char* name, const char* integrator) {
  const Case* c = load_case(name);
  if (!c) return state.SkipWithError("shared scenario not available");
  MethodOptions opts{{"integrator", integrator}};
  if (std::string(integrator) == "explicit_euler") opts["damping"] = "30";
  auto model = prepare_model("shape_matching", c->mesh, opts);
  if (!model.is_ok()) return state.SkipWithError(model.status().to_string().c_str());
  auto d = (*model)->factorize(c->groups->constrained());
  if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
  auto st = (*d)->make_state();
  Eigen::MatrixX3d X = positions(c->mesh);
  SolveOptions options;  // drive None: one frame of time_step
  for (int k = 0; k < 10; ++k) (void)(*d)->solve(c->targets, X, options, *st);  // drag, warm
  double match_ms = 0, integrate_ms = 0;
  std::int64_t frames = 0, substeps = 0;
  for (auto _ : state) {
    auto rep = (*d)->solve(c->targets, X, options, *st);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
    match_ms += rep->local_ms;
    integrate_ms += rep->global_ms;
    substeps += rep->iterations;
    ++frames;
  }
  if (!X.allFinite()) return state.SkipWithError("the simulation left the finite numbers");
  state.SetItemsProcessed(frames);
  state.counters["substeps_per_s"] =
      benchmark::Counter(static_cast<double>(substeps), benchmark::Counter::kIsRate);
  state.counters["real_time_x"] =
      benchmark::Counter(static_cast<double>(frames) / 60.0, benchmark::Counter::kIsRate);
  state.counters["match_ms"] = match_ms / static_cast<double>(frames);
  state.counters["integrate_ms"] = integrate_ms / static_cast<double>(frames);
  state.counters["points"] = static_cast<double>(X.rows());
}

void BM_ArapFrame(benchmark::State& state, const char* name) {
  const Case* c = load_case(name);
  if (!c) return state.SkipWithError("shared scenario not available");
  auto model = prepare_model("arap", c->mesh, {{"iterations", "1"}});
  if (!model.is_ok()) return state.SkipWithError(model.status().to_string().c_str());
  auto d = (*model)->factorize(c->groups->constrained());
  if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
  auto st = (*d)->make_state();
  Eigen::MatrixX3d X = positions(c->mesh);
  SolveOptions options;
  options.threads = 1;
  std::int64_t frames = 0;
  for (auto _ : state) {
    auto rep = (*d)->solve(c->targets, X, options, *st);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
    ++frames;
  }
  state.SetItemsProcessed(frames);
}

const char* const kScenarios[] = {"knight-dance", "bunny-tet-push", "armadillo-wave"};
const char* const kIntegrators[] = {"explicit_euler", "symplectic_euler", "implicit_euler", "rk4"};

int register_all() {
  for (const char* s : kScenarios) {
    for (const char* i : kIntegrators) {
      benchmark::RegisterBenchmark((std::string("BM_ShapeMatchingFrame/") + s + "/" + i).c_str(),
                                   BM_ShapeMatchingFrame, s, i)
          ->Unit(benchmark::kMillisecond);
    }
    benchmark::RegisterBenchmark((std::string("BM_ArapFrame/") + s).c_str(), BM_ArapFrame, s)
        ->Unit(benchmark::kMillisecond);
  }
  return 0;
}
const int registered = register_all();

}  // namespace
}  // namespace deform::bench

BENCHMARK_MAIN();
