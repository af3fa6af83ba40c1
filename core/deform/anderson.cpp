#include "deform/anderson.h"

#include <Eigen/Cholesky>

namespace deform {

AndersonAcceleration::AndersonAcceleration(Eigen::Index size, int window)
    : size_(size),
      window_(window < 1 ? 1 : window),
      buffer_(static_cast<std::size_t>(size) * (3 + 2 * static_cast<std::size_t>(window_))),
      gram_(window_, window_) {}

void AndersonAcceleration::reset() {
  count_ = 0;
  next_ = 0;
  have_previous_ = false;
}

bool AndersonAcceleration::step(const double* x, const double* g, double* out) {
  const Eigen::Map<const Eigen::VectorXd> X(x, size_), G(g, size_);
  Eigen::Map<Eigen::VectorXd> Out(out, size_), f = vec(0), f_prev = vec(1), g_prev = vec(2);
  Eigen::Map<Eigen::MatrixXd> dF = this->dF(), dG = this->dG();
  f = G - X;
  if (have_previous_) {
    const int c = next_;
    dF.col(c) = f - f_prev;
    dG.col(c) = G - g_prev;
    next_ = (next_ + 1) % window_;
    if (count_ < window_) ++count_;
    for (int j = 0; j < count_; ++j) gram_(c, j) = gram_(j, c) = dF.col(j).dot(dF.col(c));
  }
  f_prev = f;
  g_prev = G;
  have_previous_ = true;
  Out = G;
  if (count_ == 0) return false;
  Eigen::MatrixXd A = gram_.topLeftCorner(count_, count_);
  const double trace = A.trace();
  if (!(trace > 0)) return false;  // no change between iterates: nothing to extrapolate from
  A.diagonal().array() += 1e-10 * trace;
  const Eigen::VectorXd theta = A.ldlt().solve(dF.leftCols(count_).transpose() * f);
  if (!theta.allFinite()) return false;
  Out.noalias() -= dG.leftCols(count_) * theta;
  return true;
}

std::size_t AndersonAcceleration::memory_bytes() const {
  return sizeof(*this) + sizeof(double) * (buffer_.capacity() + gram_.size());
}

}  // namespace deform
