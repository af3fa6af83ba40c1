// arap2d (core/arap2d/arap2d.h) on the planar scenario woody-2d-drag: the per-frame solve (two
// back-substitutions and the per-triangle passes) and the precompute (model + both
// factorizations).
//
//   BM_Arap2dFrame/<scenario>       one solve per benchmark iteration, cycling through the
//                                   scenario's frames (targets computed beforehand), warm state;
//                                   items_per_second = frames per second; counters local_ms
//                                   (per-triangle passes), global_ms (right-hand sides and
//                                   back-substitutions), and the last frame's normalized step 1
//                                   and step 2 energies (energy_final: after the refits)
//   BM_Arap2dFrame/<scenario>/refits:<n>  the same with n rotation refits (Arap2dOptions)
//   BM_Arap2dPrecompute/<scenario>  prepare_model + factorize(groups): model_ms, factorize_ms
#include <benchmark/benchmark.h>

#include <chrono>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "deform/methods.h"

namespace deform::bench {
namespace {

const char* const kScenarios[] = {"woody-2d-drag"};

// Targets of every frame of the scenario, in order (each on top of the previous ones).
std::vector<Eigen::MatrixX3d> frame_targets(const LoadedScenario& s) {
  std::vector<Eigen::MatrixX3d> out;
  Eigen::MatrixX3d t = s.groups->rest_targets(s.mesh.V);
  for (int k = 0; k < static_cast<int>(s.scenario.frames.size()); ++k) {
    (void)apply_frame(s.scenario, k, *s.groups, s.mesh.V, t);
    out.push_back(t);
  }
  return out;
}

void BM_Arap2dFrame(benchmark::State& state, const char* name, int refits) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  MethodOptions options;
  if (refits > 0) options["refits"] = std::to_string(refits);
  auto model = prepare_model("arap2d", Mesh{s->mesh}, options);
  if (!model.is_ok()) return state.SkipWithError(model.status().to_string().c_str());
  auto d = (*model)->factorize(s->groups->constrained());
  if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
  auto st = (*d)->make_state();
  const std::vector<Eigen::MatrixX3d> targets = frame_targets(*s);
  Eigen::MatrixX3d X = s->mesh.V;
  for (const Eigen::MatrixX3d& t : targets) (void)(*d)->solve(t, X, {}, *st);  // warm
  std::size_t k = 0;
  double local_ms = 0, global_ms = 0;
  std::int64_t frames = 0;
  for (auto _ : state) {
    auto rep = (*d)->solve(targets[k], X, {}, *st);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
    local_ms += rep->local_ms;
    global_ms += rep->global_ms;
    ++frames;
    k = (k + 1) % targets.size();
  }
  state.SetItemsProcessed(frames);
  state.counters["local_ms"] = local_ms / static_cast<double>(frames);
  state.counters["global_ms"] = global_ms / static_cast<double>(frames);
  auto last = (*d)->solve(targets.back(), X, {}, *st);
  if (last.is_ok()) {
    state.counters["energy_step1"] = last->energies[0];
    state.counters["energy_step2"] = last->energies[1];
    state.counters["energy_final"] = last->energy;
  }
  state.counters["vertices"] = s->mesh.vertex_count();
}

void BM_Arap2dPrecompute(benchmark::State& state, const char* name) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  double model_ms = 0, factor_ms = 0;
  int runs = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto model = prepare_model("arap2d", Mesh{s->mesh}, {});
    if (!model.is_ok()) return state.SkipWithError(model.status().to_string().c_str());
    const auto t1 = std::chrono::steady_clock::now();
    auto d = (*model)->factorize(s->groups->constrained());
    const auto t2 = std::chrono::steady_clock::now();
    if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
    model_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    factor_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
    ++runs;
  }
  state.counters["model_ms"] = model_ms / runs;
  state.counters["factorize_ms"] = factor_ms / runs;
}

const bool registered = [] {
  for (const char* name : kScenarios) {
    const std::string n = name;
    benchmark::RegisterBenchmark(("BM_Arap2dFrame/" + n).c_str(), BM_Arap2dFrame, name, 0)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("BM_Arap2dFrame/" + n + "/refits:10").c_str(), BM_Arap2dFrame,
                                 name, 10)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("BM_Arap2dPrecompute/" + n).c_str(), BM_Arap2dPrecompute, name)
        ->Unit(benchmark::kMillisecond);
  }
  return true;
}();

}  // namespace
}  // namespace deform::bench

BENCHMARK_MAIN();
