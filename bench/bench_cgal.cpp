// Peer benchmark: CGAL's Surface_mesh_deformation (SPOKES_AND_RIMS; its defaults: Eigen's
// SparseLU with COLAMD on the identity-row system, Deformation_Eigen_polar_closest_rotation) and
// our "arap" (spokes_and_rims) on the same scenario frame, the same targets and the same number
// of iterations, in the same process run, so that the ratio is measured side by side on the same
// machine state. Built only when CGAL is installed (bench/CMakeLists.txt; Debian:
// `apt-get install libcgal-dev`); CGAL is header-only here and slow to compile, so it is kept
// to this one translation unit.
//
// Set-up, as in ../shared/reference/README.md: every vertex in the region of interest, the
// scenario's groups (fixed and moving) as control vertices, targets = the groups' targets at the
// scenario's middle frame, both solvers started from the rest pose (so both first iterations
// solve with identity rotations), tolerance 0 (exactly `iterations` iterations; CGAL then skips
// its energy evaluation, ours still computes the energy in every local step).
//
// Benchmarks (Iterations(1) each). Each solver is built once and then run from the rest pose
// repeatedly (CGAL: reset(), which restores the rest positions and identity rotations and keeps
// its factorization; ours: a fresh solve state). Below 300k vertices: 5 rounds, each of 3 runs
// of CGAL, then 3 of ours (1 thread), then 3 of ours (2 threads); the fastest run of each counts
// (warm: the run before was the same solver's). Above: one run each. The first run of each
// solver, right after it was built and after the other solver ran, is also reported (cold).
//   BM_PeerArap/<scenario>/iterations:<k>   times of both, and their ratio:
//     cgal_preprocess_ms            Surface_mesh_deformation::preprocess() (weights, assembly,
//                                   SparseLU factorization), wall
//     cgal_ms_per_iteration         deform(k, 0) / k, wall; cgal_cpu_ms_per_iteration: thread
//                                   CPU; cgal_cold_ms_per_iteration: the first run's wall
//     ours_precompute_ms            prepare_model("arap") + factorize(groups), wall
//     ours_ms_per_iteration         solve(k iterations, 1 thread) / k, wall (the solve includes
//                                   its initial local step); ours_cpu_ms_per_iteration: CPU;
//                                   ours_cold_ms_per_iteration: the first run's wall;
//                                   ours_local_ms / ours_global_ms_per_iteration: its local
//                                   steps and its right-hand sides + triangular solves
//     ours_2threads_ms_per_iteration  the same with SolveOptions::threads = 2, wall
//     speedup                       cgal_ms_per_iteration / ours_ms_per_iteration (1 thread)
//     speedup_cpu, speedup_2threads the CPU-time ratio, and CGAL against our 2-thread solve;
//     speedup_cold                  the ratio of the first runs
//     rms_difference                rms distance between the two results / bbox diagonal (the
//                                   same iterations from the same start: should be ~1e-6 or less)
//   BM_PeerMemory/<scenario>/{cgal,ours}   peak RSS growth (VmHWM after - RSS before) of building
//     and running one solver (k iterations), per vertex: bytes_per_vertex. For CGAL it includes
//     its Surface_mesh (mesh_bytes_per_vertex, measured alone); for ours the Model, the Deformer
//     (factor) and the SolveState. Run these one per process for clean peaks (a freed arena of
//     an earlier benchmark is reused and hides growth): --benchmark_filter='Memory/knight.*cgal'.
//
// Scenarios: knight-dance and armadillo-wave by default (main() adds that filter when none is
// given); armadillo-173k-wave and armadillo-692k-wave with an explicit filter, e.g.
//   deform_bench_peer --benchmark_filter=173k
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_deformation.h>
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "deform/methods.h"

namespace deform::bench {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using CgalMesh = CGAL::Surface_mesh<Kernel::Point_3>;
using CgalVertex = CgalMesh::Vertex_index;
using CgalDeformation =
    CGAL::Surface_mesh_deformation<CgalMesh, CGAL::Default, CGAL::Default, CGAL::SPOKES_AND_RIMS>;

const char* kScenarios[] = {"knight-dance", "armadillo-wave", "armadillo-173k-wave",
                            "armadillo-692k-wave"};
constexpr int kIterations = 10;

// Wall and CPU clocks, in milliseconds. CPU = the calling thread's (CLOCK_THREAD_CPUTIME_ID):
// both measured runs are single-threaded, and the process clock would also count OpenBLAS's
// idle worker, which spins for a while after start-up.
struct Stopwatch {
  std::chrono::steady_clock::time_point wall = std::chrono::steady_clock::now();
  double cpu = cpu_ms();
  static double cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
  }
  double wall_ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall)
        .count();
  }
  double cpu_elapsed_ms() const { return cpu_ms() - cpu; }
};

// The scenario's mesh as a CGAL Surface_mesh (vertex i = file vertex i). Empty on failure
// (a face CGAL refuses: non-manifold input).
bool to_cgal(const TriangleMesh& m, CgalMesh& out) {
  out.clear();
  out.reserve(static_cast<CgalMesh::size_type>(m.vertex_count()),
              static_cast<CgalMesh::size_type>(3 * m.face_count() / 2),
              static_cast<CgalMesh::size_type>(m.face_count()));
  for (int v = 0; v < m.vertex_count(); ++v)
    out.add_vertex(Kernel::Point_3(m.V(v, 0), m.V(v, 1), m.V(v, 2)));
  for (int f = 0; f < m.face_count(); ++f) {
    const CgalMesh::Face_index fi =
        out.add_face(CgalVertex(static_cast<CgalMesh::size_type>(m.F(f, 0))),
                     CgalVertex(static_cast<CgalMesh::size_type>(m.F(f, 1))),
                     CgalVertex(static_cast<CgalMesh::size_type>(m.F(f, 2))));
    if (fi == CgalMesh::null_face()) return false;
  }
  return true;
}

// CGAL's deformation of scenario s, built once: ROI = every vertex, control vertices = the
// groups. run() restarts it from the rest pose (reset(): rest positions, identity rotations; the
// factorization is kept), sets the mid-frame targets and times deform(k, 0).
class CgalSolver {
 public:
  std::string error;
  double preprocess_ms = 0;

  explicit CgalSolver(const LoadedScenario& s) : s_(s) {
    if (!to_cgal(s.mesh, mesh_)) {
      error = "CGAL refused a face (non-manifold mesh?)";
      return;
    }
    def_ = std::make_unique<CgalDeformation>(mesh_);
    def_->insert_roi_vertices(mesh_.vertices().begin(), mesh_.vertices().end());
    for (int v : s.groups->constrained())
      def_->insert_control_vertex(CgalVertex(static_cast<CgalMesh::size_type>(v)));
    const Stopwatch pre;
    if (!def_->preprocess()) error = "CGAL preprocess() failed";
    preprocess_ms = pre.wall_ms();
  }

  struct Run {
    double ms = 0, cpu_ms = 0;
  };
  Run run(int iterations) {
    def_->reset();
    const std::vector<int>& c = s_.groups->constrained();
    for (std::size_t k = 0; k < c.size(); ++k) {
      const Eigen::Index row = static_cast<Eigen::Index>(k);
      def_->set_target_position(
          CgalVertex(static_cast<CgalMesh::size_type>(c[k])),
          Kernel::Point_3(s_.mid_targets(row, 0), s_.mid_targets(row, 1), s_.mid_targets(row, 2)));
    }
    const Stopwatch t;
    def_->deform(static_cast<unsigned>(iterations), 0.0);
    return {t.wall_ms(), t.cpu_elapsed_ms()};
  }

  // The positions of the last run.
  Eigen::MatrixX3d positions() const {
    Eigen::MatrixX3d X(s_.mesh.vertex_count(), 3);
    for (int v = 0; v < s_.mesh.vertex_count(); ++v) {
      const Kernel::Point_3& p = mesh_.point(CgalVertex(static_cast<CgalMesh::size_type>(v)));
      X(v, 0) = p.x(), X(v, 1) = p.y(), X(v, 2) = p.z();
    }
    return X;
  }

 private:
  const LoadedScenario& s_;
  CgalMesh mesh_;
  std::unique_ptr<CgalDeformation> def_;  // holds a reference to mesh_
};

// Our "arap" (spokes_and_rims) on the same frame, built once (prepare_model + factorize). run()
// starts from the rest pose with a fresh solve state (made, and its memory touched, before the
// clock starts): `iterations` iterations, tolerance 0.
class OursSolver {
 public:
  std::string error;
  double precompute_ms = 0;

  explicit OursSolver(const LoadedScenario& s) : s_(s) {
    const Stopwatch pre;
    auto model = prepare_model("arap", Mesh{s.mesh}, {{"energy", "spokes_and_rims"}});
    if (!model.is_ok()) {
      error = model.status().to_string();
      return;
    }
    auto d = (*model)->factorize(s.groups->constrained());
    if (!d.is_ok()) {
      error = d.status().to_string();
      return;
    }
    precompute_ms = pre.wall_ms();
    model_ = std::move(model).value();
    deformer_ = std::move(d).value();
  }

  struct Run {
    double ms = 0, cpu_ms = 0, local_ms = 0, global_ms = 0;
  };
  Run run(int iterations, int threads) {
    auto state = deformer_->make_state();
    X_ = s_.mesh.V;
    SolveOptions o;
    o.max_iterations = iterations;
    o.tolerance = 0;
    o.threads = threads;
    const Stopwatch t;
    auto rep = deformer_->solve(s_.mid_targets, X_, o, *state);
    Run r{t.wall_ms(), t.cpu_elapsed_ms()};
    if (!rep.is_ok()) {
      error = rep.status().to_string();
    } else if (rep->iterations != iterations) {
      error = "our solve stopped early";
    } else {
      r.local_ms = rep->local_ms;
      r.global_ms = rep->global_ms;
    }
    return r;
  }
  const Eigen::MatrixX3d& positions() const { return X_; }

 private:
  const LoadedScenario& s_;
  std::unique_ptr<Model> model_;
  std::unique_ptr<Deformer> deformer_;
  Eigen::MatrixX3d X_;
};

void BM_PeerArap(benchmark::State& state, const char* name) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  const int k = static_cast<int>(state.range(0));
  // Timings: `cold` is each solver's first run, right after it was built (and after the other
  // solver ran: its caches and branch predictors hold the other's work), as one run of a new
  // session would be. The headline figures are warm: this VM's timings wander by +-20% between
  // runs, so each solver runs `reps` rounds of `block` runs in a row (interleaved by round,
  // against drift; in a row, so that a run starts from its own solver's warm state, as
  // Google Benchmark's repeated iterations do), and the fastest run of each counts (the same rule
  // for both). Every run starts from the rest pose.
  const bool small = s->mesh.vertex_count() < 300'000;
  const int reps = small ? 5 : 1, block = small ? 3 : 1;
  CgalSolver::Run cgal_cold, cgal;
  OursSolver::Run ours_cold, ours, ours2;
  double cgal_preprocess_ms = 0, ours_precompute_ms = 0, rms = 0;
  for (auto _ : state) {
    CgalSolver c(*s);
    if (!c.error.empty()) return state.SkipWithError(c.error.c_str());
    cgal_preprocess_ms = c.preprocess_ms;
    cgal_cold = cgal = c.run(k);
    OursSolver o(*s);
    if (!o.error.empty()) return state.SkipWithError(o.error.c_str());
    ours_precompute_ms = o.precompute_ms;
    ours_cold = ours = o.run(k, 1);
    ours2 = o.run(k, 2);
    if (!o.error.empty()) return state.SkipWithError(o.error.c_str());
    for (int rep = 0; rep < reps && block > 1; ++rep) {
      for (int b = 0; b < block; ++b) {
        const CgalSolver::Run r = c.run(k);
        if (r.ms < cgal.ms) cgal = r;
      }
      for (int b = 0; b < block; ++b) {
        const OursSolver::Run r = o.run(k, 1);
        if (r.ms < ours.ms) ours = r;
      }
      for (int b = 0; b < block; ++b) {
        const OursSolver::Run r = o.run(k, 2);
        if (r.ms < ours2.ms) ours2 = r;
      }
      if (!o.error.empty()) return state.SkipWithError(o.error.c_str());
    }
    // Both last ran the same k iterations from the same start.
    o.run(k, 1);
    rms = std::sqrt((c.positions() - o.positions()).rowwise().squaredNorm().mean()) /
          bounding_box(s->mesh.V).diagonal();
  }
  state.counters["repetitions"] = small ? 1 + reps * block : 1;
  const double cgal_it = cgal.ms / k, ours_it = ours.ms / k;
  state.counters["cgal_preprocess_ms"] = cgal_preprocess_ms;
  state.counters["cgal_ms_per_iteration"] = cgal_it;
  state.counters["cgal_cpu_ms_per_iteration"] = cgal.cpu_ms / k;
  state.counters["cgal_cold_ms_per_iteration"] = cgal_cold.ms / k;
  state.counters["ours_precompute_ms"] = ours_precompute_ms;
  state.counters["ours_ms_per_iteration"] = ours_it;
  state.counters["ours_cpu_ms_per_iteration"] = ours.cpu_ms / k;
  state.counters["ours_cold_ms_per_iteration"] = ours_cold.ms / k;
  state.counters["ours_local_ms_per_iteration"] = ours.local_ms / k;
  state.counters["ours_global_ms_per_iteration"] = ours.global_ms / k;
  state.counters["ours_2threads_ms_per_iteration"] = ours2.ms / k;
  state.counters["speedup"] = cgal_it / ours_it;
  state.counters["speedup_cpu"] = cgal.cpu_ms / ours.cpu_ms;
  state.counters["speedup_cold"] = cgal_cold.ms / ours_cold.ms;
  state.counters["speedup_2threads"] = cgal.ms / ours2.ms;
  state.counters["rms_difference"] = rms;
  state.counters["vertices"] = s->mesh.vertex_count();
}

void BM_PeerMemory(benchmark::State& state, const char* name, bool cgal) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  double peak = 0, mesh_bytes = 0;
  for (auto _ : state) {
    malloc_trim(0);
    const double before = rss_bytes();
    reset_peak_rss();
    if (cgal) {
      {
        CgalMesh mesh;
        if (!to_cgal(s->mesh, mesh)) return state.SkipWithError("CGAL refused a face");
        mesh_bytes = rss_bytes() - before;
      }
      CgalSolver c(*s);
      if (!c.error.empty()) return state.SkipWithError(c.error.c_str());
      c.run(kIterations);
    } else {
      OursSolver o(*s);
      if (!o.error.empty()) return state.SkipWithError(o.error.c_str());
      o.run(kIterations, 1);
      if (!o.error.empty()) return state.SkipWithError(o.error.c_str());
    }
    peak = peak_rss_bytes() - before;
  }
  const double n = s->mesh.vertex_count();
  state.counters["bytes_per_vertex"] = peak / n;
  if (cgal) state.counters["mesh_bytes_per_vertex"] = mesh_bytes / n;
  state.counters["vertices"] = n;
}

void register_all() {
  for (const char* name : kScenarios) {
    const std::string n(name);
    benchmark::RegisterBenchmark(("BM_PeerArap/" + n).c_str(), BM_PeerArap, name)
        ->ArgName("iterations")
        ->Arg(kIterations)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
    for (const bool cgal : {true, false}) {
      benchmark::RegisterBenchmark(("BM_PeerMemory/" + n + (cgal ? "/cgal" : "/ours")).c_str(),
                                   BM_PeerMemory, name, cgal)
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1);
    }
  }
}

const int registered = (register_all(), 0);

}  // namespace
}  // namespace deform::bench

// The default set (knight-dance, armadillo-wave) unless a filter is given.
int main(int argc, char** argv) {
  std::vector<char*> args(argv, argv + argc);
  bool filtered = false;
  for (int i = 1; i < argc; ++i)
    if (std::strncmp(argv[i], "--benchmark_filter", 18) == 0) filtered = true;
  static char default_filter[] = "--benchmark_filter=/(knight-dance|armadillo-wave)";
  if (!filtered) args.push_back(default_filter);
  int count = static_cast<int>(args.size());
  args.push_back(nullptr);
  benchmark::Initialize(&count, args.data());
  if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
