// The shape-to-shape methods (issue 17), each with a baseline from the same run:
//
//   BM_TransferPose/horse-camel            one pose carried onto the camel (transfer.h: the
//                                          source gradients, right-hand side, one 3-column
//                                          back-substitution, and the anti-inversion's
//                                          corrective back-substitutions), cycling through
//                                          horse-01/04/07; counters local_ms, global_ms
//                                          (back-substitutions), solves (back-substitutions per
//                                          pose, mean), folded (the most folded camel triangles
//                                          of a pose, counted as the tests do, outside the timing)
//   BM_TransferFactorize/horse-camel       baseline: factorize() of the same model (the
//                                          camel's n x n system), once per constraint set
//   BM_TransferCorrespondence/horse-camel  the correspondence phase from the 107 markers
//                                          (correspondence.h); counters deformation_ms,
//                                          matching_ms, pairs
//   BM_InterpolateFrame/bunny-tet/threads:<t>  one frame of the ARAP interpolation of
//                                          bunny-tet to a twisted and bent copy, t cycling
//                                          through [0, 1]; counters local_ms (element pass),
//                                          global_ms (back-substitution)
//   BM_InterpolatePrecompute/bunny-tet     baseline: precompute (polar decompositions, rotation
//                                          paths, the Laplacian's factorization); counter
//                                          factorize_ms
//   BM_RegisterIteration/armadillo/threads:<t>  one outer iteration of register (closest points,
//                                          ARAP rotations, right-hand side, back-substitution)
//                                          fitting the 43k armadillo to a warped copy, at a
//                                          fixed weight (stages=1: factorized in the warm-up);
//                                          counters local_ms, global_ms, mean_distance
//   BM_RegisterSystem/armadillo            baseline: factorizing a system of register's pattern
//                                          (2 L + I, L the graph Laplacian), as the first
//                                          iteration of each stage does, and one 3-column solve;
//                                          counters factorize_ms, solve_ms
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "deform/methods.h"
#include "interpolate/arap_interpolation.h"
#include "io/marker_pairs.h"
#include "io/mesh_io.h"
#include "laplacian/uniform_laplacian.h"
#include "linalg/sparse_cholesky.h"
#include "register/registration.h"
#include "transfer/correspondence.h"

namespace deform::bench {
namespace {

Result<Mesh> shared_mesh(const std::string& rel) {
  const std::string path = shared_path(rel);
  if (path.empty()) return not_found("shared file '" + rel + "' not available");
  return read_mesh_file(path);
}

// A model factorized without constrained vertices (the shape-to-shape methods take none), with
// a solve state.
struct Ready {
  std::unique_ptr<Model> model;
  std::unique_ptr<Deformer> deformer;
  std::unique_ptr<SolveState> state;
};

Result<Ready> ready(Result<std::unique_ptr<Model>> model) {
  if (!model.is_ok()) return model.status();
  Ready r;
  r.model = std::move(model).value();
  DEFORM_ASSIGN_OR_RETURN(r.deformer, r.model->factorize({}));
  r.state = r.deformer->make_state();
  return r;
}

// Runs solve(k) for k = 0, 1, ..., one per benchmark iteration; counters local_ms and
// global_ms: the means of its reports'.
template <class Solve>
void run_solves(benchmark::State& state, Solve solve) {
  int k = 0;
  double local_ms = 0, global_ms = 0;
  for (auto _ : state) {
    auto rep = solve(k++);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
    local_ms += rep->local_ms;
    global_ms += rep->global_ms;
  }
  state.counters["local_ms"] = local_ms / k;
  state.counters["global_ms"] = global_ms / k;
}

// The horse, the camel, the gallop poses and the markers as (camel, horse) pairs (the .cons
// file lists horse, camel), loaded once.
struct HorseCamel {
  TriangleMesh horse, camel;
  std::vector<Eigen::MatrixX3d> poses;
  std::vector<std::pair<int, int>> markers;
};

const HorseCamel* horse_camel() {
  static const std::unique_ptr<HorseCamel> data = []() -> std::unique_ptr<HorseCamel> {
    auto d = std::make_unique<HorseCamel>();
    auto horse = shared_mesh("meshes/transfer/horse_ref.obj");
    auto camel = shared_mesh("meshes/transfer/camel_ref.obj");
    if (!horse.is_ok() || !camel.is_ok()) return nullptr;
    d->horse = std::get<TriangleMesh>(std::move(horse).value());
    d->camel = std::get<TriangleMesh>(std::move(camel).value());
    for (const char* p : {"horse-01.obj", "horse-04.obj", "horse-07.obj"}) {
      auto pose = shared_mesh(std::string("meshes/transfer/") + p);
      if (!pose.is_ok()) return nullptr;
      d->poses.push_back(positions(*pose));
    }
    auto cons = read_marker_pairs_file(shared_path("meshes/transfer/horse_camel.cons"));
    if (!cons.is_ok()) return nullptr;
    for (const auto& [h, c] : *cons) d->markers.emplace_back(c, h);
    return d;
  }();
  return data.get();
}

Result<std::unique_ptr<Model>> transfer_model(const HorseCamel& d) {
  ModelInputs in;
  in.source_rest = &d.horse;
  in.markers = &d.markers;
  return prepare_model("transfer", Mesh{d.camel}, {}, in);
}

void BM_TransferPose(benchmark::State& state) {
  const HorseCamel* d = horse_camel();
  if (!d) return state.SkipWithError("shared transfer data not available");
  auto r = ready(transfer_model(*d));
  if (!r.is_ok()) return state.SkipWithError(r.status().to_string().c_str());
  Deformer& deformer = *r->deformer;
  SolveState& st = *r->state;
  Eigen::MatrixX3d X = d->camel.V;
  const Eigen::MatrixX3d none(0, 3);
  auto solve = [&](int k) {
    SolveOptions o;
    o.threads = 1;
    o.drive.kind = Drive::Kind::Pose;
    o.drive.pose = &d->poses[static_cast<std::size_t>(k) % d->poses.size()];
    return deformer.solve(none, X, o, st);
  };
  for (int k = 0; k < 3; ++k) (void)solve(k);  // warm: each pose once
  run_solves(state, solve);
  state.counters["vertices"] = d->camel.vertex_count();
  // Outside the timing: per pose, the back-substitutions and the folded triangles (a normal
  // against the sum of those of the triangles sharing a vertex with it, where at rest it agreed).
  const TriangleMesh& c = d->camel;
  std::vector<std::vector<int>> at(static_cast<std::size_t>(c.vertex_count()));
  for (int f = 0; f < c.face_count(); ++f)
    for (int k = 0; k < 3; ++k) at[static_cast<std::size_t>(c.F(f, k))].push_back(f);
  auto normal = [&](const Eigen::MatrixX3d& P, int f) {
    const Eigen::Vector3d a = P.row(c.F(f, 0)), b = P.row(c.F(f, 1)), e = P.row(c.F(f, 2));
    return Eigen::Vector3d((b - a).cross(e - a).normalized());
  };
  auto agreement = [&](const Eigen::MatrixX3d& P, int f) {
    Eigen::Vector3d around = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k)
      for (int g : at[static_cast<std::size_t>(c.F(f, k))])
        if (g != f) around += normal(P, g);
    return normal(P, f).dot(around);
  };
  double solves = 0, folded = 0;
  for (int k = 0; k < 3; ++k) {
    auto rep = solve(k);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
    solves += rep->iterations / 3.0;
    int n = 0;
    for (int f = 0; f < c.face_count(); ++f)
      if (agreement(c.V, f) > 0 && agreement(X, f) < 0) ++n;
    folded = std::max(folded, static_cast<double>(n));
  }
  state.counters["solves"] = solves;
  state.counters["folded"] = folded;
}

void BM_TransferFactorize(benchmark::State& state) {
  const HorseCamel* d = horse_camel();
  if (!d) return state.SkipWithError("shared transfer data not available");
  auto model = transfer_model(*d);
  if (!model.is_ok()) return state.SkipWithError(model.status().to_string().c_str());
  for (auto _ : state) {
    auto deformer = (*model)->factorize({});
    if (!deformer.is_ok()) return state.SkipWithError(deformer.status().to_string().c_str());
    benchmark::DoNotOptimize(deformer);
  }
}

void BM_TransferCorrespondence(benchmark::State& state) {
  const HorseCamel* d = horse_camel();
  if (!d) return state.SkipWithError("shared transfer data not available");
  double deformation_ms = 0, matching_ms = 0, pairs = 0;
  int runs = 0;
  for (auto _ : state) {
    auto c = marker_correspondence(d->horse, d->camel, d->markers);
    if (!c.is_ok()) return state.SkipWithError(c.status().to_string().c_str());
    deformation_ms += c->deformation_ms;
    matching_ms += c->matching_ms;
    pairs = static_cast<double>(c->pairs.size());
    ++runs;
  }
  state.counters["deformation_ms"] = deformation_ms / runs;
  state.counters["matching_ms"] = matching_ms / runs;
  state.counters["pairs"] = pairs;
}

// bunny-tet and its second pose: a twist about the vertical axis growing with height (up to
// 90 degrees) and a bend, both smooth, so that the rotations vary over the mesh.
struct BunnyPair {
  TetMesh mesh;
  Eigen::MatrixX3d pose1;
};

const BunnyPair* bunny_pair() {
  static const std::unique_ptr<BunnyPair> data = []() -> std::unique_ptr<BunnyPair> {
    auto m = shared_mesh("meshes/bunny-tet.mesh");
    if (!m.is_ok() || !std::holds_alternative<TetMesh>(*m)) return nullptr;
    auto d = std::make_unique<BunnyPair>();
    d->mesh = std::get<TetMesh>(std::move(m).value());
    const Eigen::MatrixX3d& V = d->mesh.V;
    const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
    const double h = hi.y() - lo.y();
    d->pose1 = V;
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      const double s = (V(i, 1) - lo.y()) / h;  // 0 at the bottom, 1 at the top
      const Eigen::Vector3d p = V.row(i).transpose();
      Eigen::Vector3d q = Eigen::AngleAxisd(0.5 * M_PI * s, Eigen::Vector3d::UnitY()) * p;
      q.x() += 0.3 * h * s * s;
      d->pose1.row(i) = q.transpose();
    }
    return d;
  }();
  return data.get();
}

void BM_InterpolateFrame(benchmark::State& state, int threads) {
  const BunnyPair* d = bunny_pair();
  if (!d) return state.SkipWithError("shared bunny-tet not available");
  auto r = ready(make_interpolation_model(Mesh{d->mesh}, d->pose1));
  if (!r.is_ok()) return state.SkipWithError(r.status().to_string().c_str());
  Deformer& deformer = *r->deformer;
  SolveState& st = *r->state;
  Eigen::MatrixX3d X = d->mesh.V;
  const Eigen::MatrixX3d none(0, 3);
  constexpr int kSteps = 30;
  auto solve = [&](int k) {
    SolveOptions o;
    o.threads = threads;
    o.drive.kind = Drive::Kind::Parameter;
    o.drive.parameter = static_cast<double>(k % (kSteps + 1)) / kSteps;
    return deformer.solve(none, X, o, st);
  };
  for (int k = 0; k < 5; ++k) (void)solve(k);  // warm
  run_solves(state, solve);
  state.counters["vertices"] = static_cast<double>(d->mesh.V.rows());
  state.counters["tets"] = static_cast<double>(d->mesh.T.rows());
}

void BM_InterpolatePrecompute(benchmark::State& state) {
  const BunnyPair* d = bunny_pair();
  if (!d) return state.SkipWithError("shared bunny-tet not available");
  double factorize_ms = 0;
  int runs = 0;
  for (auto _ : state) {
    InterpolationOptions o;
    o.solver.threads = 1;
    auto p = ArapInterpolation::precompute(Mesh{d->mesh}, d->pose1, o);
    if (!p.is_ok()) return state.SkipWithError(p.status().to_string().c_str());
    factorize_ms += p->figures().at("factorize_ms");
    ++runs;
  }
  state.counters["factorize_ms"] = factorize_ms / runs;
}

// The 43k armadillo and a smooth warp of it (a bend along its height, a twist, a shift of 2%
// of the diagonal): what register fits.
struct ArmadilloPair {
  TriangleMesh mesh, target;
};

const ArmadilloPair* armadillo_pair() {
  static const std::unique_ptr<ArmadilloPair> data = []() -> std::unique_ptr<ArmadilloPair> {
    auto m = shared_mesh("meshes/armadillo.obj");
    if (!m.is_ok() || !std::holds_alternative<TriangleMesh>(*m)) return nullptr;
    auto d = std::make_unique<ArmadilloPair>();
    d->mesh = std::get<TriangleMesh>(std::move(m).value());
    d->target = d->mesh;
    const Eigen::MatrixX3d& V = d->mesh.V;
    const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
    const double diag = (hi - lo).norm();
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      const double s = (V(i, 1) - lo.y()) / (hi.y() - lo.y());
      const Eigen::Vector3d p = V.row(i).transpose();
      Eigen::Vector3d q = Eigen::AngleAxisd(0.3 * s, Eigen::Vector3d::UnitY()) * p;
      q.x() += 0.05 * diag * s * s;
      q += Eigen::Vector3d(0.02, 0.0, 0.01) * diag;
      d->target.V.row(i) = q.transpose();
    }
    return d;
  }();
  return data.get();
}

void BM_RegisterIteration(benchmark::State& state, int threads) {
  const ArmadilloPair* d = armadillo_pair();
  if (!d) return state.SkipWithError("shared armadillo not available");
  ModelInputs in;
  in.target = &d->target;
  // One weight for the whole run: every outer iteration after the first reuses the factor.
  auto r = ready(prepare_model("register", Mesh{d->mesh}, {{"stages", "1"}}, in));
  if (!r.is_ok()) return state.SkipWithError(r.status().to_string().c_str());
  Deformer& deformer = *r->deformer;
  SolveState& st = *r->state;
  Eigen::MatrixX3d X = d->mesh.V;
  const Eigen::MatrixX3d none(0, 3);
  SolveOptions o;
  o.threads = threads;
  o.drive.kind = Drive::Kind::Parameter;
  o.drive.parameter = 1;
  for (int k = 0; k < 3; ++k) {  // warm: the first factorizes
    auto rep = deformer.solve(none, X, o, st);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
  }
  const std::size_t warm = registration_history(st).size();
  for (auto _ : state) {
    auto rep = deformer.solve(none, X, o, st);
    if (!rep.is_ok()) return state.SkipWithError(rep.status().to_string().c_str());
  }
  // The counters average the timed iterations, as the time does (not the warm-up's).
  const std::vector<RegistrationStep>& h = registration_history(st);
  double local_ms = 0, global_ms = 0;
  int counted = 0;
  for (std::size_t k = warm; k < h.size(); ++k) {
    const RegistrationStep& s = h[k];
    if (s.refactorized) continue;
    local_ms += s.local_ms;
    global_ms += s.global_ms;
    ++counted;
  }
  state.counters["local_ms"] = counted ? local_ms / counted : 0;
  state.counters["global_ms"] = counted ? global_ms / counted : 0;
  state.counters["mean_distance"] = h.empty() ? 0 : h.back().mean_distance;
  state.counters["vertices"] = d->mesh.vertex_count();
}

// Baseline: the factorization of a system of register's pattern and size, 2 L + I (L the
// armadillo's graph Laplacian: register's ARAP matrix at weight 1 plus unit matching weights),
// as the first outer iteration of each stage factorizes it, and one 3-column solve.
void BM_RegisterSystem(benchmark::State& state) {
  const ArmadilloPair* d = armadillo_pair();
  if (!d) return state.SkipWithError("shared armadillo not available");
  const int n = d->mesh.vertex_count();
  Eigen::SparseMatrix<double> A = 2 * uniform_laplacian(vertex_adjacency(n, d->mesh.F));
  for (int i = 0; i < n; ++i) A.coeffRef(i, i) += 1;
  A.makeCompressed();
  CholeskyOptions o;
  o.threads = 1;
  Eigen::MatrixX3d X(n, 3);
  double factorize_ms = 0, solve_ms = 0;
  int runs = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto f = SparseCholesky::factorize(A, o);
    if (!f.is_ok()) return state.SkipWithError(f.status().to_string().c_str());
    const auto t1 = std::chrono::steady_clock::now();
    CholeskyWorkspace ws = f->make_workspace();
    if (Status s = f->solve(d->target.V, X, ws); !s.is_ok())
      return state.SkipWithError(s.to_string().c_str());
    const auto t2 = std::chrono::steady_clock::now();
    factorize_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    solve_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
    ++runs;
  }
  state.counters["factorize_ms"] = factorize_ms / runs;
  state.counters["solve_ms"] = solve_ms / runs;
}

const bool registered = [] {
  benchmark::RegisterBenchmark("BM_TransferPose/horse-camel", BM_TransferPose)
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("BM_TransferFactorize/horse-camel", BM_TransferFactorize)
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("BM_TransferCorrespondence/horse-camel", BM_TransferCorrespondence)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(1);
  for (int t : {1, 2}) {
    benchmark::RegisterBenchmark(
        ("BM_InterpolateFrame/bunny-tet/threads:" + std::to_string(t)).c_str(), BM_InterpolateFrame,
        t)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RegisterBenchmark("BM_InterpolatePrecompute/bunny-tet", BM_InterpolatePrecompute)
      ->Unit(benchmark::kMillisecond);
  for (int t : {1, 2}) {
    benchmark::RegisterBenchmark(
        ("BM_RegisterIteration/armadillo/threads:" + std::to_string(t)).c_str(),
        BM_RegisterIteration, t)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RegisterBenchmark("BM_RegisterSystem/armadillo", BM_RegisterSystem)
      ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace deform::bench

BENCHMARK_MAIN();
