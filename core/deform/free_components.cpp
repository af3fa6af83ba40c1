#include "deform/free_components.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "common/index.h"
#include "deform/rotation_fit.h"

namespace deform {
namespace {

// One free component: its vertices and, for Follow, its anchors.
struct FreePiece {
  std::vector<int> vertices;
  std::vector<int> anchors;
};

// The components holding no vertex of `constrained`, each with its vertices (ascending).
std::vector<FreePiece> free_pieces(const Components& c, const std::vector<int>& constrained) {
  std::vector<char> has(to_size(c.count), 0);
  for (int v : constrained) has[to_size(c.label[to_size(v)])] = 1;
  std::vector<int> index(to_size(c.count), -1);
  std::vector<FreePiece> out;
  for (int v = 0; v < static_cast<int>(c.label.size()); ++v) {
    const int l = c.label[to_size(v)];
    if (has[to_size(l)]) continue;
    if (index[to_size(l)] < 0) {
      index[to_size(l)] = static_cast<int>(out.size());
      out.emplace_back();
    }
    out[to_size(index[to_size(l)])].vertices.push_back(v);
  }
  return out;
}

Status refuse(const std::vector<FreePiece>& pieces) {
  std::string m = std::to_string(pieces.size()) +
                  (pieces.size() == 1 ? " connected component has" : " connected components have") +
                  " no constrained vertex:";
  for (std::size_t i = 0; i < pieces.size() && i < 10; ++i) {
    const std::size_t n = pieces[i].vertices.size();
    m += (i ? "; " : " ") + std::to_string(n) + (n == 1 ? " vertex" : " vertices") +
         " starting at vertex " + std::to_string(pieces[i].vertices[0]);
  }
  if (pieces.size() > 10) m += "; ...";
  return failed_precondition(m +
                             " (constrain a vertex of each, or set free_components=follow or "
                             "rest)");
}

// The kFreeComponentAnchors vertices outside every free piece (`is_free`) closest at rest to
// `piece` (distance: to its nearest vertex).
std::vector<int> nearest_anchors(const Eigen::MatrixX3d& rest, const std::vector<int>& piece,
                                 const std::vector<char>& is_free) {
  std::vector<std::pair<double, int>> d;
  for (int v = 0; v < static_cast<int>(rest.rows()); ++v) {
    if (is_free[to_size(v)]) continue;
    double best = INFINITY;
    for (int p : piece) best = std::min(best, (rest.row(v) - rest.row(p)).squaredNorm());
    d.push_back({best, v});
  }
  const std::size_t k = std::min<std::size_t>(kFreeComponentAnchors, d.size());
  std::partial_sort(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
  std::vector<int> out;
  for (std::size_t i = 0; i < k; ++i) out.push_back(d[i].second);
  return out;
}

// Moves `piece` rigidly by the best-fit motion of its anchors from `rest` to X.
void follow_anchors(const FreePiece& piece, const Eigen::MatrixX3d& rest, Eigen::MatrixX3d& X) {
  if (piece.anchors.empty()) return;
  Eigen::RowVector3d pc = Eigen::RowVector3d::Zero(), xc = Eigen::RowVector3d::Zero();
  for (int a : piece.anchors) {
    pc += rest.row(a);
    xc += X.row(a);
  }
  pc /= static_cast<double>(piece.anchors.size());
  xc /= static_cast<double>(piece.anchors.size());
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> S = Eigen::Matrix3d::Zero();
  for (int a : piece.anchors) S += (X.row(a) - xc).transpose() * (rest.row(a) - pc);
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R;
  fit_rotation(S.data(), R.data());
  for (int v : piece.vertices) X.row(v) = xc + (rest.row(v) - pc) * R.transpose();
}

class FreeState final : public SolveState {
 public:
  explicit FreeState(std::unique_ptr<SolveState> inner) : inner(std::move(inner)) {}
  std::unique_ptr<SolveState> inner;
  Eigen::MatrixX3d targets;  // the inner deformer's, free vertices at rest
};

class FreeDeformer final : public Deformer {
 public:
  FreeDeformer(std::unique_ptr<Deformer> inner, std::vector<int> constrained,
               std::vector<int> source, std::vector<FreePiece> pieces,
               std::shared_ptr<const Eigen::MatrixX3d> rest, bool follow)
      : inner_(std::move(inner)),
        constrained_(std::move(constrained)),
        source_(std::move(source)),
        pieces_(std::move(pieces)),
        rest_(std::move(rest)),
        follow_(follow) {}

  const std::vector<int>& constrained() const override { return constrained_; }
  int vertex_count() const override { return inner_->vertex_count(); }
  bool iterative() const override { return inner_->iterative(); }
  std::unique_ptr<SolveState> make_state() const override {
    return std::make_unique<FreeState>(inner_->make_state());
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
    auto& s = static_cast<FreeState&>(state);
    const std::vector<int>& all = inner_->constrained();
    s.targets.resize(static_cast<Eigen::Index>(all.size()), 3);
    for (std::size_t i = 0; i < all.size(); ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      s.targets.row(row) = source_[i] >= 0 ? targets.row(source_[i]) : rest_->row(all[i]);
    }
    DEFORM_ASSIGN_OR_RETURN(SolveReport report, inner_->solve(s.targets, X, options, *s.inner));
    if (follow_)
      for (const FreePiece& p : pieces_) follow_anchors(p, *rest_, X);
    return report;
  }

  double finish_deferred(SolveState& state, int threads) const override {
    return inner_->finish_deferred(*static_cast<FreeState&>(state).inner, threads);
  }
  std::size_t memory_bytes() const override {
    std::size_t b = inner_->memory_bytes() + sizeof(*this) + 4 * source_.size();
    for (const FreePiece& p : pieces_) b += 4 * (p.vertices.size() + p.anchors.size());
    return b;
  }

 private:
  std::unique_ptr<Deformer> inner_;
  std::vector<int> constrained_;  // the caller's
  std::vector<int> source_;       // per inner constrained vertex: its row in targets, or -1
  std::vector<FreePiece> pieces_;
  std::shared_ptr<const Eigen::MatrixX3d> rest_;  // the model's
  bool follow_;
};

class FreeModel final : public Model {
 public:
  FreeModel(std::unique_ptr<Model> inner, Components components, Eigen::MatrixX3d rest,
            FreeComponents mode)
      : inner_(std::move(inner)),
        components_(std::move(components)),
        rest_(std::make_shared<const Eigen::MatrixX3d>(std::move(rest))),
        mode_(mode) {}

  const std::string& method() const override { return inner_->method(); }
  int vertex_count() const override { return inner_->vertex_count(); }
  std::map<std::string, double> precompute_figures() const override {
    return inner_->precompute_figures();
  }
  std::size_t memory_bytes() const override {
    return inner_->memory_bytes() + sizeof(*this) + 4 * components_.label.size() +
           8 * 3 * to_size(rest_->rows());
  }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    // Malformed ids (empty, unsorted, repeated, out of range) are the inner model's errors.
    const int n = static_cast<int>(components_.label.size());
    bool well_formed = !constrained.empty();
    for (std::size_t i = 0; i < constrained.size() && well_formed; ++i)
      well_formed = constrained[i] >= 0 && constrained[i] < n &&
                    (i == 0 || constrained[i] > constrained[i - 1]);
    if (!well_formed) return inner_->factorize(constrained);
    std::vector<FreePiece> pieces = free_pieces(components_, constrained);
    if (pieces.empty()) return inner_->factorize(constrained);
    if (mode_ == FreeComponents::Refuse) return refuse(pieces);
    std::vector<char> is_free(components_.label.size(), 0);
    for (const FreePiece& p : pieces)
      for (int v : p.vertices) is_free[to_size(v)] = 1;
    // The inner constraint set: the caller's and every free vertex, merged in order.
    std::vector<int> all, source;
    std::size_t next = 0;
    for (int v = 0; v < static_cast<int>(is_free.size()); ++v) {
      const bool given = next < constrained.size() && constrained[next] == v;
      if (!given && !is_free[to_size(v)]) continue;
      all.push_back(v);
      source.push_back(given ? static_cast<int>(next++) : -1);
    }
    DEFORM_ASSIGN_OR_RETURN(std::unique_ptr<Deformer> inner, inner_->factorize(all));
    const bool follow = mode_ == FreeComponents::Follow;
    if (follow)
      for (FreePiece& p : pieces) p.anchors = nearest_anchors(*rest_, p.vertices, is_free);
    return std::unique_ptr<Deformer>(std::make_unique<FreeDeformer>(
        std::move(inner), constrained, std::move(source), std::move(pieces), rest_, follow));
  }

 private:
  std::unique_ptr<Model> inner_;
  Components components_;
  std::shared_ptr<const Eigen::MatrixX3d> rest_;
  FreeComponents mode_;
};

}  // namespace

std::unique_ptr<Model> with_free_components(std::unique_ptr<Model> inner, Components components,
                                            Eigen::MatrixX3d rest, FreeComponents mode) {
  return std::make_unique<FreeModel>(std::move(inner), std::move(components), std::move(rest),
                                     mode);
}

}  // namespace deform
