#include "arap2d/arap2d.h"

#include <Eigen/SparseCore>
#include <array>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "common/index.h"
#include "common/timing.h"
#include "deform/constraint_split.h"
#include "deform/method_options.h"
#include "deform/solve_common.h"
#include "laplacian/mesh_checks.h"
#include "mesh/components.h"
#include "mesh/triangle_shape.h"

namespace deform {
namespace {

const std::string kMethodName = "arap2d";

// Planarity of the mesh (spread of z) and of the targets (distance to the plane), relative to
// the rest bounding-box diagonal.
constexpr double kPlanarMesh = 1e-12;
constexpr double kPlanarTarget = 1e-9;

// One kept triangle's rest data. Corner k is vertex f[k]; its opposite edge runs from corner
// k+1 to corner k+2 (mod 3).
struct Face {
  std::array<int, 3> f;
  std::array<double, 3> x, y;  // corner k in its opposite edge's frame (arap2d.h)
  std::array<double, 6> q;     // corners relative to the centroid: (x, y) per corner
  std::array<double, 6> e;     // edge k, corner k to corner k+1: (x, y)
};

struct Arap2dData {
  Arap2dOptions options;
  int n = 0;
  double z = 0;  // the plane
  double diagonal = 0;
  Eigen::MatrixX2d P;  // rest (x, y), #V x 2
  std::vector<Face> faces;
  Eigen::SparseMatrix<double> G;  // step 1: E1 = v^T G v, v = (x0 y0 x1 y1 ...), full storage
  Eigen::SparseMatrix<double> L;  // step 2: the edge Laplacian, #V x #V, full storage
  double norm = 1;                // sum over kept faces of their squared rest edge lengths
  Components components;          // of the kept faces

  std::size_t memory_bytes() const {
    auto sparse = [](const Eigen::SparseMatrix<double>& A) {
      return to_size(A.nonZeros()) * (sizeof(double) + sizeof(int)) +
             to_size(A.outerSize() + 1) * sizeof(int);
    };
    return sizeof(*this) + to_size(P.size()) * sizeof(double) + faces.capacity() * sizeof(Face) +
           sparse(G) + sparse(L) + components.label.capacity() * sizeof(int);
  }
};

class Arap2dState final : public SolveState {
 public:
  const void* owner = nullptr;
  Eigen::MatrixX3d T1;      // step 1 targets by scalar: (2 k + d, 0) = coordinate d of target k
  Eigen::MatrixX3d B1;      // step 1 right-hand side, then solution (column 0)
  std::vector<double> v1;   // step 1 result, (x, y) per vertex
  std::vector<double> rot;  // step 2a: (cos, sin) per kept face
  Eigen::MatrixX3d b;       // step 2 right-hand side over every vertex (z column unused)
  Eigen::MatrixX3d B2;      // step 2 unconstrained right-hand side, then solution
  CholeskyWorkspace ws1, ws2;
};

// E1 of positions given as (x, y) per vertex at xy[2 v], xy[2 v + 1].
double similarity_energy(const Arap2dData& d, const double* xy) {
  double e = 0;
  for (const Face& t : d.faces) {
    for (int k = 0; k < 3; ++k) {
      const double* a = xy + 2 * t.f[k];
      const double* b = xy + 2 * t.f[(k + 1) % 3];
      const double* c = xy + 2 * t.f[(k + 2) % 3];
      const double ux = c[0] - b[0], uy = c[1] - b[1];
      const double rx = a[0] - b[0] - t.x[k] * ux + t.y[k] * uy;
      const double ry = a[1] - b[1] - t.x[k] * uy - t.y[k] * ux;
      e += rx * rx + ry * ry;
    }
  }
  return e;
}

// Step 2a on positions given as (x, y) per vertex: each kept face's rotation (cos, sin) at
// rot[2 i], rot[2 i + 1] that best maps its rest corners onto xy's (about the centroids), and
// step 2's right-hand side b (columns x, y) from the rotated rest edges.
void fit_rotations(const Arap2dData& d, const double* xy, double* rot, Eigen::MatrixX3d& b) {
  b.setZero();
  for (std::size_t i = 0; i < d.faces.size(); ++i) {
    const Face& t = d.faces[i];
    double cx = 0, cy = 0;
    for (int k = 0; k < 3; ++k) cx += xy[2 * t.f[k]], cy += xy[2 * t.f[k] + 1];
    cx /= 3, cy /= 3;
    double a = 0, s = 0;  // sum q . w and sum q x w over the corners
    for (int k = 0; k < 3; ++k) {
      const double wx = xy[2 * t.f[k]] - cx, wy = xy[2 * t.f[k] + 1] - cy;
      a += t.q[2 * k] * wx + t.q[2 * k + 1] * wy;
      s += t.q[2 * k] * wy - t.q[2 * k + 1] * wx;
    }
    const double h = std::hypot(a, s);
    const double c = h > 0 && std::isfinite(h) ? a / h : 1.0;
    const double sn = h > 0 && std::isfinite(h) ? s / h : 0.0;
    rot[2 * i] = c, rot[2 * i + 1] = sn;
    for (int k = 0; k < 3; ++k) {
      const double ex = t.e[2 * k], ey = t.e[2 * k + 1];
      const double rx = c * ex - sn * ey, ry = sn * ex + c * ey;
      const int from = t.f[k], to = t.f[(k + 1) % 3];
      b(to, 0) += rx, b(to, 1) += ry;
      b(from, 0) -= rx, b(from, 1) -= ry;
    }
  }
}

// E2 of X with the faces' rotations rot.
double fitted_energy(const Arap2dData& d, const double* rot, const Eigen::MatrixX3d& X) {
  double e2 = 0;
  for (std::size_t i = 0; i < d.faces.size(); ++i) {
    const Face& t = d.faces[i];
    const double c = rot[2 * i], sn = rot[2 * i + 1];
    for (int k = 0; k < 3; ++k) {
      const double ex = t.e[2 * k], ey = t.e[2 * k + 1];
      const int from = t.f[k], to = t.f[(k + 1) % 3];
      const double rx = X(to, 0) - X(from, 0) - (c * ex - sn * ey);
      const double ry = X(to, 1) - X(from, 1) - (sn * ex + c * ey);
      e2 += rx * rx + ry * ry;
    }
  }
  return e2;
}

class Arap2dDeformer final : public Deformer {
 public:
  Arap2dDeformer(std::shared_ptr<const Arap2dData> data, ConstraintSplit split,
                 ConstraintSplit scalar_split, Coupling coupling1, Coupling coupling2,
                 SparseCholesky solver1, SparseCholesky solver2)
      : data_(std::move(data)),
        split_(std::move(split)),
        scalar_split_(std::move(scalar_split)),
        coupling1_(std::move(coupling1)),
        coupling2_(std::move(coupling2)),
        solver1_(std::move(solver1)),
        solver2_(std::move(solver2)) {}

  const std::vector<int>& constrained() const override { return split_.constrained; }
  int vertex_count() const override { return data_->n; }
  bool iterative() const override { return false; }
  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<Arap2dState>();
    s->owner = this;
    s->T1.setZero(to_index(scalar_split_.constrained.size()), 3);
    s->B1.setZero(solver1_.rows(), 3);
    s->v1.assign(2 * to_size(data_->n), 0.0);
    s->rot.assign(2 * data_->faces.size(), 0.0);
    s->b.setZero(data_->n, 3);
    s->B2.setZero(solver2_.rows(), 3);
    s->ws1 = solver1_.make_workspace();
    s->ws2 = solver2_.make_workspace();
    return s;
  }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() + split_.memory_bytes() +
           scalar_split_.memory_bytes() + coupling1_.memory_bytes() + coupling2_.memory_bytes() +
           solver1_.memory_bytes() + solver2_.memory_bytes();
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions&, SolveState& state) const override {
    const auto start = Clock::now();
    const Arap2dData& d = *data_;
    auto* st = detail::own_state<Arap2dState>(state, this);
    if (!st) return detail::foreign_state();
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
    const Eigen::Index nc = to_index(split_.constrained.size());
    for (Eigen::Index k = 0; k < nc; ++k) {
      if (std::abs(targets(k, 2) - d.z) > kPlanarTarget * d.diagonal) {
        return invalid_argument(
            "the target of vertex " + std::to_string(split_.constrained[to_size(k)]) + " has z = " +
            std::to_string(targets(k, 2)) + ", off the mesh's plane z = " + std::to_string(d.z) +
            ": arap2d moves vertices within that plane (rotations about z, translations in x "
            "and y)");
      }
    }
    double local_ms = 0, global_ms = 0;

    // Step 1: the similarity-invariant system, x and y of every vertex in one unknown vector
    // (column 0; the solver's other two columns stay zero).
    auto t0 = Clock::now();
    for (Eigen::Index k = 0; k < nc; ++k) {
      st->T1(2 * k, 0) = targets(k, 0);
      st->T1(2 * k + 1, 0) = targets(k, 1);
    }
    st->B1.setZero();
    coupling1_.subtract_from(st->T1, st->B1);
    DEFORM_RETURN_IF_ERROR(solver1_.solve(st->B1, st->B1, st->ws1));
    double* v1 = st->v1.data();
    for (std::size_t r = 0; r < scalar_split_.unconstrained.size(); ++r)
      v1[scalar_split_.unconstrained[r]] = st->B1(to_index(r), 0);
    for (std::size_t r = 0; r < scalar_split_.constrained.size(); ++r)
      v1[scalar_split_.constrained[r]] = st->T1(to_index(r), 0);
    global_ms += ms_since(t0);

    // Step 1's energy; step 2a: each triangle's best rotation onto the step 1 result, and the
    // right-hand side of step 2 from its rotated rest edges; step 2b: the edge Laplacian, x and
    // y as two columns. Each refit repeats 2a on the step 2 result and solves 2b again.
    t0 = Clock::now();
    const double e1 = similarity_energy(d, v1);
    local_ms += ms_since(t0);
    SolveReport report;
    report.energies.reserve(2 + to_size(d.options.refits));
    report.energies.push_back(e1 / d.norm);
    for (int pass = 0; pass <= d.options.refits; ++pass) {
      t0 = Clock::now();
      if (pass > 0) {
        for (Eigen::Index v = 0; v < d.n; ++v) v1[2 * v] = X(v, 0), v1[2 * v + 1] = X(v, 1);
      }
      fit_rotations(d, v1, st->rot.data(), st->b);
      local_ms += ms_since(t0);

      t0 = Clock::now();
      for (std::size_t r = 0; r < split_.unconstrained.size(); ++r)
        st->B2.row(to_index(r)) = st->b.row(split_.unconstrained[r]);
      coupling2_.subtract_from(targets, st->B2);
      DEFORM_RETURN_IF_ERROR(solver2_.solve(st->B2, st->B2, st->ws2));
      for (std::size_t r = 0; r < split_.unconstrained.size(); ++r) {
        const Eigen::Index v = split_.unconstrained[r];
        X(v, 0) = st->B2(to_index(r), 0);
        X(v, 1) = st->B2(to_index(r), 1);
        X(v, 2) = d.z;
      }
      for (Eigen::Index k = 0; k < nc; ++k) X.row(split_.constrained[to_size(k)]) = targets.row(k);
      global_ms += ms_since(t0);
      if (!X.allFinite()) return numerical_failure("the arap2d solution is not finite");

      t0 = Clock::now();
      report.energies.push_back(fitted_energy(d, st->rot.data(), X) / d.norm);
      local_ms += ms_since(t0);
    }
    if (!std::isfinite(e1) || !std::isfinite(report.energies.back()))
      return numerical_failure("the arap2d energies are not finite");

    // direct_report's fields, with every step's energy (one allocation).
    report.iterations = 1 + d.options.refits;
    report.energy = report.energies.back();
    report.converged = true;
    report.stop_reason = StopReason::Direct;
    report.local_ms = local_ms;
    report.global_ms = global_ms;
    report.total_ms = ms_since(start);
    return report;
  }

 private:
  std::shared_ptr<const Arap2dData> data_;
  ConstraintSplit split_;         // by vertex: step 2
  ConstraintSplit scalar_split_;  // by coordinate (2 v + d): step 1
  Coupling coupling1_, coupling2_;
  SparseCholesky solver1_, solver2_;
};

class Arap2dModel final : public Model {
 public:
  explicit Arap2dModel(std::shared_ptr<const Arap2dData> data) : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return data_->n; }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const Arap2dData& d = *data_;
    DEFORM_RETURN_IF_ERROR(check_constraints(d.components, constrained));
    DEFORM_RETURN_IF_ERROR(check_similarity_pinned(constrained));
    ConstraintSplit split = split_constraints(d.n, constrained);
    std::vector<int> scalars;
    scalars.reserve(2 * constrained.size());
    for (int v : constrained) scalars.insert(scalars.end(), {2 * v, 2 * v + 1});
    ConstraintSplit scalar_split = split_constraints(2 * d.n, scalars);

    Eigen::SparseMatrix<double> A1, A2;
    Coupling coupling1, coupling2;
    split_matrix(d.G, scalar_split, A1, coupling1);
    split_matrix(d.L, split, A2, coupling2);
    DEFORM_ASSIGN_OR_RETURN(SparseCholesky solver1,
                            SparseCholesky::factorize(A1, d.options.solver));
    DEFORM_ASSIGN_OR_RETURN(SparseCholesky solver2,
                            SparseCholesky::factorize(A2, d.options.solver));
    return std::unique_ptr<Deformer>(
        new Arap2dDeformer(data_, std::move(split), std::move(scalar_split), std::move(coupling1),
                           std::move(coupling2), std::move(solver1), std::move(solver2)));
  }

 private:
  // Step 1 leaves a similarity of a component free unless 2 of its vertices at distinct rest
  // positions are constrained (a fully constrained component has nothing to solve).
  Status check_similarity_pinned(const std::vector<int>& constrained) const {
    const Arap2dData& d = *data_;
    std::vector<int> first_constrained(to_size(d.components.count), -1);
    std::vector<char> pinned(to_size(d.components.count), 0);
    for (int v : constrained) {
      const int c = d.components.label[to_size(v)];
      int& f = first_constrained[to_size(c)];
      if (f < 0) {
        f = v;
      } else if ((d.P.row(v) - d.P.row(f)).norm() > kPlanarMesh * d.diagonal) {
        pinned[to_size(c)] = 1;
      }
    }
    const std::vector<int> sizes = d.components.sizes();
    std::vector<int> count(to_size(d.components.count), 0);
    for (int v : constrained) ++count[to_size(d.components.label[to_size(v)])];
    for (int c = 0; c < d.components.count; ++c) {
      if (pinned[to_size(c)] || count[to_size(c)] == sizes[to_size(c)]) continue;
      int first = 0;
      while (d.components.label[to_size(first)] != c) ++first;
      const int size = sizes[to_size(c)];
      return invalid_argument(
          "connected component " + std::to_string(c) + " (" + std::to_string(size) +
          (size == 1 ? " vertex" : " vertices") + ", starting at vertex " + std::to_string(first) +
          ") has " + std::to_string(count[to_size(c)]) +
          (count[to_size(c)] == 1 ? " constrained vertex" : " constrained vertices at one point") +
          ": arap2d's similarity step leaves its rotation and scale undetermined; constrain at "
          "least 2 vertices at distinct positions in every component");
    }
    return Status::ok();
  }

  std::shared_ptr<const Arap2dData> data_;
};

Result<std::unique_ptr<Model>> prepare_arap2d(const MethodSpec&, const OptionReader& r,
                                              const Mesh& mesh, const MethodOptions&,
                                              const ModelInputs&) {
  Arap2dOptions o;
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  DEFORM_ASSIGN_OR_RETURN(o.refits, r.get_int("refits", 0, 1000));
  return make_arap2d_model(std::get<TriangleMesh>(mesh), o);
}

}  // namespace

Result<std::unique_ptr<Model>> make_arap2d_model(const TriangleMesh& mesh,
                                                 const Arap2dOptions& options) {
  DEFORM_RETURN_IF_ERROR(check_triangles(mesh.V, mesh.F));
  auto d = std::make_shared<Arap2dData>();
  d->options = options;
  d->n = mesh.vertex_count();
  if (d->n == 0) return invalid_argument("arap2d needs a mesh with vertices");
  d->diagonal = bounding_box(mesh.V).diagonal();
  d->z = mesh.V(0, 2);
  Eigen::Index far = 0;
  (mesh.V.col(2).array() - d->z).abs().maxCoeff(&far);
  if (std::abs(mesh.V(far, 2) - d->z) > kPlanarMesh * d->diagonal) {
    return invalid_argument("arap2d deforms planar meshes (every vertex at the same z): vertex " +
                            std::to_string(far) + " has z = " + std::to_string(mesh.V(far, 2)) +
                            ", vertex 0 z = " + std::to_string(d->z) +
                            "; use a surface method (arap, lse, laplacian) for this mesh, or "
                            "rotate it into a plane z = const");
  }
  d->P = mesh.V.leftCols<2>();

  std::vector<Eigen::Triplet<std::complex<double>>> g;  // step 1 by vertex pair: s + i r
  std::vector<Eigen::Triplet<double>> l;
  Eigen::MatrixX3i kept(mesh.F.rows(), 3);
  Eigen::Index m = 0;
  double norm = 0;
  for (Eigen::Index i = 0; i < mesh.F.rows(); ++i) {
    const Eigen::Vector3i f = mesh.F.row(i);
    if (weightless_triangle(mesh.V.row(f[0]), mesh.V.row(f[1]), mesh.V.row(f[2]))) continue;
    kept.row(m++) = f.transpose();
    Face t;
    std::complex<double> block[3][3] = {};
    const Eigen::Vector2d centroid =
        (d->P.row(f[0]) + d->P.row(f[1]) + d->P.row(f[2])).transpose() / 3;
    for (int k = 0; k < 3; ++k) {
      t.f[to_size(k)] = f[k];
      const Eigen::Vector2d pa = d->P.row(f[k]), pb = d->P.row(f[(k + 1) % 3]),
                            pc = d->P.row(f[(k + 2) % 3]);
      const Eigen::Vector2d u = pc - pb, w = pa - pb;
      const double u2 = u.squaredNorm();
      t.x[to_size(k)] = w.dot(u) / u2;
      t.y[to_size(k)] = (u.x() * w.y() - u.y() * w.x()) / u2;  // w . R90 u
      t.q[to_size(2 * k)] = pa.x() - centroid.x();
      t.q[to_size(2 * k + 1)] = pa.y() - centroid.y();
      const Eigen::Vector2d edge = pb - pa;  // corner k to corner k+1
      t.e[to_size(2 * k)] = edge.x();
      t.e[to_size(2 * k + 1)] = edge.y();
      norm += edge.squaredNorm();

      // Step 1, corner k: r = v_a + C_b v_b + C_c v_c with 2x2 blocks C = alpha I + beta R90;
      // E1 gains C_p^T C_q = (a_p a_q + b_p b_q) I + (a_p b_q - b_p a_q) R90 between corners
      // p and q, which the face's block (below) sums as s + i r.
      const double x = t.x[to_size(k)], y = t.y[to_size(k)];
      const double alpha[3] = {1.0, x - 1.0, -x}, beta[3] = {0.0, y, -y};
      for (int p = 0; p < 3; ++p) {
        for (int q = 0; q < 3; ++q) {
          block[(k + p) % 3][(k + q) % 3] += std::complex<double>(
              alpha[p] * alpha[q] + beta[p] * beta[q], alpha[p] * beta[q] - beta[p] * alpha[q]);
        }
      }
      // Step 2, edge k.
      const int a = f[k], b = f[(k + 1) % 3];
      l.emplace_back(a, a, 1.0);
      l.emplace_back(b, b, 1.0);
      l.emplace_back(a, b, -1.0);
      l.emplace_back(b, a, -1.0);
    }
    for (int p = 0; p < 3; ++p)
      for (int q = 0; q < 3; ++q) g.emplace_back(f[p], f[q], block[p][q]);
    d->faces.push_back(t);
  }
  kept.conservativeResize(m, 3);
  d->norm = norm > 0 ? norm : 1.0;
  // Step 1 in scalars: vertex pair (p, q) with s + i r is the 2x2 block s I + r R90 of G.
  Eigen::SparseMatrix<std::complex<double>> C(d->n, d->n);
  C.setFromTriplets(g.begin(), g.end());
  d->G.resize(2 * d->n, 2 * d->n);
  Eigen::VectorXi per_column(2 * d->n);
  for (Eigen::Index q = 0; q < d->n; ++q)
    per_column[2 * q] = per_column[2 * q + 1] =
        2 * (C.outerIndexPtr()[q + 1] - C.outerIndexPtr()[q]);
  d->G.reserve(per_column);
  for (Eigen::Index q = 0; q < d->n; ++q) {
    for (Eigen::SparseMatrix<std::complex<double>>::InnerIterator it(C, q); it; ++it) {
      const Eigen::Index p = it.row();
      d->G.insert(2 * p, 2 * q) = it.value().real();
      d->G.insert(2 * p + 1, 2 * q) = it.value().imag();
      d->G.insert(2 * p, 2 * q + 1) = -it.value().imag();
      d->G.insert(2 * p + 1, 2 * q + 1) = it.value().real();
    }
  }
  d->G.makeCompressed();
  d->L.resize(d->n, d->n);
  d->L.setFromTriplets(l.begin(), l.end());
  d->components = connected_components(d->n, kept);
  return std::unique_ptr<Model>(new Arap2dModel(std::move(d)));
}

MethodSpec arap2d_spec() {
  MethodSpec m{
      "arap2d",
      "As-rigid-as-possible shape manipulation of planar meshes (Igarashi, Moscovich & Hughes "
      "2005): a similarity-invariant solve, then each triangle's fitted rotation and a second "
      "solve that restores the triangles' sizes; both systems factorized per constraint set, "
      "two back-substitutions per frame; planar meshes only (every z equal; targets in that "
      "plane); at least 2 constrained vertices per component",
      false,
      true,
      false,
      {solver_option(),
       ordering_option(),
       threads_option(),
       {"refits",
        "int",
        "0",
        {},
        "rotation refits after the two steps, 0 to 1000 (0 = the paper's method): each fits "
        "every triangle's rotation to the result again and solves the second system again (one "
        "more back-substitution), the local/global ARAP iteration, lowering the second step's "
        "energy toward its minimum"}}};
  m.prepare = prepare_arap2d;
  m.free_components = true;
  m.mesh_requirements = {"planar"};
  return m;
}

}  // namespace deform
