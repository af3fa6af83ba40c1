// Replaying a recorded scenario (../shared/scenarios) through a method, frame by frame with warm
// starts, as the CGAL reference did (../shared/reference/README.md), and reading the reference.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "client/scenario.h"
#include "deform/groups.h"
#include "deform/methods.h"
#include "support/test_meshes.h"

namespace deform::testing {

struct Replay {
  TriangleMesh mesh;
  Eigen::MatrixX3d X;  ///< final positions
  double energy = 0;   ///< reported energy of the final frame
  int iterations = 0;  ///< total over all frames
  int frames = 0;
  double seconds = 0;
  std::string error;          ///< non-empty on failure
  int settle_iterations = 0;  ///< iterations of the settle after the last frame
  bool settled = false;       ///< the settle converged
};

/// After the last frame: iterate on, the handles held, as a server's refinement does.
struct Settle {
  int max_iterations = 0;  ///< 0: no settle
  double tolerance = 1e-5;
  StopRule rule = StopRule::EstimatedExcess;
  int accelerate = 0;  ///< SolveOptions::accelerate
};

inline Replay replay_scenario(const std::string& scenario_rel, const std::string& method,
                              const MethodOptions& options, int max_iterations, double tolerance,
                              const Settle& settle = {}) {
  Replay out;
  auto sc = load_scenario(shared_path(scenario_rel));
  if (!sc.is_ok()) return out.error = sc.status().to_string(), out;
  auto mesh = load_scenario_mesh(*sc);
  if (!mesh.is_ok()) return out.error = mesh.status().to_string(), out;
  if (!std::holds_alternative<TriangleMesh>(*mesh)) return out.error = "not a triangle mesh", out;
  out.mesh = std::get<TriangleMesh>(*mesh);
  auto groups = GroupSet::create(sc->groups, out.mesh.vertex_count());
  if (!groups.is_ok()) return out.error = groups.status().to_string(), out;
  const auto t0 = std::chrono::steady_clock::now();
  auto model = prepare_model(method, *mesh, options);
  if (!model.is_ok()) return out.error = model.status().to_string(), out;
  auto deformer = (*model)->factorize(groups->constrained());
  if (!deformer.is_ok()) return out.error = deformer.status().to_string(), out;
  auto state = (*deformer)->make_state();
  Eigen::MatrixX3d targets = groups->rest_targets(out.mesh.V);
  out.X = out.mesh.V;
  SolveOptions so;
  so.max_iterations = max_iterations;
  so.tolerance = tolerance;
  for (int k = 0; k < static_cast<int>(sc->frames.size()); ++k) {
    const Status s = apply_frame(*sc, k, *groups, out.mesh.V, targets);
    if (!s.is_ok()) return out.error = s.to_string(), out;
    auto rep = (*deformer)->solve(targets, out.X, so, *state);
    if (!rep.is_ok()) return out.error = rep.status().to_string(), out;
    out.energy = rep->energy;
    out.iterations += rep->iterations;
    ++out.frames;
  }
  if (settle.max_iterations > 0) {
    SolveOptions refine;
    refine.max_iterations = settle.max_iterations;
    refine.tolerance = settle.tolerance;
    refine.stop_rule = settle.rule;
    refine.accelerate = settle.accelerate;
    auto rep = (*deformer)->solve(targets, out.X, refine, *state);
    if (!rep.is_ok()) return out.error = rep.status().to_string(), out;
    out.energy = rep->energy;
    out.settle_iterations = rep->iterations;
    out.settled = rep->converged;
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

/// Raw little-endian float64, #V x 3 (the reference format).
inline Eigen::MatrixX3d read_reference(const std::string& rel, int vertices) {
  const std::string bytes = read_file(shared_path(rel));
  Eigen::MatrixX3d R(vertices, 3);
  if (bytes.size() != static_cast<std::size_t>(vertices) * 3 * sizeof(double)) {
    ADD_FAILURE() << rel << " has " << bytes.size() << " bytes, expected " << vertices * 24;
    return R;
  }
  for (int v = 0; v < vertices; ++v)
    for (int k = 0; k < 3; ++k)
      std::memcpy(&R(v, k), bytes.data() + (3 * v + k) * sizeof(double), sizeof(double));
  return R;
}

inline double rms_over_diagonal(const Eigen::MatrixX3d& A, const Eigen::MatrixX3d& B,
                                const Eigen::MatrixX3d& rest) {
  return std::sqrt((A - B).rowwise().squaredNorm().mean()) / bounding_box(rest).diagonal();
}

}  // namespace deform::testing
