#include "deform/constraint_split.h"

#include <algorithm>
#include <utility>

#include "common/index.h"

namespace deform {

ConstraintSplit split_constraints(int vertex_count, const std::vector<int>& constrained) {
  ConstraintSplit s;
  s.constrained = constrained;
  s.slot.assign(to_size(vertex_count), 0);
  for (std::size_t k = 0; k < constrained.size(); ++k) {
    s.slot[constrained[k]] = -1 - static_cast<int>(k);
  }
  s.unconstrained.reserve(static_cast<std::size_t>(vertex_count) - constrained.size());
  for (int v = 0; v < vertex_count; ++v) {
    int& slot = s.slot[v];
    if (slot < 0) continue;
    slot = static_cast<int>(s.unconstrained.size());
    s.unconstrained.push_back(v);
  }
  return s;
}

void Coupling::subtract_from(const Eigen::MatrixX3d& T, Eigen::MatrixX3d& B) const {
  const int rows = static_cast<int>(ptr.size()) - 1;
  for (int r = 0; r < rows; ++r) {
    const int end = ptr[r + 1];
    int k = ptr[r];
    if (k == end) continue;
    double b0 = 0, b1 = 0, b2 = 0;
    for (; k < end; ++k) {
      const int c = col[k];
      const double a = val[k];
      b0 += a * T(c, 0);
      b1 += a * T(c, 1);
      b2 += a * T(c, 2);
    }
    B(r, 0) -= b0;
    B(r, 1) -= b1;
    B(r, 2) -= b2;
  }
}

void split_matrix(const Eigen::SparseMatrix<double>& A, const ConstraintSplit& split,
                  Eigen::SparseMatrix<double>& Auu_lower, Coupling& Auc) {
  const int nu = static_cast<int>(split.unconstrained.size());
  // A is symmetric, so column v holds row v: walk the columns of the unconstrained vertices.
  std::vector<int> count(to_size(nu) + 1, 0);
  Auc.ptr.assign(to_size(nu) + 1, 0);
  for (int r = 0; r < nu; ++r) {
    const int v = split.unconstrained[r];
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, v); it; ++it) {
      const int s = split.slot[it.row()];
      if (s >= r) ++count[r + 1];
      if (s < 0) ++Auc.ptr[r + 1];
    }
  }
  for (int r = 0; r < nu; ++r) {
    count[r + 1] += count[r];
    Auc.ptr[r + 1] += Auc.ptr[r];
  }
  Auu_lower = Eigen::SparseMatrix<double>(nu, nu);
  Auu_lower.resizeNonZeros(count[nu]);
  Auc.col.resize(to_size(Auc.ptr[nu]));
  Auc.val.resize(Auc.col.size());
  int* outer = Auu_lower.outerIndexPtr();
  int* inner = Auu_lower.innerIndexPtr();
  double* value = Auu_lower.valuePtr();
  for (int r = 0; r <= nu; ++r) outer[r] = count[r];
  for (int r = 0; r < nu; ++r) {
    const int v = split.unconstrained[r];
    int k = outer[r];
    int q = Auc.ptr[r];
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, v); it; ++it) {
      const int s = split.slot[it.row()];
      if (s >= r) {
        inner[k] = s;
        value[k++] = it.value();
      } else if (s < 0) {
        Auc.col[q] = -1 - s;
        Auc.val[q++] = it.value();
      }
    }
    // Rows within a column must be sorted: unconstrained slots are increasing in vertex id, so
    // they are when A's columns are; sort defensively otherwise.
    bool sorted = true;
    for (int p = outer[r] + 1; p < k; ++p) sorted = sorted && inner[p - 1] < inner[p];
    if (!sorted) {
      std::vector<std::pair<int, double>> e;
      for (int p = outer[r]; p < k; ++p) e.emplace_back(inner[p], value[p]);
      std::sort(e.begin(), e.end());
      for (int p = outer[r]; p < k; ++p)
        inner[p] = e[p - outer[r]].first, value[p] = e[p - outer[r]].second;
    }
  }
}

}  // namespace deform
