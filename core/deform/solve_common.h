// Private to core/deform: the pieces its deformers share.
//  - ARAP (arap.cpp: spokes and rims / spokes; arap_elements.cpp: per element): the option
//    checks, the constrained vertices in internal ids, the assembly of the global system from
//    per-vertex neighbour lists, the end-of-iteration bookkeeping and the solution's scatter.
//  - The direct methods (laplacian_editing.cpp, lse.cpp): the report of their one solve.
// None of this runs inside the per-vertex loops of an iteration, except scatter_solution, whose
// loops are the ones both ARAP variants had (inline, the same code).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "common/index.h"
#include "common/status.h"
#include "common/timing.h"
#include "deform/arap.h"
#include "deform/constraint_split.h"
#include "deform/deformer.h"
#include "linalg/huge_pages.h"

namespace deform::detail {

/// `state` as the deformer's own State type (with an `owner` member), or null when another
/// deformer made it.
template <class State>
State* own_state(SolveState& state, const void* owner) {
  auto* st = dynamic_cast<State*>(&state);
  return st && st->owner == owner ? st : nullptr;
}

/// What solve() returns for a state own_state() refused.
inline Status foreign_state() {
  return invalid_argument("the solve state was not made by this deformer");
}

/// Changes of the normalized ARAP energy below this are rounding noise (a rigid pose has an
/// energy of ~1e-16 of the normalization, of either sign): see stop_after_iteration.
constexpr double kEnergyFloor = 1e-14;

/// The checks of ArapOptions' iteration settings, with the errors make_arap_model returns.
inline Status check_iteration_options(const ArapOptions& options) {
  if (options.iterations < 1) {
    return invalid_argument("iterations must be >= 1 (got " + std::to_string(options.iterations) +
                            ")");
  }
  if (!(options.tolerance >= 0) || !std::isfinite(options.tolerance)) {
    return invalid_argument("tolerance must be finite and >= 0 (got " +
                            std::to_string(options.tolerance) + ")");
  }
  return Status::ok();
}

/// The constrained vertices in internal ids, sorted (`ids`), and for each the row of the
/// caller's targets it follows (`target_row`, into the caller's constrained list).
struct InternalConstraints {
  std::vector<int> ids, target_row;
};

/// @param[in] rank         internal id of each file id
/// @param[in] constrained  file ids, as the caller lists them
inline InternalConstraints internal_constraints(const std::vector<int>& rank,
                                                const std::vector<int>& constrained) {
  std::vector<std::pair<int, int>> internal(constrained.size());
  for (std::size_t k = 0; k < constrained.size(); ++k)
    internal[k] = {rank[constrained[k]], static_cast<int>(k)};
  std::sort(internal.begin(), internal.end());
  InternalConstraints out;
  out.ids.resize(internal.size());
  out.target_row.resize(internal.size());
  for (std::size_t j = 0; j < internal.size(); ++j)
    out.ids[j] = internal[j].first, out.target_row[j] = internal[j].second;
  return out;
}

/// One vertex's (neighbour, weight) pairs, sorted by neighbour, with the weights of a repeated
/// neighbour summed (an edge seen from each of its faces). In place.
inline void merge_neighbours(std::vector<std::pair<int, double>>& nbr) {
  std::sort(nbr.begin(), nbr.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::size_t out = 0;
  for (std::size_t k = 0; k < nbr.size(); ++k) {
    if (out > 0 && nbr[out - 1].first == nbr[k].first) {
      nbr[out - 1].second += nbr[k].second;
    } else {
      nbr[out++] = nbr[k];
    }
  }
  nbr.resize(out);
}

/// The global system of a weighted graph Laplacian (A_ii = sum_j w_ij, A_ij = -w_ij) on the
/// unconstrained vertices: A_uu's lower triangle in compressed columns (p, i, x; slot order) and
/// A_uc (coupling). `neighbours(v, nbr)` lists vertex v's (neighbour, weight) pairs into nbr,
/// sorted by neighbour and each neighbour once (slots follow vertex ids, so they are sorted by
/// slot too). Two passes over the vertices: one counts each column's entries, one fills them.
template <class Neighbours>
void assemble_system(const ConstraintSplit& split, Neighbours neighbours, LargeVector<int>& p,
                     LargeVector<int>& i, LargeVector<double>& x, Coupling& coupling) {
  const int nu = static_cast<int>(split.unconstrained.size());
  std::vector<std::pair<int, double>> nbr;
  p.resize(to_size(nu) + 1);
  coupling.ptr.assign(to_size(nu) + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      for (int r = 0; r < nu; ++r) {
        p[r + 1] += p[r];
        coupling.ptr[r + 1] += coupling.ptr[r];
      }
      i.resize(to_size(p[nu]));
      x.resize(i.size());
      coupling.col.resize(to_size(coupling.ptr[nu]));
      coupling.val.resize(coupling.col.size());
    }
    for (int r = 0; r < nu; ++r) {
      neighbours(split.unconstrained[r], nbr);
      if (pass == 0) {
        int lower = 1, coupled = 0;
        for (const auto& [j, w] : nbr) {
          const int sj = split.slot[j];
          lower += sj > r;
          coupled += sj < 0;
        }
        p[r + 1] = lower;
        coupling.ptr[r + 1] = coupled;
        continue;
      }
      int k = p[r], c = coupling.ptr[r];
      double diagonal = 0;
      for (const auto& [j, w] : nbr) diagonal += w;
      i[k] = r;
      x[k++] = diagonal;
      for (const auto& [j, w] : nbr) {
        const int sj = split.slot[j];
        if (sj > r) {
          i[k] = sj;
          x[k++] = -w;
        } else if (sj < 0) {
          coupling.col[c] = -1 - sj;
          coupling.val[c++] = -w;
        }
      }
    }
  }
}

/// What an ARAP solve returns when the energy after iteration k is not finite.
inline Status non_finite_energy(int k) {
  return numerical_failure("the ARAP energy is not finite after iteration " + std::to_string(k));
}

/// The ARAP iterations' convergence state: the energy the next one is compared with.
struct IterationTest {
  double norm;       // the energy's normalization (the rest energy, or 1)
  double tolerance;  // relative; 0 disables the test
  double previous = 0;
  bool have_previous = false;
  StopRule rule = StopRule::RelativeChange;
  double decrease[4] = {0, 0, 0, 0};  // the last decreases or moves, newest first
  int decreases = 0;                  // how many of them were measured in this solve
};

/// Records the newest iteration's decrease (or move) `d` in test.decrease and returns the
/// observed linear rate: the largest of the last three ratios d_i / d_{i-1}, or -1 until four
/// positive values were measured in this solve.
inline double observed_rate(double d, IterationTest& test) {
  for (int i = 3; i > 0; --i) test.decrease[i] = test.decrease[i - 1];
  test.decrease[0] = d;
  if (++test.decreases < 4) return -1;
  double rate = 0;
  for (int i = 0; i < 3; ++i) {
    if (!(test.decrease[i + 1] > 0)) return -1;
    rate = std::max(rate, test.decrease[i] / test.decrease[i + 1]);
  }
  return rate;
}

/// StopRule::EstimatedExcess: records the decrease d of the newest iteration and says whether
/// the energy left to lose at the observed linear rate is within tolerance * energy.
inline bool small_estimated_excess(double d, double energy, IterationTest& test) {
  const double rate = observed_rate(d, test);
  return rate >= 0 && rate < 1 && d * rate / (1 - rate) <= test.tolerance * energy;
}

/// SolveOptions::move_tolerance: records the largest vertex move `m` of the newest iteration
/// and says whether the distance still to travel at the observed linear rate is within
/// `tolerance` (a length), or nothing moved.
inline bool small_estimated_move(double m, double tolerance, IterationTest& test) {
  if (m == 0) return true;
  const double rate = observed_rate(m, test);
  return rate >= 0 && rate < 1 && m * rate / (1 - rate) <= tolerance;
}

/// The largest distance between corresponding points of two arrays of `n` 3-vectors.
inline double largest_move(const double* a, const double* b, std::ptrdiff_t n) {
  double m = 0;
  for (std::ptrdiff_t i = 0; i < n; ++i) {
    const double dx = a[3 * i] - b[3 * i], dy = a[3 * i + 1] - b[3 * i + 1],
                 dz = a[3 * i + 2] - b[3 * i + 2];
    m = std::max(m, dx * dx + dy * dy + dz * dz);
  }
  return std::sqrt(m);
}

/// After iteration k's local step (of `iterations`), with its finite energy: records it in the
/// report and says whether to stop, because it converged (relative test, or a change at the
/// energy's rounding level: no further progress can be measured; with
/// SolveOptions::move_tolerance, `move` is the iteration's largest vertex move and the test is
/// small_estimated_move alone) or because the caller asked to (not after the last iteration).
inline bool stop_after_iteration(int k, int iterations, double energy, const SolveOptions& options,
                                 IterationTest& test, SolveReport& report, double move = -1) {
  report.iterations = k;
  if (report.energies.size() < kEnergyHistory) {
    report.energies.push_back(energy / test.norm);
  } else {
    report.energies.back() = energy / test.norm;  // bounded: the newest replaces the last
  }
  const double change = std::abs(test.previous - energy);
  const bool by_moves = options.move_tolerance > 0 && move >= 0;
  const bool small =
      by_moves ? small_estimated_move(move, options.move_tolerance, test)
      : test.rule == StopRule::EstimatedExcess
          ? test.have_previous && small_estimated_excess(test.previous - energy, energy, test)
          : change <= test.tolerance * test.previous;
  const bool converged = by_moves ? small
                                  : test.have_previous && test.tolerance > 0 &&
                                        (small || change <= kEnergyFloor * test.norm);
  if (converged) {
    report.converged = true;
    report.stop_reason = StopReason::Converged;
    return true;
  }
  test.previous = energy;
  test.have_previous = true;
  if (k < iterations && options.should_stop && options.should_stop()) {
    report.stop_reason = StopReason::Cancelled;
    return true;
  }
  return false;
}

/// The end of an ARAP solve's report: its energy (the last iteration's, or the energy it started
/// from when no local step ran) and times.
inline void finish_iterative_report(const IterationTest& test, const ArapTimings& timings,
                                    Clock::time_point start, SolveReport& report) {
  report.energy = report.energies.empty() ? test.previous / test.norm : report.energies.back();
  report.local_ms = timings.local_ms;
  report.global_ms = timings.rhs_ms + timings.solve_ms;
  report.total_ms = ms_since(start);
}

/// The global step's result into the working positions x (3 per internal vertex): the solved
/// rows B for the unconstrained vertices, the targets T for the constrained ones.
inline void scatter_solution(const ConstraintSplit& split, const Eigen::MatrixX3d& B,
                             const Eigen::MatrixX3d& T, double* x) {
  const int nu = static_cast<int>(split.unconstrained.size());
  for (int r = 0; r < nu; ++r) {
    double* xv = x + 3 * split.unconstrained[r];
    xv[0] = B(r, 0), xv[1] = B(r, 1), xv[2] = B(r, 2);
  }
  for (std::size_t k = 0; k < split.constrained.size(); ++k) {
    double* xv = x + 3 * split.constrained[k];
    const Eigen::Index row = static_cast<Eigen::Index>(k);
    xv[0] = T(row, 0), xv[1] = T(row, 1), xv[2] = T(row, 2);
  }
}

/// The report of a direct method's one solve: energy e, normalized by the rest energy
/// (delta_norm2) when there is one.
inline SolveReport direct_report(double global_ms, double e, double delta_norm2,
                                 Clock::time_point start) {
  SolveReport report;
  report.global_ms = global_ms;
  report.iterations = 1;
  report.energy = delta_norm2 > 0 ? e / delta_norm2 : e;
  report.energies.assign(1, report.energy);
  report.converged = true;
  report.stop_reason = StopReason::Direct;
  report.total_ms = ms_since(start);
  return report;
}

}  // namespace deform::detail
