#include "ffd/coordinates.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "common/index.h"
#include "common/timing.h"
#include "linalg/worker_pool.h"
#include "mesh/mesh.h"

namespace deform {
namespace {

// Rows per block of the product: 2048 rows of one column (16 KiB) and the block's three output
// columns (48 KiB) stay in the first two cache levels while every moved column is added.
constexpr int kRowBlock = 2048;

struct CoordinatesData {
  std::string method;
  ControlKind kind = ControlKind::Cage;
  Eigen::MatrixX3d rest;          // #V x 3
  Eigen::MatrixX3d control_rest;  // #C x 3
  Eigen::MatrixXd W;              // #V x #C
  std::map<std::string, double> figures;
};

class CoordinatesState final : public SolveState {
 public:
  CoordinatesState(const void* owner, const CoordinatesData& d)
      : owner(owner),
        X(d.rest),
        D(Eigen::MatrixX3d::Zero(d.control_rest.rows(), 3)),
        next(Eigen::MatrixX3d::Zero(d.control_rest.rows(), 3)) {
    columns.reserve(to_size(d.control_rest.rows()));
    changes.resize(d.control_rest.rows(), 3);
  }
  const void* owner;
  Eigen::MatrixX3d X;        // the previous result
  Eigen::MatrixX3d D;        // its control displacements from rest (#C x 3)
  Eigen::MatrixX3d next;     // the new displacements
  Eigen::MatrixX3d changes;  // per listed column: the displacement to add (#C x 3, a prefix used)
  std::vector<int> columns;  // the columns to add
  StatePool pool;
};

class CoordinatesDeformer final : public Deformer {
 public:
  CoordinatesDeformer(std::shared_ptr<const CoordinatesData> data, std::vector<int> constrained)
      : data_(std::move(data)), constrained_(std::move(constrained)) {}

  const std::vector<int>& constrained() const override { return constrained_; }
  int vertex_count() const override { return static_cast<int>(data_->rest.rows()); }
  bool iterative() const override { return false; }
  std::unique_ptr<SolveState> make_state() const override {
    return std::make_unique<CoordinatesState>(this, *data_);
  }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + constrained_.capacity() * sizeof(int);
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    const auto start = Clock::now();
    auto* st = dynamic_cast<CoordinatesState*>(&state);
    if (!st || st->owner != this)
      return invalid_argument("the solve state was not made by this deformer");
    DEFORM_RETURN_IF_ERROR(check_targets(targets, X));
    const CoordinatesData& d = *data_;

    // The new displacements, and the columns to add: those that changed since the state's
    // previous result, or every moved one (from rest) when that is no more work.
    st->next.setZero();
    for (std::size_t k = 0; k < constrained_.size(); ++k) {
      const int c = constrained_[k];
      st->next.row(c) = targets.row(to_index(k)) - d.control_rest.row(c);
    }
    int moved = 0, changed = 0;
    for (Eigen::Index c = 0; c < st->next.rows(); ++c) {
      moved += st->next.row(c).isZero(0) ? 0 : 1;
      changed += st->next.row(c) == st->D.row(c) ? 0 : 1;
    }
    const bool incremental = changed < moved;
    st->columns.clear();
    for (Eigen::Index c = 0; c < st->next.rows(); ++c) {
      const Eigen::RowVector3d add = incremental
                                         ? Eigen::RowVector3d(st->next.row(c) - st->D.row(c))
                                         : Eigen::RowVector3d(st->next.row(c));
      if (add.isZero(0)) continue;
      st->changes.row(to_index(st->columns.size())) = add;
      st->columns.push_back(static_cast<int>(c));
    }
    if (!incremental) st->X = d.rest;
    apply_columns(*st, options);
    st->D.swap(st->next);
    X = st->X;

    SolveReport report;
    report.iterations = 1;
    report.converged = true;
    report.stop_reason = StopReason::Direct;
    report.energies.push_back(0.0);
    report.total_ms = report.global_ms = ms_since(start);
    return report;
  }

 private:
  Status check_targets(const Eigen::MatrixX3d& targets, const Eigen::MatrixX3d& X) const {
    if (targets.rows() != to_index(constrained_.size())) {
      return invalid_argument("targets has " + std::to_string(targets.rows()) + " rows; " +
                              std::to_string(constrained_.size()) +
                              " control points are constrained");
    }
    if (X.rows() != vertex_count()) {
      return invalid_argument("X has " + std::to_string(X.rows()) + " rows; the mesh has " +
                              std::to_string(vertex_count()) + " vertices");
    }
    for (Eigen::Index k = 0; k < targets.rows(); ++k) {
      if (!targets.row(k).allFinite()) {
        return invalid_argument("target " + std::to_string(k) + " (control point " +
                                std::to_string(constrained_[to_size(k)]) + ") is not finite");
      }
    }
    return Status::ok();
  }

  // st.X += sum over the listed columns j of W(:, j) * changes(j), by blocks of rows.
  void apply_columns(CoordinatesState& st, const SolveOptions& options) const {
    const Eigen::MatrixXd& W = data_->W;
    const int n = static_cast<int>(W.rows());
    if (st.columns.empty()) return;
    WorkerPool* pool =
        st.pool.get(options.threads, parallel_worthwhile(n, kRowBlock), options.pool);
    parallel_blocks(pool, n, kRowBlock, [&](int, int begin, int end) {
      const Eigen::Index len = end - begin;
      for (std::size_t k = 0; k < st.columns.size(); ++k) {
        const auto w = W.col(st.columns[k]).segment(begin, len);
        const Eigen::RowVector3d add = st.changes.row(to_index(k));
        for (int c = 0; c < 3; ++c) st.X.col(c).segment(begin, len) += add(c) * w;
      }
    });
  }

  std::shared_ptr<const CoordinatesData> data_;
  std::vector<int> constrained_;
};

class CoordinatesModel final : public Model {
 public:
  explicit CoordinatesModel(std::shared_ptr<const CoordinatesData> data) : data_(std::move(data)) {}

  const std::string& method() const override { return data_->method; }
  int vertex_count() const override { return static_cast<int>(data_->rest.rows()); }
  ControlKind control_kind() const override { return data_->kind; }
  int control_count() const override { return static_cast<int>(data_->control_rest.rows()); }
  const Eigen::MatrixX3d* control_rest() const override { return &data_->control_rest; }
  std::map<std::string, double> precompute_figures() const override { return data_->figures; }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const int n = control_count();
    for (std::size_t k = 0; k < constrained.size(); ++k) {
      const int c = constrained[k];
      if (c < 0 || c >= n) {
        return invalid_argument("control point " + std::to_string(c) + " is out of range (" +
                                std::to_string(n) + " control points)");
      }
      if (k > 0 && c <= constrained[k - 1]) {
        return invalid_argument("constrained control points must be sorted and unique (" +
                                std::to_string(c) + " follows " +
                                std::to_string(constrained[k - 1]) + ")");
      }
    }
    return std::unique_ptr<Deformer>(std::make_unique<CoordinatesDeformer>(data_, constrained));
  }

  std::size_t memory_bytes() const override {
    const CoordinatesData& d = *data_;
    return sizeof(*this) + sizeof(d) +
           8 * to_size(d.W.size() + d.rest.size() + d.control_rest.size());
  }

 private:
  std::shared_ptr<const CoordinatesData> data_;
};

}  // namespace

CoordinateErrors coordinate_errors(const Eigen::MatrixXd& W, const Eigen::MatrixX3d& points,
                                   const Eigen::MatrixX3d& control_rest, double diagonal) {
  CoordinateErrors e;
  if (W.rows() == 0) return e;
  const Eigen::MatrixX3d reproduced = W * control_rest;
  e.linear_precision = (reproduced - points).rowwise().norm().maxCoeff() / diagonal;
  e.partition_of_unity = (W.rowwise().sum().array() - 1.0).abs().maxCoeff();
  return e;
}

Result<std::unique_ptr<Model>> make_coordinates_model(std::string method, ControlKind kind,
                                                      const Eigen::MatrixX3d& rest,
                                                      Eigen::MatrixX3d control_rest,
                                                      Coordinates coordinates) {
  Eigen::MatrixXd& W = coordinates.W;
  if (W.rows() != rest.rows() || W.cols() != control_rest.rows()) {
    return invalid_argument("coordinates are " + std::to_string(W.rows()) + " x " +
                            std::to_string(W.cols()) + "; the mesh has " +
                            std::to_string(rest.rows()) + " vertices and the control structure " +
                            std::to_string(control_rest.rows()) + " points");
  }
  for (Eigen::Index i = 0; i < W.rows(); ++i) {
    if (!W.row(i).allFinite()) {
      return numerical_failure("the " + method + " coordinates of vertex " + std::to_string(i) +
                               " are not finite");
    }
  }
  auto data = std::make_shared<CoordinatesData>();
  data->method = std::move(method);
  data->kind = kind;
  data->rest = rest;
  data->control_rest = std::move(control_rest);
  data->figures = std::move(coordinates.figures);
  data->figures["weights_bytes"] = 8.0 * static_cast<double>(W.size());
  // Every coordinate type reports how well it reproduces the rest mesh (exact types: rounding).
  if (!data->figures.count("linear_precision_error")) {
    const double diagonal = bounding_box(rest).diagonal();
    const CoordinateErrors e =
        coordinate_errors(W, rest, data->control_rest, diagonal > 0 ? diagonal : 1.0);
    data->figures["linear_precision_error"] = e.linear_precision;
    data->figures["partition_of_unity_error"] = e.partition_of_unity;
  }
  data->W = std::move(W);
  return std::unique_ptr<Model>(std::make_unique<CoordinatesModel>(std::move(data)));
}

}  // namespace deform
