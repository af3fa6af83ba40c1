#include "deform/laplacian_editing.h"

#include <cmath>
#include <string>
#include <vector>

#include "common/timing.h"
#include "deform/constraint_split.h"
#include "deform/solve_common.h"
#include "laplacian/adjacency.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/mesh_checks.h"
#include "laplacian/uniform_laplacian.h"
#include "mesh/components.h"

namespace deform {
namespace {

const std::string kMethodName = "laplacian";

struct EditingData {
  LaplacianEditingOptions options;
  int n = 0;
  Eigen::SparseMatrix<double> L;    // the operator, #V x #V
  Eigen::SparseMatrix<double> LtL;  // L^T L, full symmetric storage
  Eigen::MatrixX3d delta;           // L p
  Eigen::MatrixX3d Ltdelta;         // L^T delta
  double delta_norm2 = 0;
  double soft_w2 = 0;  // w^2 of the soft penalty
  Components components;

  std::size_t memory_bytes() const {
    auto sparse = [](const Eigen::SparseMatrix<double>& A) {
      return static_cast<std::size_t>(A.nonZeros()) * (sizeof(double) + sizeof(int)) +
             static_cast<std::size_t>(A.outerSize() + 1) * sizeof(int);
    };
    return sizeof(*this) + sparse(L) + sparse(LtL) +
           static_cast<std::size_t>(delta.size() + Ltdelta.size()) * sizeof(double) +
           components.label.capacity() * sizeof(int);
  }
};

class EditingState final : public SolveState {
 public:
  const void* owner = nullptr;
  Eigen::MatrixX3d B;         // right-hand side, then solution
  Eigen::MatrixX3d residual;  // L x - delta
  CholeskyWorkspace workspace;
};

class EditingDeformer final : public Deformer {
 public:
  EditingDeformer(std::shared_ptr<const EditingData> data, ConstraintSplit split, Coupling coupling,
                  SparseCholesky solver)
      : data_(std::move(data)),
        split_(std::move(split)),
        coupling_(std::move(coupling)),
        solver_(std::move(solver)) {}

  const std::vector<int>& constrained() const override { return split_.constrained; }
  int vertex_count() const override { return data_->n; }
  bool iterative() const override { return false; }
  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<EditingState>();
    s->owner = this;
    s->B.setZero(solver_.rows(), 3);  // touched now, not in the first solve
    s->residual.resize(data_->n, 3);
    s->workspace = solver_.make_workspace();
    return s;
  }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() + split_.memory_bytes() +
           coupling_.memory_bytes() + solver_.memory_bytes();
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions&, SolveState& state) const override {
    const auto start = Clock::now();
    const EditingData& d = *data_;
    auto* st = detail::own_state<EditingState>(state, this);
    if (!st) return detail::foreign_state();
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
    const Eigen::Index nc = static_cast<Eigen::Index>(split_.constrained.size());
    Eigen::MatrixX3d& B = st->B;
    const bool soft = d.options.constraints == ConstraintMode::Soft;
    if (soft) {
      B = d.Ltdelta;  // same shape: no allocation
      for (Eigen::Index k = 0; k < nc; ++k)
        B.row(split_.constrained[k]) += d.soft_w2 * targets.row(k);
    } else {
      for (std::size_t r = 0; r < split_.unconstrained.size(); ++r) {
        const Eigen::Index v = split_.unconstrained[r];
        B.row(static_cast<Eigen::Index>(r)) = d.Ltdelta.row(v);
      }
      coupling_.subtract_from(targets, B);
    }
    const auto t0 = Clock::now();
    DEFORM_RETURN_IF_ERROR(solver_.solve(B, B, st->workspace));
    const double global_ms = ms_since(t0);
    if (soft) {
      X = B;
    } else {
      for (std::size_t r = 0; r < split_.unconstrained.size(); ++r)
        X.row(split_.unconstrained[r]) = B.row(static_cast<Eigen::Index>(r));
      for (Eigen::Index k = 0; k < nc; ++k) X.row(split_.constrained[k]) = targets.row(k);
    }
    if (!X.allFinite()) return numerical_failure("the Laplacian editing solution is not finite");
    // Residual L x - delta, without temporaries.
    Eigen::MatrixX3d& r = st->residual;
    r = -d.delta;
    for (int j = 0; j < d.L.outerSize(); ++j) {
      const double x0 = X(j, 0), x1 = X(j, 1), x2 = X(j, 2);
      for (Eigen::SparseMatrix<double>::InnerIterator it(d.L, j); it; ++it) {
        r(it.row(), 0) += it.value() * x0;
        r(it.row(), 1) += it.value() * x1;
        r(it.row(), 2) += it.value() * x2;
      }
    }
    const double e = r.squaredNorm();
    return detail::direct_report(global_ms, e, d.delta_norm2, start);
  }

 private:
  std::shared_ptr<const EditingData> data_;
  ConstraintSplit split_;
  Coupling coupling_;
  SparseCholesky solver_;
};

class EditingModel final : public Model {
 public:
  explicit EditingModel(std::shared_ptr<const EditingData> data) : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return data_->n; }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const EditingData& d = *data_;
    DEFORM_RETURN_IF_ERROR(check_constraints(d.components, constrained));
    ConstraintSplit split = split_constraints(d.n, constrained);
    Coupling coupling;
    Eigen::SparseMatrix<double> A;
    if (d.options.constraints == ConstraintMode::Soft) {
      A = d.LtL.triangularView<Eigen::Lower>();
      for (int v : constrained) A.coeffRef(v, v) += d.soft_w2;
      A.makeCompressed();
    } else {
      split_matrix(d.LtL, split, A, coupling);
    }
    DEFORM_ASSIGN_OR_RETURN(SparseCholesky solver, SparseCholesky::factorize(A, d.options.solver));
    return std::unique_ptr<Deformer>(
        new EditingDeformer(data_, std::move(split), std::move(coupling), std::move(solver)));
  }

 private:
  std::shared_ptr<const EditingData> data_;
};

}  // namespace

Result<std::unique_ptr<Model>> make_laplacian_editing_model(
    const TriangleMesh& mesh, const LaplacianEditingOptions& options) {
  if (!(options.soft_weight > 0) || !std::isfinite(options.soft_weight)) {
    return invalid_argument("soft_weight must be finite and > 0 (got " +
                            std::to_string(options.soft_weight) + ")");
  }
  auto d = std::make_shared<EditingData>();
  d->options = options;
  d->n = mesh.vertex_count();
  if (options.weights == LaplacianWeights::Cotan) {
    DEFORM_ASSIGN_OR_RETURN(d->L, cotan_laplacian(mesh));
  } else {
    DEFORM_RETURN_IF_ERROR(check_triangles(mesh.V, mesh.F));
    d->L = umbrella_operator(vertex_adjacency(d->n, mesh.F));
  }
  d->LtL = Eigen::SparseMatrix<double>(d->L.transpose()) * d->L;
  d->LtL.makeCompressed();
  d->delta = d->L * mesh.V;
  d->Ltdelta = d->L.transpose() * d->delta;
  d->delta_norm2 = d->delta.squaredNorm();
  double diag = 0;
  for (int v = 0; v < d->n; ++v) diag += d->LtL.coeff(v, v);
  d->soft_w2 = options.soft_weight * (d->n > 0 ? diag / d->n : 1.0);
  d->components = connected_components(d->n, mesh.F);
  return std::unique_ptr<Model>(new EditingModel(std::move(d)));
}

}  // namespace deform
