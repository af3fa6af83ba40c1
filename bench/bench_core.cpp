// Core benchmarks: rotation fits, the sparse solver backends, ARAP / Laplacian editing / LSE and
// the frame codec on the recorded scenarios of ../shared (skipped when absent). Counters:
//   *_ms          milliseconds per call (local step, right-hand side, back-substitution)
//   bytes_per_vertex  peak RSS growth of the benchmark (VmHWM after - RSS before) per vertex
//   memory_bytes_per_vertex  what Model + Deformer + state report via memory_bytes()
// Run one scenario per process for clean peaks, e.g. --benchmark_filter=armadillo-692k.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <chrono>
#include <random>
#include <vector>

#include "bench/bench_support.h"
#include "deform/arap.h"
#include "deform/methods.h"
#include "deform/rotation_fit.h"
#include "io/frame_codec.h"
#include "laplacian/cotan_laplacian.h"
#include "linalg/sparse_cholesky.h"
#include "linalg/worker_pool.h"
#include "stream/quantization.h"

namespace deform::bench {
namespace {

const char* kScenarios[] = {"knight-dance", "armadillo-wave", "armadillo-173k-wave",
                            "armadillo-692k-wave"};

// ---------------------------------------------------------------------------------------------
// Rotation fits

std::vector<double> near_rigid_covariances(int n, double perturbation,
                                           std::vector<double>* previous) {
  std::mt19937 rng{0};
  std::normal_distribution<double> g;
  std::vector<double> S(9 * static_cast<std::size_t>(n));
  if (previous) previous->resize(S.size());
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d Q =
        Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
    Eigen::Matrix3d A;
    for (int k = 0; k < 9; ++k) A(k / 3, k % 3) = g(rng);
    const Eigen::Matrix3d M = Q * (A * A.transpose());
    const Eigen::Matrix3d P =
        Q * Eigen::AngleAxisd(perturbation, Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized())
                .toRotationMatrix();
    for (int k = 0; k < 9; ++k) {
      S[9 * static_cast<std::size_t>(i) + static_cast<std::size_t>(k)] = M(k / 3, k % 3);
      if (previous)
        (*previous)[9 * static_cast<std::size_t>(i) + static_cast<std::size_t>(k)] =
            P(k / 3, k % 3);
    }
  }
  return S;
}

void BM_RotationFitCold(benchmark::State& state) {
  const int n = 4096;
  const std::vector<double> S = near_rigid_covariances(n, 0, nullptr);
  std::vector<double> R(S.size());
  for (auto _ : state) {
    for (int i = 0; i < n; ++i)
      fit_rotation(&S[9 * static_cast<std::size_t>(i)], &R[9 * static_cast<std::size_t>(i)]);
    benchmark::DoNotOptimize(R.data());
  }
  state.counters["ns_per_fit"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate |
                                                     benchmark::Counter::kInvert);
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_RotationFitCold);

void BM_RotationFitWarm(benchmark::State& state) {
  // Previous rotation off by `range(0)` microradians, as in ARAP iterations.
  const int n = 4096;
  std::vector<double> P;
  const std::vector<double> S = near_rigid_covariances(n, state.range(0) * 1e-6, &P);
  std::vector<double> R = P;
  for (auto _ : state) {
    state.PauseTiming();
    R = P;
    state.ResumeTiming();
    for (int i = 0; i < n; ++i)
      benchmark::DoNotOptimize(
          refit_rotation(&S[9 * static_cast<std::size_t>(i)], &R[9 * static_cast<std::size_t>(i)]));
  }
  state.counters["ns_per_fit"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate |
                                                     benchmark::Counter::kInvert);
}
BENCHMARK(BM_RotationFitWarm)->Arg(10000)->Arg(100)->Arg(1);

void BM_RotationFitSvd(benchmark::State& state) {
  const int n = 1024;
  const std::vector<double> S = near_rigid_covariances(n, 0, nullptr);
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) {
      const Eigen::Matrix3d M = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
          &S[9 * static_cast<std::size_t>(i)]);
      benchmark::DoNotOptimize(fit_rotation_svd(M));
    }
  }
  state.counters["ns_per_fit"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate |
                                                     benchmark::Counter::kInvert);
}
BENCHMARK(BM_RotationFitSvd);

// ---------------------------------------------------------------------------------------------
// Sparse solver: the ARAP system (cotan Laplacian without the constrained rows).

void BM_Cholesky(benchmark::State& state, const char* name, CholeskyBackend backend,
                 CholeskyOrdering ordering) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  auto L = cotan_laplacian(s->mesh);
  if (!L.is_ok()) return state.SkipWithError(L.status().to_string().c_str());
  std::vector<char> c(static_cast<std::size_t>(s->mesh.vertex_count()), 0);
  for (int v : s->groups->constrained()) c[static_cast<std::size_t>(v)] = 1;
  std::vector<int> slot(c.size(), -1);
  int nu = 0;
  for (std::size_t v = 0; v < c.size(); ++v)
    if (!c[v]) slot[v] = nu++;
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < L->outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(*L, j); it; ++it)
      if (slot[static_cast<std::size_t>(j)] >= 0 &&
          slot[static_cast<std::size_t>(it.row())] >= slot[static_cast<std::size_t>(j)])
        t.emplace_back(slot[static_cast<std::size_t>(it.row())], slot[static_cast<std::size_t>(j)],
                       it.value());
  Eigen::SparseMatrix<double> A(nu, nu);
  A.setFromTriplets(t.begin(), t.end());
  Eigen::MatrixX3d B = Eigen::MatrixX3d::Random(nu, 3), X;
  WorkerPool pool(2);
  double analyze = 0, factorize = 0, solve = 0, solve2 = 0, bytes = 0, nnz = 0;
  int runs = 0;
  for (auto _ : state) {
    auto f = SparseCholesky::factorize(A, {backend, ordering});
    if (!f.is_ok()) return state.SkipWithError(f.status().to_string().c_str());
    CholeskyWorkspace ws = f->make_workspace();
    (void)f->solve(B, X, ws);
    const auto t0 = std::chrono::steady_clock::now();
    const int reps = 10;
    for (int r = 0; r < reps; ++r) (void)f->solve(B, X, ws);
    solve +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() /
        reps;
    const auto t1 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) (void)f->solve(B, X, ws, &pool);
    solve2 +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count() /
        reps;
    analyze += f->stats().analyze_ms;
    factorize += f->stats().factorize_ms;
    bytes = static_cast<double>(f->memory_bytes());
    nnz = static_cast<double>(f->stats().factor_nonzeros);
    ++runs;
  }
  state.counters["analyze_ms"] = analyze / runs;
  state.counters["factorize_ms"] = factorize / runs;
  state.counters["solve3_ms"] = solve / runs;
  state.counters["solve3_2threads_ms"] = solve2 / runs;
  state.counters["factor_bytes_per_row"] = bytes / nu;
  state.counters["factor_nnz_per_row"] = nnz / nu;
}

// ---------------------------------------------------------------------------------------------
// ARAP and Laplacian editing on the scenarios.

void BM_ArapPrecompute(benchmark::State& state, const char* name) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  double model_ms = 0, factor_ms = 0, first_ms = 0;
  int runs = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto model = prepare_model("arap", Mesh{s->mesh}, {});
    const auto t1 = std::chrono::steady_clock::now();
    auto d = (*model)->factorize(s->groups->constrained());
    const auto t2 = std::chrono::steady_clock::now();
    if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
    model_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    factor_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
    // The first run allocates fresh memory (page faults); later ones reuse freed memory.
    if (runs == 0) first_ms = std::chrono::duration<double, std::milli>(t2 - t0).count();
    ++runs;
  }
  state.counters["model_ms"] = model_ms / runs;
  state.counters["factorize_ms"] = factor_ms / runs;
  state.counters["first_ms"] = first_ms;
  state.counters["vertices"] = s->mesh.vertex_count();
}

void BM_ArapIteration(benchmark::State& state, const char* name, int threads) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  const double before = rss_bytes();
  reset_peak_rss();
  auto model = prepare_model("arap", Mesh{s->mesh}, {});
  auto d = (*model)->factorize(s->groups->constrained());
  if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
  auto st = (*d)->make_state();
  Eigen::MatrixX3d X = s->mesh.V;
  SolveOptions o;
  o.threads = threads;
  o.tolerance = 0;
  o.max_iterations = 5;  // warm up: rotations exist, buffers sized
  (void)(*d)->solve(s->mid_targets, X, o, *st);
  o.max_iterations = 1;
  double local = 0, rhs = 0, solve = 0;
  for (auto _ : state) {
    auto rep = (*d)->solve(s->mid_targets, X, o, *st);
    const ArapTimings t = arap_timings(*st);
    local += t.local_ms;
    rhs += t.rhs_ms;
    solve += t.solve_ms;
  }
  const double n = s->mesh.vertex_count();
  const double it = static_cast<double>(state.iterations());
  state.counters["local_ms"] = local / it;
  state.counters["rhs_ms"] = rhs / it;
  state.counters["solve_ms"] = solve / it;
  state.counters["bytes_per_vertex"] = (peak_rss_bytes() - before) / n;
  state.counters["memory_bytes_per_vertex"] = static_cast<double>((*d)->memory_bytes()) / n +
                                              static_cast<double>(9 + 3 + 3 + 3) * sizeof(double);
  state.counters["vertices"] = n;
}

// A refinement chunk as the server runs it once the handles stop: 8 iterations on the same
// targets, Anderson-accelerated with window m (0 = plain), 2 threads, after the 5 warm-up
// iterations of BM_ArapIteration. Reported per iteration (a rejected accelerated step costs a
// second local step), and the state's first chunk alone.
void BM_ArapRefinement(benchmark::State& state, const char* name) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  auto model = prepare_model("arap", Mesh{s->mesh}, {});
  auto d = (*model)->factorize(s->groups->constrained());
  if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
  auto st = (*d)->make_state();
  Eigen::MatrixX3d X = s->mesh.V;
  SolveOptions o;
  o.threads = 2;
  o.tolerance = 0;
  o.max_iterations = 5;
  (void)(*d)->solve(s->mid_targets, X, o, *st);
  o.max_iterations = 8;
  o.accelerate = static_cast<int>(state.range(0));
  // The first chunk of a state (the acceleration's buffers are made and faulted in there).
  auto first = (*d)->solve(s->mid_targets, X, o, *st);
  if (!first.is_ok()) return state.SkipWithError(first.status().to_string().c_str());
  state.counters["first_chunk_ms"] = first->total_ms;
  double ms = 0;
  for (auto _ : state) {
    auto rep = (*d)->solve(s->mid_targets, X, o, *st);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
    ms += rep->total_ms;
  }
  state.counters["ms_per_iteration"] = ms / (8.0 * static_cast<double>(state.iterations()));
}

// The peer benchmark's set-up (bench_cgal.cpp) on our side only: a fresh solve state, X at
// the rest pose, `iterations` iterations to the mid-frame targets (the first fits start from the
// identity, far from their optimum: more Newton steps than in BM_ArapIteration's converged
// loop). Reported per iteration, with the split.
void BM_ArapFromRest(benchmark::State& state, const char* name) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  auto model = prepare_model("arap", Mesh{s->mesh}, {{"energy", "spokes_and_rims"}});
  auto d = (*model)->factorize(s->groups->constrained());
  if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
  const int k = static_cast<int>(state.range(0));
  SolveOptions o;
  o.threads = 1;
  o.tolerance = 0;
  o.max_iterations = k;
  double local = 0, global = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto st = (*d)->make_state();
    Eigen::MatrixX3d X = s->mesh.V;
    state.ResumeTiming();
    auto rep = (*d)->solve(s->mid_targets, X, o, *st);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
    local += rep->local_ms;
    global += rep->global_ms;
  }
  const double it = static_cast<double>(state.iterations()) * k;
  state.counters["local_ms_per_iteration"] = local / it;
  state.counters["global_ms_per_iteration"] = global / it;
  state.counters["vertices"] = s->mesh.vertex_count();
}

void BM_LaplacianEditing(benchmark::State& state, const char* name) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  double model_ms = 0, factor_ms = 0, solve_ms = 0;
  int runs = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto model = prepare_model("laplacian", Mesh{s->mesh}, {});
    const auto t1 = std::chrono::steady_clock::now();
    auto d = (*model)->factorize(s->groups->constrained());
    const auto t2 = std::chrono::steady_clock::now();
    if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
    auto st = (*d)->make_state();
    Eigen::MatrixX3d X = s->mesh.V;
    (void)(*d)->solve(s->mid_targets, X, {}, *st);
    const auto t3 = std::chrono::steady_clock::now();
    (void)(*d)->solve(s->mid_targets, X, {}, *st);
    const auto t4 = std::chrono::steady_clock::now();
    model_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    factor_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
    solve_ms += std::chrono::duration<double, std::milli>(t4 - t3).count();
    (void)t3;
    ++runs;
  }
  state.counters["model_ms"] = model_ms / runs;
  state.counters["factorize_ms"] = factor_ms / runs;
  state.counters["solve_ms"] = solve_ms / runs;
}

// LSE (cotan, hard constraints): the 3n x 3n coupled system (lse.h). Also reports the factor's
// size and the peak RSS growth of model + factorization + state.
void BM_Lse(benchmark::State& state, const char* name) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  double model_ms = 0, factor_ms = 0, solve_ms = 0, solve2_ms = 0, bytes = 0, peak = 0;
  int runs = 0;
  for (auto _ : state) {
    const double before = rss_bytes();
    reset_peak_rss();
    const auto t0 = std::chrono::steady_clock::now();
    auto model = prepare_model("lse", Mesh{s->mesh}, {});
    if (!model.is_ok()) return state.SkipWithError(model.status().to_string().c_str());
    const auto t1 = std::chrono::steady_clock::now();
    auto d = (*model)->factorize(s->groups->constrained());
    const auto t2 = std::chrono::steady_clock::now();
    if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
    auto st = (*d)->make_state();
    Eigen::MatrixX3d X = s->mesh.V;
    SolveOptions o;
    o.threads = 1;
    (void)(*d)->solve(s->mid_targets, X, o, *st);  // first solve: workspace sized
    const auto t3 = std::chrono::steady_clock::now();
    (void)(*d)->solve(s->mid_targets, X, o, *st);
    const auto t4 = std::chrono::steady_clock::now();
    o.threads = 2;
    (void)(*d)->solve(s->mid_targets, X, o, *st);
    const auto t5 = std::chrono::steady_clock::now();
    (void)(*d)->solve(s->mid_targets, X, o, *st);
    const auto t6 = std::chrono::steady_clock::now();
    model_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    factor_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
    solve_ms += std::chrono::duration<double, std::milli>(t4 - t3).count();
    solve2_ms += std::chrono::duration<double, std::milli>(t6 - t5).count();
    bytes = static_cast<double>((*d)->memory_bytes());
    peak = peak_rss_bytes() - before;
    ++runs;
  }
  const double n = s->mesh.vertex_count();
  state.counters["model_ms"] = model_ms / runs;
  state.counters["factorize_ms"] = factor_ms / runs;
  state.counters["solve_ms"] = solve_ms / runs;
  state.counters["solve_2threads_ms"] = solve2_ms / runs;
  state.counters["memory_bytes_per_vertex"] = bytes / n;
  state.counters["bytes_per_vertex"] = peak / n;
  state.counters["vertices"] = n;
}

// ---------------------------------------------------------------------------------------------
// Frame codec: a keyframe and a dense delta of a real frame (one ARAP iteration from rest to the
// mid-scenario targets, on the default grid), coded in `parts` parts on a 2-thread pool (1 part:
// the single-buffer coder the server uses for small meshes).

void BM_FrameCodec(benchmark::State& state, const char* name, int parts) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  auto model = prepare_model("arap", Mesh{s->mesh}, {});
  if (!model.is_ok()) return state.SkipWithError(model.status().to_string().c_str());
  auto d = (*model)->factorize(s->groups->constrained());
  if (!d.is_ok()) return state.SkipWithError(d.status().to_string().c_str());
  auto st = (*d)->make_state();
  Eigen::MatrixX3d X = s->mesh.V;
  SolveOptions o;
  o.max_iterations = 1;
  if (!(*d)->solve(s->mid_targets, X, o, *st).is_ok()) return state.SkipWithError("solve failed");
  auto grid = QuantizationGrid::for_bounds(bounding_box(s->mesh.V), kDefaultQuantization);
  GridState rest, moved;
  grid->quantize(s->mesh.V, rest);
  grid->quantize(X, moved);
  GridState delta(moved.size());
  for (std::size_t k = 0; k < delta.size(); ++k) delta[k] = moved[k] - rest[k];
  const int n = s->mesh.vertex_count();
  WorkerPool pool(2);
  double enc_key = 0, dec_key = 0, enc_delta = 0, dec_delta = 0;
  std::size_t key_bytes = 0, delta_bytes = 0;
  int runs = 0;
  std::vector<std::int32_t> back;
  for (auto _ : state) {
    for (int which = 0; which < 2; ++which) {
      const GridState& q = which == 0 ? moved : delta;
      auto t0 = std::chrono::steady_clock::now();
      auto enc = encode_draco_points_parts(q.data(), n, parts, {}, &pool);
      auto t1 = std::chrono::steady_clock::now();
      if (!enc.is_ok()) return state.SkipWithError(enc.status().to_string().c_str());
      const std::vector<std::string_view> views(enc->begin(), enc->end());
      if (!decode_draco_points_parts(views, n, back, &pool).is_ok() || back != q)
        return state.SkipWithError("the frame does not decode to itself");
      auto t2 = std::chrono::steady_clock::now();
      std::size_t bytes = 0;
      for (const auto& part : *enc) bytes += part.size();
      const double e = std::chrono::duration<double, std::milli>(t1 - t0).count();
      const double dd = std::chrono::duration<double, std::milli>(t2 - t1).count();
      (which == 0 ? enc_key : enc_delta) += e;
      (which == 0 ? dec_key : dec_delta) += dd;
      (which == 0 ? key_bytes : delta_bytes) = bytes;
    }
    ++runs;
  }
  state.counters["keyframe_encode_ms"] = enc_key / runs;
  state.counters["keyframe_decode_ms"] = dec_key / runs;
  state.counters["keyframe_bits_per_vertex"] = 8.0 * static_cast<double>(key_bytes) / n;
  state.counters["delta_encode_ms"] = enc_delta / runs;
  state.counters["delta_decode_ms"] = dec_delta / runs;
  state.counters["delta_bits_per_vertex"] = 8.0 * static_cast<double>(delta_bytes) / n;
  state.counters["vertices"] = n;
}

void register_all() {
  for (const char* name : kScenarios) {
    const std::string n(name);
    benchmark::RegisterBenchmark(("BM_ArapPrecompute/" + n).c_str(), BM_ArapPrecompute, name)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(n.find("692k") != std::string::npos ? 2 : 3);
    for (int threads : {1, 2}) {
      benchmark::RegisterBenchmark(
          ("BM_ArapIteration/" + n + "/threads:" + std::to_string(threads)).c_str(),
          BM_ArapIteration, name, threads)
          ->Unit(benchmark::kMillisecond)
          ->MinTime(1.0);
    }
    if (n.find("692k") == std::string::npos && n.find("173k") == std::string::npos) {
      benchmark::RegisterBenchmark(("BM_ArapRefinement/" + n).c_str(), BM_ArapRefinement, name)
          ->ArgName("anderson")
          ->Arg(0)
          ->Arg(5)
          ->Unit(benchmark::kMillisecond)
          ->MinTime(1.0);
      benchmark::RegisterBenchmark(("BM_ArapFromRest/" + n).c_str(), BM_ArapFromRest, name)
          ->ArgName("iterations")
          ->Arg(10)
          ->Unit(benchmark::kMillisecond)
          ->MinTime(1.0);
    }
    for (int parts : {1, 2}) {
      benchmark::RegisterBenchmark(
          ("BM_FrameCodec/" + n + "/parts:" + std::to_string(parts)).c_str(), BM_FrameCodec, name,
          parts)
          ->Unit(benchmark::kMillisecond)
          ->Iterations(n.find("692k") != std::string::npos ? 3 : 20);
    }
    benchmark::RegisterBenchmark(("BM_LaplacianEditing/" + n).c_str(), BM_LaplacianEditing, name)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(2);
    benchmark::RegisterBenchmark(("BM_Lse/" + n).c_str(), BM_Lse, name)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(2);
    struct B {
      const char* label;
      CholeskyBackend b;
      CholeskyOrdering o;
    };
    for (const B& b : {B{"supernodal_amd", CholeskyBackend::Supernodal, CholeskyOrdering::Amd},
                       B{"supernodal_metis", CholeskyBackend::Supernodal, CholeskyOrdering::Metis},
                       B{"cholmod_amd", CholeskyBackend::Cholmod, CholeskyOrdering::Amd},
                       B{"cholmod_metis", CholeskyBackend::Cholmod, CholeskyOrdering::Metis},
                       B{"eigen_amd", CholeskyBackend::Eigen, CholeskyOrdering::Amd}}) {
      benchmark::RegisterBenchmark(("BM_Cholesky/" + n + "/" + b.label).c_str(), BM_Cholesky, name,
                                   b.b, b.o)
          ->Unit(benchmark::kMillisecond)
          ->Iterations(2);
    }
  }
}

const int registered = (register_all(), 0);

}  // namespace
}  // namespace deform::bench

BENCHMARK_MAIN();
