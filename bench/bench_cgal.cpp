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
// Benchmarks (Iterations(1) each: the fastest of 3 runs of each solver, interleaved, below 300k
// vertices; one run above):
//   BM_PeerArap/<scenario>/iterations:<k>   times of both, and their ratio:
//     cgal_preprocess_ms            Surface_mesh_deformation::preprocess() (weights, assembly,
//                                   SparseLU factorization), wall
//     cgal_ms_per_iteration         deform(k, 0) / k, wall; cgal_cpu_ms_per_iteration: thread CPU
//     ours_precompute_ms            prepare_model("arap") + factorize(groups), wall
//     ours_ms_per_iteration         solve(k iterations, 1 thread) / k, wall (the solve includes
//                                   its initial local step); ours_cpu_ms_per_iteration: CPU;
//                                   ours_local_ms / ours_global_ms_per_iteration: its local
//                                   steps and its right-hand sides + triangular solves
//     ours_2threads_ms_per_iteration  the same with SolveOptions::threads = 2, wall
//     speedup                       cgal_ms_per_iteration / ours_ms_per_iteration (1 thread)
//     speedup_cpu, speedup_2threads the CPU-time ratio, and CGAL against our 2-thread solve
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
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "deform/methods.h"

namespace deform::bench {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using CgalMesh = CGAL::Surface_mesh<Kernel::Point_3>;
using CgalVertex = CgalMesh::Vertex_index;
using CgalDeformation = CGAL::Surface_mesh_deformation<CgalMesh, CGAL::Default, CGAL::Default,
                                                       CGAL::SPOKES_AND_RIMS>;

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
  for (int v = 0; v < m.vertex_count(); ++v) out.add_vertex(Kernel::Point_3(m.V(v, 0), m.V(v, 1), m.V(v, 2)));
  for (int f = 0; f < m.face_count(); ++f) {
    const CgalMesh::Face_index fi =
        out.add_face(CgalVertex(static_cast<CgalMesh::size_type>(m.F(f, 0))),
                     CgalVertex(static_cast<CgalMesh::size_type>(m.F(f, 1))),
                     CgalVertex(static_cast<CgalMesh::size_type>(m.F(f, 2))));
    if (fi == CgalMesh::null_face()) return false;
  }
  return true;
}

// CGAL's deformation of scenario s: ROI = every vertex, control vertices = the groups, targets =
// the mid-frame targets. Returns false (with `error`) when preprocess() fails.
struct CgalRun {
  double preprocess_ms = 0, deform_ms = 0, deform_cpu_ms = 0;
  Eigen::MatrixX3d X;
  std::string error;
};

CgalRun run_cgal(const LoadedScenario& s, int iterations) {
  CgalRun r;
  CgalMesh mesh;
  if (!to_cgal(s.mesh, mesh)) return r.error = "CGAL refused a face (non-manifold mesh?)", r;
  CgalDeformation def(mesh);
  def.insert_roi_vertices(mesh.vertices().begin(), mesh.vertices().end());
  const std::vector<int>& c = s.groups->constrained();
  for (int v : c) def.insert_control_vertex(CgalVertex(static_cast<CgalMesh::size_type>(v)));
  const Stopwatch pre;
  if (!def.preprocess()) return r.error = "CGAL preprocess() failed", r;
  r.preprocess_ms = pre.wall_ms();
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Eigen::Index row = static_cast<Eigen::Index>(k);
    def.set_target_position(CgalVertex(static_cast<CgalMesh::size_type>(c[k])),
                            Kernel::Point_3(s.mid_targets(row, 0), s.mid_targets(row, 1),
                                            s.mid_targets(row, 2)));
  }
  const Stopwatch run;
  def.deform(static_cast<unsigned>(iterations), 0.0);
  r.deform_ms = run.wall_ms();
  r.deform_cpu_ms = run.cpu_elapsed_ms();
  r.X.resize(s.mesh.vertex_count(), 3);
  for (int v = 0; v < s.mesh.vertex_count(); ++v) {
    const Kernel::Point_3& p = mesh.point(CgalVertex(static_cast<CgalMesh::size_type>(v)));
    r.X(v, 0) = p.x(), r.X(v, 1) = p.y(), r.X(v, 2) = p.z();
  }
  return r;
}

struct OursRun {
  double precompute_ms = 0, solve_ms = 0, solve_cpu_ms = 0, local_ms = 0, global_ms = 0;
  Eigen::MatrixX3d X;
  std::string error;
};

// Our ARAP on the same frame: `iterations` iterations from the rest pose, tolerance 0.
OursRun run_ours(const LoadedScenario& s, int iterations, int threads) {
  OursRun r;
  const Stopwatch pre;
  auto model = prepare_model("arap", Mesh{s.mesh}, {{"energy", "spokes_and_rims"}});
  if (!model.is_ok()) return r.error = model.status().to_string(), r;
  auto d = (*model)->factorize(s.groups->constrained());
  if (!d.is_ok()) return r.error = d.status().to_string(), r;
  r.precompute_ms = pre.wall_ms();
  auto state = (*d)->make_state();
  r.X = s.mesh.V;
  SolveOptions o;
  o.max_iterations = iterations;
  o.tolerance = 0;
  o.threads = threads;
  const Stopwatch run;
  auto rep = (*d)->solve(s.mid_targets, r.X, o, *state);
  r.solve_ms = run.wall_ms();
  r.solve_cpu_ms = run.cpu_elapsed_ms();
  if (!rep.is_ok()) return r.error = rep.status().to_string(), r;
  if (rep->iterations != iterations) r.error = "our solve stopped early";
  r.local_ms = rep->local_ms;
  r.global_ms = rep->global_ms;
  return r;
}

void BM_PeerArap(benchmark::State& state, const char* name) {
  const LoadedScenario* s = scenario(name);
  if (!s) return state.SkipWithError("shared scenario not available");
  const int k = static_cast<int>(state.range(0));
  CgalRun cgal;
  OursRun ours, ours2;
  // This VM's timings wander by +-20% between runs: each solver runs `reps` times, interleaved,
  // and the fastest run of each counts (the same rule for both).
  const int reps = s->mesh.vertex_count() < 300'000 ? 3 : 1;
  for (auto _ : state) {
    for (int rep = 0; rep < reps; ++rep) {
      CgalRun c = run_cgal(*s, k);
      if (!c.error.empty()) return state.SkipWithError(c.error.c_str());
      if (rep == 0 || c.deform_ms < cgal.deform_ms) cgal = std::move(c);
      OursRun o = run_ours(*s, k, 1);
      if (!o.error.empty()) return state.SkipWithError(o.error.c_str());
      if (rep == 0 || o.solve_ms < ours.solve_ms) ours = std::move(o);
      OursRun o2 = run_ours(*s, k, 2);
      if (!o2.error.empty()) return state.SkipWithError(o2.error.c_str());
      if (rep == 0 || o2.solve_ms < ours2.solve_ms) ours2 = std::move(o2);
    }
  }
  state.counters["repetitions"] = reps;
  const double cgal_it = cgal.deform_ms / k, ours_it = ours.solve_ms / k;
  state.counters["cgal_preprocess_ms"] = cgal.preprocess_ms;
  state.counters["cgal_ms_per_iteration"] = cgal_it;
  state.counters["cgal_cpu_ms_per_iteration"] = cgal.deform_cpu_ms / k;
  state.counters["ours_precompute_ms"] = ours.precompute_ms;
  state.counters["ours_ms_per_iteration"] = ours_it;
  state.counters["ours_cpu_ms_per_iteration"] = ours.solve_cpu_ms / k;
  state.counters["ours_local_ms_per_iteration"] = ours.local_ms / k;
  state.counters["ours_global_ms_per_iteration"] = ours.global_ms / k;
  state.counters["ours_2threads_ms_per_iteration"] = ours2.solve_ms / k;
  state.counters["speedup"] = cgal_it / ours_it;
  state.counters["speedup_cpu"] = cgal.deform_cpu_ms / ours.solve_cpu_ms;
  state.counters["speedup_2threads"] = cgal.deform_ms / ours2.solve_ms;
  state.counters["rms_difference"] = std::sqrt((cgal.X - ours.X).rowwise().squaredNorm().mean()) /
                                     bounding_box(s->mesh.V).diagonal();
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
      const CgalRun r = run_cgal(*s, kIterations);
      if (!r.error.empty()) return state.SkipWithError(r.error.c_str());
    } else {
      const OursRun r = run_ours(*s, kIterations, 1);
      if (!r.error.empty()) return state.SkipWithError(r.error.c_str());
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
