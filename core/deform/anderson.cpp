#include "deform/anderson.h"

#include <Eigen/Cholesky>

namespace deform {

AndersonAcceleration::AndersonAcceleration(Eigen::Index size, int window)
    : size_(size),
      window_(window < 1 ? 1 : window),
      f_prev_(size),
      g_prev_(size),
      dF_(size, window_),
      dG_(size, window_) {}

void AndersonAcceleration::reset() {
  count_ = 0;
  next_ = 0;
  have_previous_ = false;
}

bool AndersonAcceleration::step(const double* x, const double* g, double* out) {
  const Eigen::Map<const Eigen::VectorXd> X(x, size_), G(g, size_);
  Eigen::Map<Eigen::VectorXd> Out(out, size_);
  const Eigen::VectorXd f = G - X;
  if (have_previous_) {
    dF_.col(next_) = f - f_prev_;
    dG_.col(next_) = G - g_prev_;
    next_ = (next_ + 1) % window_;
    if (count_ < window_) ++count_;
  }
  f_prev_ = f;
  g_prev_ = G;
  have_previous_ = true;
  if (count_ == 0) {
    Out = G;
    return false;
  }
  const auto F = dF_.leftCols(count_);
  Eigen::MatrixXd A = F.transpose() * F;
  const double trace = A.trace();
  if (!(trace > 0)) {  // no change between iterates: nothing to extrapolate from
    Out = G;
    return false;
  }
  A.diagonal().array() += 1e-10 * trace;
  const Eigen::VectorXd theta = A.ldlt().solve(F.transpose() * f);
  if (!theta.allFinite()) {
    Out = G;
    return false;
  }
  Out = G - dG_.leftCols(count_) * theta;
  return true;
}

std::size_t AndersonAcceleration::memory_bytes() const {
  return sizeof(*this) + sizeof(double) * static_cast<std::size_t>(size_) *
                             (2 + 2 * static_cast<std::size_t>(window_));
}

}  // namespace deform
