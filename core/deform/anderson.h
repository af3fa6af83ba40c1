// Anderson acceleration of a fixed-point iteration x <- G(x) (Walker & Ni 2011, "Anderson
// acceleration for fixed-point iterations"; type II, as Peng et al. 2018, "Anderson acceleration
// for geometry optimization and physics simulation", apply it to local-global solvers).
//
// With the residuals f_i = G(x_i) - x_i of the last m iterates, the next iterate is
//   x_{k+1} = G(x_k) - dG theta,   theta = argmin |f_k - dF theta|^2,
// dF, dG holding the differences f_{i+1} - f_i and G(x_{i+1}) - G(x_i) of consecutive iterates
// (the normal equations, with a relative Tikhonov term of 1e-10 of their trace, solved by LDLT;
// their matrix dF^T dF is updated by one column per step: O(size * m) per step, no allocation of
// size-long vectors).
// The accelerated point may raise the energy of a minimization: the caller checks it and falls
// back to G(x_k) (Peng et al.'s safeguard); the history stays valid either way, since it only
// records pairs (x_i, G(x_i)).
#pragma once

#include <Eigen/Core>

#include "linalg/huge_pages.h"

namespace deform {

class AndersonAcceleration {
 public:
  /// @param[in] size   length of the iterate
  /// @param[in] window m, the number of differences kept (>= 1)
  AndersonAcceleration(Eigen::Index size, int window);

  /// Forgets the history (the fixed-point map changed: new targets).
  void reset();

  /// Records the pair (x, g = G(x)) and writes the accelerated next iterate into `out` (size
  /// entries; may alias neither x nor g). With no history yet, out = g.
  /// @return whether `out` differs from g (an accelerated step was taken)
  bool step(const double* x, const double* g, double* out);

  Eigen::Index size() const { return size_; }
  int window() const { return window_; }
  std::size_t memory_bytes() const;

 private:
  Eigen::Index size_;
  int window_;
  int count_ = 0;  // differences held (<= window_)
  int next_ = 0;   // column the next difference goes to
  bool have_previous_ = false;
  // One huge-page buffer (a first refinement faults it in at ~0.35 ms/MB instead of ~5):
  // f, f_prev, g_prev, then dF and dG (size x window each, columns in ring order).
  LargeVector<double> buffer_;
  Eigen::Map<Eigen::VectorXd> vec(int k) { return {buffer_.data() + k * size_, size_}; }
  Eigen::Map<Eigen::MatrixXd> dF() { return {buffer_.data() + 3 * size_, size_, window_}; }
  Eigen::Map<Eigen::MatrixXd> dG() {
    return {buffer_.data() + (3 + window_) * size_, size_, window_};
  }
  Eigen::MatrixXd gram_;  // dF^T dF (window x window), updated one column at a time
};

}  // namespace deform
