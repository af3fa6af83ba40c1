#include "deform/arap.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "common/index.h"
#include "common/timing.h"
#include "deform/anderson.h"
#include "deform/arap_elements.h"
#include "deform/arap_kernels.h"
#include "deform/constraint_split.h"
#include "deform/rotation_fit.h"
#include "deform/solve_common.h"
#include "laplacian/adjacency.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/mesh_checks.h"
#include "linalg/huge_pages.h"
#include "linalg/ordering.h"
#include "linalg/worker_pool.h"
#include "mesh/components.h"
#include "mesh/triangle_shape.h"

namespace deform {
namespace {

// Vertices per parallel task; also the granularity of the energy's partial sums, which are
// added in block order so that results do not depend on the thread count.
constexpr int kBlock = 512;

const std::string kMethodName = "arap";

// The fill-reducing order runs on a thread of its own (PendingOrder): the model's tables and
// then the first factorize()'s assembly proceed meanwhile, and that factorize() waits for it
// (on large meshes AMD is the precompute's critical path). Meshes below kOrderThreadVertices are
// ordered in place (AMD takes milliseconds there), so that a model never factorized (an idle
// session) holds no thread.
constexpr int kOrderThreadVertices = 20'000;

// Everything that depends on the mesh only. Shared (immutably) by the Model and its Deformers.
// Vertex ids in the tables are INTERNAL ids: a breadth-first order of the mesh graph (neighbours
// close in memory); order[i] is the file id of internal vertex i, rank its inverse. Faces are
// sorted by their smallest internal vertex.
struct SurfaceData {
  ArapEnergy energy = ArapEnergy::SpokesAndRims;
  int n = 0;
  ArapOptions options;
  std::vector<int> order, rank;
  // Fill-reducing order of the vertex graph, in FILE ids (empty for the Eigen backend).
  PendingOrder elimination;

  // spokes_and_rims: per face f, its vertices as offsets Fx[3f..3f+3) = 3 * vertex, corner
  // vectors v1, v2 of corners 1 and 2 (corner[6f..6f+6)), with v_a = sum over the edges ab of f
  // of w^f_ab (p_a - p_b), so that the face's covariance is C_f = sum_a x_a v_a^T = (x_1 - x_0)
  // v1^T + (x_2 - x_0) v2^T (the v_a sum to 0); and 1/area. Incidence: the faces around vertex i,
  // entries inc_ptr[i] .. inc_ptr[i+1] of inc_face (kFaceStride * face) and inc_corner
  // (kFaceStride * face + 3 * corner): offsets into the kernels' face scratch (arap_kernels.h).
  // (The half cotangents of the Laplacian are recomputed from P at each factorize(), which is
  // rare, rather than kept.)
  LargeVector<int> Fx;
  LargeVector<double> corner;
  LargeVector<double> inv_area;
  LargeVector<int> inc_ptr, inc_face, inc_corner;
  // Faces are sorted by their smallest vertex, so the faces around vertex i all come before the
  // first face whose smallest vertex is > i: block_faces[k] = the first face whose smallest
  // vertex is >= k kBlock (one entry per vertex block, and the face count). A single-threaded
  // iteration then runs face pass and vertex pass block by block, each block's vertices right
  // after the faces they need (still in cache), instead of a whole pass over the faces first.
  std::vector<int> block_faces;
  int vertex(Eigen::Index f, int k) const { return Fx[3 * f + k] / 3; }
  // The face and corner of incidence q.
  int incident_face(Eigen::Index q) const { return inc_face[q] / arap_kernels::kFaceStride; }
  int incident_corner(Eigen::Index q) const { return (inc_corner[q] - inc_face[q]) / 3; }

  // spokes: the one-ring graph with clamped weights. Both: the rest positions (row-major).
  VertexAdjacency adjacency;
  LargeVector<double> w;
  LargeVector<double> P;

  // Both: per vertex, the rest part of its energy (sum of w |e|^2 over its terms), and the total
  // (the normalization).
  LargeVector<double> rest;
  double rest_total = 0;
  int face_count() const { return static_cast<int>(Fx.size() / 3); }
  Components components;  // in FILE ids: of the graph whose Laplacian is factorized

  // The order's size without waiting for it: one int per vertex.
  std::size_t order_bytes() const {
    return options.solver.backend == CholeskyBackend::Eigen ? 0 : n * sizeof(int);
  }
  std::size_t memory_bytes() const {
    auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
    return sizeof(*this) + bytes(order) + bytes(rank) + order_bytes() + bytes(Fx) + bytes(corner) +
           bytes(inv_area) + bytes(inc_ptr) + bytes(inc_face) + bytes(inc_corner) +
           bytes(block_faces) + bytes(adjacency.offsets) + bytes(adjacency.neighbors) + bytes(w) +
           bytes(P) + bytes(rest) + bytes(components.label);
  }
};

Result<std::shared_ptr<SurfaceData>> precompute(const TriangleMesh& file_mesh,
                                                const ArapOptions& options) {
  DEFORM_RETURN_IF_ERROR(check_triangles(file_mesh.V, file_mesh.F));
  // The incidence tables hold offsets into the face scratch as ints.
  if (file_mesh.F.rows() > arap_kernels::kMaxFaces)
    return invalid_argument("ARAP takes at most " + std::to_string(arap_kernels::kMaxFaces) +
                            " faces, the mesh has " + std::to_string(file_mesh.F.rows()));
  auto d = std::make_shared<SurfaceData>();
  d->energy = options.energy;
  d->options = options;
  d->n = file_mesh.vertex_count();
  const std::size_t n = to_size(d->n);

  // The file-order vertex graph: the locality order comes from it, and so does the
  // fill-reducing order, once per mesh (every factorization restricts it), computed on a second
  // thread (PendingOrder) while this one builds the tables.
  auto file_graph = std::make_shared<const VertexAdjacency>(vertex_adjacency(d->n, file_mesh.F));
  if (options.solver.backend != CholeskyBackend::Eigen) {
    d->elimination.start(file_graph, options.solver.ordering,
                         options.solver.threads == 1 || d->n < kOrderThreadVertices);
  }

  // Internal order and the mesh in it (faces sorted by their smallest internal vertex).
  d->order = breadth_first_order(*file_graph);
  d->rank = inverse_permutation(d->order);
  TriangleMesh mesh;
  mesh.V.resize(d->n, 3);
  for (int i = 0; i < d->n; ++i) mesh.V.row(i) = file_mesh.V.row(d->order[i]);
  {
    const Eigen::Index nf = file_mesh.F.rows();
    std::vector<std::pair<int, int>> key(to_size(nf));
    for (Eigen::Index f = 0; f < nf; ++f) {
      int m = d->n;
      for (int k = 0; k < 3; ++k) m = std::min(m, d->rank[file_mesh.F(f, k)]);
      key[f] = {m, static_cast<int>(f)};
    }
    std::sort(key.begin(), key.end());
    mesh.F.resize(nf, 3);
    for (Eigen::Index f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) mesh.F(f, k) = d->rank[file_mesh.F(key[f].second, k)];
  }
  DEFORM_ASSIGN_OR_RETURN(const Eigen::MatrixX3d C, cotangent_half_weights(mesh.V, mesh.F));
  d->P.resize(3 * n);
  for (std::size_t v = 0; v < n; ++v)
    for (int k = 0; k < 3; ++k) d->P[3 * v + k] = mesh.V(static_cast<Eigen::Index>(v), k);
  const Eigen::Index nf = mesh.F.rows();
  d->rest.assign(n, 0.0);

  if (options.energy == ArapEnergy::SpokesAndRims) {
    d->Fx.resize(3 * to_size(nf));
    d->corner.resize(6 * to_size(nf));
    d->inv_area.resize(to_size(nf));
    d->inc_ptr.assign(n + 1, 0);
    for (Eigen::Index f = 0; f < nf; ++f) {
      Eigen::Vector3d p[3];
      for (int k = 0; k < 3; ++k) {
        d->Fx[3 * f + k] = 3 * mesh.F(f, k);
        p[k] = mesh.V.row(mesh.F(f, k));
        ++d->inc_ptr[mesh.F(f, k) + 1];
      }
      // w_ab is the half cotangent of the corner opposite ab.
      const double w01 = C(f, 2), w02 = C(f, 1), w12 = C(f, 0);
      const Eigen::Vector3d v1 = w01 * (p[1] - p[0]) + w12 * (p[1] - p[2]);
      const Eigen::Vector3d v2 = w02 * (p[2] - p[0]) + w12 * (p[2] - p[1]);
      for (int k = 0; k < 3; ++k) {
        d->corner[6 * f + k] = v1[k];
        d->corner[6 * f + 3 + k] = v2[k];
      }
      // A weightless face (no weights, or the uniform fallback) adds nothing to the energy: the
      // identity sum_k w_k |d_k|^2 = ||C_f||^2 / area holds for cotangent weights only.
      const double area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
      d->inv_area[f] = weightless_triangle(p[0], p[1], p[2]) ? 0.0 : 1.0 / area;
      // Rest term of the face, counted once per corner vertex (each vertex sums over its faces).
      const double rest_f = w01 * (p[1] - p[0]).squaredNorm() + w02 * (p[2] - p[0]).squaredNorm() +
                            w12 * (p[2] - p[1]).squaredNorm();
      for (int k = 0; k < 3; ++k) d->rest[mesh.F(f, k)] += rest_f;
    }
    for (std::size_t v = 0; v < n; ++v) d->inc_ptr[v + 1] += d->inc_ptr[v];
    d->inc_face.resize(to_size(d->inc_ptr[n]));
    d->inc_corner.resize(to_size(d->inc_ptr[n]));
    std::vector<int> fill(d->inc_ptr.begin(), d->inc_ptr.end() - 1);
    for (Eigen::Index f = 0; f < nf; ++f) {
      for (int k = 0; k < 3; ++k) {
        const int q = fill[mesh.F(f, k)]++;
        d->inc_face[q] = static_cast<int>(arap_kernels::kFaceStride * f);
        d->inc_corner[q] = d->inc_face[q] + 3 * k;
      }
    }
    const int blocks = (d->n + kBlock - 1) / kBlock;
    d->block_faces.assign(to_size(blocks) + 1, static_cast<int>(nf));
    for (Eigen::Index f = nf - 1; f >= 0; --f) {
      const int m = mesh.F.row(f).minCoeff();
      d->block_faces[m / kBlock] = static_cast<int>(f);
    }
    // A block whose vertices are the smallest of no face begins where the next one does.
    for (int k = blocks - 1; k >= 0; --k) {
      d->block_faces[k] = std::min(d->block_faces[k], d->block_faces[k + 1]);
    }
    d->components = connected_components(d->n, file_mesh.F);
  } else {
    d->adjacency = vertex_adjacency(d->n, mesh.F);
    const std::vector<double> w = edge_weights_from_corners(d->adjacency, mesh.F, C);
    d->w.assign(w.begin(), w.end());
    for (double& x : d->w) x = std::max(x, 0.0);
    // Components of the positive-weight graph, in file ids: edges as (i, j, j) "triangles".
    std::vector<int> edges;
    for (int i = 0; i < d->n; ++i) {
      for (int p = d->adjacency.offsets[i]; p < d->adjacency.offsets[i + 1]; ++p) {
        const int j = d->adjacency.neighbors[p];
        const double wij = d->w[p];
        if (j > i && wij > 0) {
          const int a = d->order[i], b = d->order[j];
          edges.insert(edges.end(), {a, b, b});
        }
        const Eigen::Vector3d e = mesh.V.row(j) - mesh.V.row(i);
        d->rest[i] += wij * e.squaredNorm();
      }
    }
    const Eigen::MatrixX3i E =
        Eigen::Map<const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(
            edges.data(), static_cast<Eigen::Index>(edges.size() / 3), 3);
    d->components = connected_components(d->n, E);
  }
  for (double r : d->rest) d->rest_total += r;
  return d;
}

arap_kernels::FaceTables face_tables(const SurfaceData& d) {
  arap_kernels::FaceTables t;
  t.Fx = d.Fx.data();
  t.corner = d.corner.data();
  t.inv_area = d.inv_area.data();
  t.inc_ptr = d.inc_ptr.data();
  t.inc_face = d.inc_face.data();
  t.inc_corner = d.inc_corner.data();
  t.rest = d.rest.data();
  return t;
}

// ---------------------------------------------------------------------------------------------

class ArapState final : public detail::ArapTimedState {
 public:
  const void* owner = nullptr;
  // 9 per internal vertex: R^T row-major for spokes_and_rims (its kernels fit S_i^T, see
  // arap_kernels.h), R row-major for spokes. One padding entry.
  LargeVector<double> R;
  bool has_rotations = false;
  bool deferred = false;   // the local step of x is pending (SolveOptions::defer_last_local_step)
  double last_energy = 0;  // raw energy of the newest local step
  LargeVector<double> x;   // 3 per internal vertex, row-major working positions; one padding
  Eigen::MatrixX3d B;      // #unconstrained x 3: right-hand side, then solution
  Eigen::MatrixX3d T;      // #constrained x 3: the targets in internal constrained order
  CholeskyWorkspace workspace;
  StatePool pool;
  bool worthwhile = true;       // whether the mesh is large enough for the pool (StatePool)
  std::vector<double> partial;  // per block energy
  // spokes_and_rims: per face, its covariance (local step) or rotated corner vectors (rhs)
  LargeVector<double> face;

  // spokes_and_rims with a pool: the vertex blocks split into pool->threads() contiguous parts,
  // part p = blocks part_begin[p] .. part_begin[p + 1], of which those before part_safe[p] have
  // a vertex on a face that starts in an earlier part (ArapDeformer::parts).
  std::vector<int> part_begin, part_safe;

  // SolveOptions::accelerate: the acceleration (made by the first accelerated solve), the
  // targets its history belongs to (valid only while anderson_valid), and the iterate before
  // the global step and that step's result (3 per internal vertex).
  std::unique_ptr<AndersonAcceleration> anderson;
  Eigen::MatrixX3d anderson_T;
  bool anderson_valid = false;
  // The pending (deferred) local step belongs to an accelerated iteration from x_before: it is
  // run as that iteration's accelerated step (its pair recorded in the history), so deferring
  // changes no accelerated iterate either.
  bool deferred_accelerated = false;
  LargeVector<double> x_before, x_plain;

  WorkerPool* threads(int requested, WorkerPool* lent = nullptr) {
    return pool.get(requested, worthwhile, lent);
  }
};

std::vector<int> block_rows(int n, const std::vector<int>& unconstrained) {
  std::vector<int> rows;
  for (int b = 0; b < n; b += kBlock)
    rows.push_back(static_cast<int>(
        std::lower_bound(unconstrained.begin(), unconstrained.end(), b) - unconstrained.begin()));
  rows.push_back(static_cast<int>(unconstrained.size()));
  return rows;
}

class ArapDeformer final : public Deformer {
 public:
  ArapDeformer(std::shared_ptr<const SurfaceData> data, std::vector<int> constrained,
               std::vector<int> target_row, ConstraintSplit split, Coupling coupling,
               SparseCholesky solver)
      : data_(std::move(data)),
        constrained_(std::move(constrained)),
        target_row_(std::move(target_row)),
        split_(std::move(split)),
        block_rows_(block_rows(data_->n, split_.unconstrained)),
        coupling_(std::move(coupling)),
        solver_(std::move(solver)) {}

  const std::vector<int>& constrained() const override { return constrained_; }
  int vertex_count() const override { return data_->n; }
  bool iterative() const override { return true; }

  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<ArapState>();
    s->owner = this;
    const std::size_t n = to_size(data_->n);
    s->R.assign(9 * n + 1, 0.0);  // + 1: the kernels read rows of three as four
    s->x.assign(3 * n + 1, 0.0);
    // Everything a solve touches is allocated and touched here, so that the first solve faults
    // in no pages (on a VM ~5 ms per MB, linalg/huge_pages.h: ~10 ms at 43k vertices).
    s->B.setZero(static_cast<Eigen::Index>(split_.unconstrained.size()), 3);
    s->T.setZero(static_cast<Eigen::Index>(split_.constrained.size()), 3);
    s->partial.assign((n + kBlock - 1) / kBlock, 0.0);
    // The largest loop: over faces (spokes and rims) or vertices (spokes).
    s->worthwhile = parallel_worthwhile(std::max(data_->n, data_->face_count()), kBlock);
    s->face.resize(to_size(arap_kernels::kFaceStride) * to_size(data_->face_count()));
    s->workspace = solver_.make_workspace();
    return s;
  }

  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() + split_.memory_bytes() +
           coupling_.memory_bytes() + solver_.memory_bytes() +
           (constrained_.capacity() + target_row_.capacity() + block_rows_.capacity()) *
               sizeof(int);
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override;

 private:
  double local_step(ArapState& st, WorkerPool* pool) const;
  AndersonAcceleration* prepare_anderson(ArapState& st, int window) const;
  double accelerated_local_step(ArapState& st, AndersonAcceleration& aa, double previous,
                                WorkerPool* pool) const;
  const std::vector<int>& parts(ArapState& st, int count) const;
  template <class FacePass, class VertexPass>
  void blockwise(ArapState& st, WorkerPool* pool, FacePass&& faces, VertexPass&& vertices) const;
  Status global_step(ArapState& st, WorkerPool* pool) const;
  double finish_deferred(SolveState& state, int threads) const override;

  std::shared_ptr<const SurfaceData> data_;
  std::vector<int> constrained_;  // file ids, sorted: the rows of `targets`
  std::vector<int> target_row_;   // internal constrained slot -> row of `targets`
  ConstraintSplit split_;         // internal ids
  // Per vertex block of kBlock (SurfaceData::block_faces): its first unconstrained row (the
  // rows follow the vertices' order), and the row count.
  std::vector<int> block_rows_;
  Coupling coupling_;
  SparseCholesky solver_;
};

// The split of the vertex blocks into `count` contiguous parts for the pool's block-by-block
// passes (made once per thread count). Vertex i needs the faces around it, whose smallest vertex
// is <= i: within its own part, those come from its block or before; a face starting in an
// earlier part is computed by that part, so the blocks holding a vertex of such a face (up to
// part_safe) wait for the second run, after every part's faces.
const std::vector<int>& ArapDeformer::parts(ArapState& st, int count) const {
  if (to_index(st.part_begin.size()) == count + 1) return st.part_begin;
  const SurfaceData& d = *data_;
  const int blocks = static_cast<int>(d.block_faces.size()) - 1;
  st.part_begin.resize(to_size(count) + 1);
  for (int p = 0; p <= count; ++p)
    st.part_begin[p] = static_cast<int>(static_cast<long long>(blocks) * p / count);
  st.part_safe.assign(st.part_begin.begin(), st.part_begin.end() - 1);
  for (int f = 0; f < d.face_count(); ++f) {
    const int lo = std::min({d.vertex(f, 0), d.vertex(f, 1), d.vertex(f, 2)}) / kBlock;
    const int hi = std::max({d.vertex(f, 0), d.vertex(f, 1), d.vertex(f, 2)}) / kBlock;
    for (int p = 1; p < count; ++p) {
      if (lo < st.part_begin[p] && hi >= st.part_begin[p])
        st.part_safe[p] = std::max(st.part_safe[p], std::min(hi + 1, st.part_begin[p + 1]));
    }
  }
  return st.part_begin;
}

// faces(k) for the faces of vertex block k (SurfaceData::block_faces), then vertices(k) for the
// block's vertices, block by block: a block's vertices need only faces up to its own, which are
// still in cache. On the calling thread without a pool (or with fewer than kMinParallelBlocks
// blocks); on a pool, each thread takes a contiguous part of the blocks, and the blocks whose
// vertices need faces of an earlier part (parts()) wait for a second run. The same calls with
// the same data either way, so the same results.
template <class FacePass, class VertexPass>
void ArapDeformer::blockwise(ArapState& st, WorkerPool* pool, FacePass&& faces,
                             VertexPass&& vertices) const {
  const std::size_t blocks = data_->block_faces.size() - 1;
  // Too few blocks to split (parallel_blocks()'s rule): a worker's wake-up would cost more.
  if (!pool || blocks < static_cast<std::size_t>(kMinParallelBlocks)) {
    for (std::size_t k = 0; k < blocks; ++k) faces(k), vertices(k);
    return;
  }
  const std::vector<int>& part = parts(st, pool->threads());
  pool->run(pool->threads(), [&](int p) {
    for (int k = part[p]; k < part[p + 1]; ++k) {
      faces(static_cast<std::size_t>(k));
      if (k >= st.part_safe[p]) vertices(static_cast<std::size_t>(k));
    }
  });
  pool->run(pool->threads(), [&](int p) {
    for (int k = part[p]; k < st.part_safe[p]; ++k) vertices(static_cast<std::size_t>(k));
  });
}

double ArapDeformer::local_step(ArapState& st, WorkerPool* pool) const {
  const SurfaceData& d = *data_;
  const double* x = st.x.data();
  double* R = st.R.data();
  if (d.energy == ArapEnergy::SpokesAndRims) {
    const arap_kernels::FaceTables t = face_tables(d);
    double* face = st.face.data();
    blockwise(
        st, pool,
        [&](std::size_t k) {
          arap_kernels::face_covariances(t, x, d.block_faces[k], d.block_faces[k + 1], face);
        },
        [&](std::size_t k) {
          const int b = static_cast<int>(k) * kBlock;
          st.partial[k] = arap_kernels::vertex_rotations(t, face, b, std::min(b + kBlock, d.n), R);
        });
  } else {
    const int* off = d.adjacency.offsets.data();
    const int* nbr = d.adjacency.neighbors.data();
    const double* w = d.w.data();
    const double* P = d.P.data();
    parallel_blocks(pool, d.n, kBlock, [&](int b, int begin, int end) {
      double e = 0;
      for (int i = begin; i < end; ++i) {
        double S[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
        double q = 0;
        const double* xi = x + 3 * i;
        const double* pi = P + 3 * i;
        for (int p = off[i]; p < off[i + 1]; ++p) {
          const int j = nbr[p];
          const double* xj = x + 3 * j;
          const double* pj = P + 3 * j;
          const double wd[3] = {w[p] * (xj[0] - xi[0]), w[p] * (xj[1] - xi[1]),
                                w[p] * (xj[2] - xi[2])};
          const double ev[3] = {pj[0] - pi[0], pj[1] - pi[1], pj[2] - pi[2]};
          for (int r = 0; r < 3; ++r)
            for (int s = 0; s < 3; ++s) S[3 * r + s] += wd[r] * ev[s];
          q += wd[0] * (xj[0] - xi[0]) + wd[1] * (xj[1] - xi[1]) + wd[2] * (xj[2] - xi[2]);
        }
        const double t = refit_rotation(S, R + 9 * i);
        e += q + d.rest[i] - 2.0 * t;
      }
      st.partial[b] = e;
    });
  }
  double energy = 0;
  for (double e : st.partial) energy += e;
  return energy;
}

Status ArapDeformer::global_step(ArapState& st, WorkerPool* pool) const {
  const Eigen::MatrixX3d& targets = st.T;
  const SurfaceData& d = *data_;
  const double* R = st.R.data();
  Eigen::MatrixX3d& B = st.B;
  const int nu = static_cast<int>(split_.unconstrained.size());
  const int* uv = split_.unconstrained.data();
  auto t0 = Clock::now();
  if (d.energy == ArapEnergy::SpokesAndRims) {
    const arap_kernels::FaceTables t = face_tables(d);
    double* face = st.face.data();
    double* b0 = B.data();
    double* b1 = b0 + B.rows();
    double* b2 = b1 + B.rows();
    // The rows of a vertex block (the unconstrained ones among its vertices) after its faces.
    blockwise(
        st, pool,
        [&](std::size_t k) {
          arap_kernels::face_rotated_corners(t, R, d.block_faces[k], d.block_faces[k + 1], face);
        },
        [&](std::size_t k) {
          arap_kernels::vertex_rhs(t, face, uv, block_rows_[k], block_rows_[k + 1], b0, b1, b2);
        });
  } else {
    const int* off = d.adjacency.offsets.data();
    const int* nbr = d.adjacency.neighbors.data();
    const double* w = d.w.data();
    const double* P = d.P.data();
    parallel_blocks(pool, nu, kBlock, [&](int, int begin, int end) {
      for (int r = begin; r < end; ++r) {
        const int j = uv[r];
        const double* Rj = R + 9 * j;
        const double* pj = P + 3 * j;
        double b0 = 0, b1 = 0, b2 = 0;
        for (int p = off[j]; p < off[j + 1]; ++p) {
          const int i = nbr[p];
          const double* Ri = R + 9 * i;
          const double* pi = P + 3 * i;
          const double h = 0.5 * w[p];
          const double e[3] = {h * (pj[0] - pi[0]), h * (pj[1] - pi[1]), h * (pj[2] - pi[2])};
          double Rs[9];
          for (int k = 0; k < 9; ++k) Rs[k] = Ri[k] + Rj[k];
          b0 += Rs[0] * e[0] + Rs[1] * e[1] + Rs[2] * e[2];
          b1 += Rs[3] * e[0] + Rs[4] * e[1] + Rs[5] * e[2];
          b2 += Rs[6] * e[0] + Rs[7] * e[1] + Rs[8] * e[2];
        }
        B(r, 0) = b0;
        B(r, 1) = b1;
        B(r, 2) = b2;
      }
    });
  }
  coupling_.subtract_from(targets, B);
  st.timings.rhs_ms += ms_since(t0);
  t0 = Clock::now();
  DEFORM_RETURN_IF_ERROR(solver_.solve(B, B, st.workspace, pool));
  st.timings.solve_ms += ms_since(t0);
  detail::scatter_solution(split_, B, targets, st.x.data());
  return Status::ok();
}

// The state's acceleration for a solve with window `window` (0: none, and the history is
// dropped): its history is kept only from a solve of the same targets.
AndersonAcceleration* ArapDeformer::prepare_anderson(ArapState& st, int window) const {
  if (window <= 0) {
    st.anderson_valid = false;
    st.deferred_accelerated = false;
    return nullptr;
  }
  const Eigen::Index size = 3 * static_cast<Eigen::Index>(data_->n);
  if (!st.anderson || st.anderson->window() != window) {
    st.anderson = std::make_unique<AndersonAcceleration>(size, window);
    st.x_before.resize(size);
    st.x_plain.resize(size);
    st.anderson_valid = false;
  }
  if (!st.anderson_valid || st.anderson_T != st.T) {
    st.anderson->reset();
    st.anderson_T = st.T;
    st.anderson_valid = true;
    st.deferred_accelerated = false;  // its pair belongs to other targets
  }
  return st.anderson.get();
}

// After a global step from st.x_before to st.x (= G(x_before)): moves st.x to the accelerated
// iterate and fits its rotations; when that raises the energy above `previous` (the energy of
// x_before), back to the plain step G(x_before) (Peng et al.'s safeguard). Returns the energy
// of the iterate kept.
double ArapDeformer::accelerated_local_step(ArapState& st, AndersonAcceleration& aa,
                                            double previous, WorkerPool* pool) const {
  const Eigen::Index size = aa.size();
  std::copy(st.x.data(), st.x.data() + size, st.x_plain.data());
  if (!aa.step(st.x_before.data(), st.x_plain.data(), st.x.data())) return local_step(st, pool);
  const double energy = local_step(st, pool);
  if (energy <= previous) return energy;
  std::copy(st.x_plain.data(), st.x_plain.data() + size, st.x.data());
  return local_step(st, pool);
}

Result<SolveReport> ArapDeformer::solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                                        const SolveOptions& options, SolveState& state) const {
  const auto start = Clock::now();
  const SurfaceData& d = *data_;
  auto* st = detail::own_state<ArapState>(state, this);
  if (!st) return detail::foreign_state();
  DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
  const Eigen::Index nc = static_cast<Eigen::Index>(split_.constrained.size());
  for (Eigen::Index j = 0; j < nc; ++j) st->T.row(j) = targets.row(target_row_[j]);
  const int iterations = options.max_iterations > 0 ? options.max_iterations : d.options.iterations;
  const double tolerance = options.tolerance >= 0 ? options.tolerance : d.options.tolerance;
  WorkerPool* pool = st->threads(options.threads, options.pool);
  st->timings = {};

  SolveReport report;
  report.energies.reserve(to_size(std::min(iterations, 4096)));
  detail::IterationTest test{d.rest_total > 0 ? d.rest_total : 1.0, tolerance};
  test.rule = options.stop_rule;
  auto t0 = Clock::now();
  if (!st->has_rotations) {
    if (!X.allFinite()) return invalid_argument("the initial positions X are not finite");
    bool at_rest = true;
    for (Eigen::Index i = 0; i < d.n; ++i) {
      const Eigen::Index v = d.order[i];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Index j = 3 * i + k;
        st->x[j] = X(v, k);
        at_rest &= st->x[j] == d.P[j];
      }
      double* Ri = st->R.data() + 9 * i;
      for (int k = 0; k < 9; ++k) Ri[k] = (k % 4 == 0) ? 1.0 : 0.0;
    }
    // Starting exactly at the rest pose (every new session's first solve): the identity is an
    // optimal rotation of every vertex (each S_i = sum w e e^T is symmetric PSD) and the energy
    // is 0, so the local step is skipped (as CGAL's and libigl's first iteration do).
    test.previous = at_rest ? 0.0 : local_step(*st, pool);
    st->last_energy = test.previous;
    test.have_previous = true;
    st->has_rotations = true;
    st->deferred = false;
  } else if (st->deferred) {
    // The previous solve's last local step, deferred: fit the rotations of its result now
    // (accelerated, when it was an accelerated iteration of these same targets). Its energy
    // belongs to the previous targets: reported when this solve ends deferred too, but not a
    // base for this solve's tolerance test (as in an undeferred run).
    AndersonAcceleration* pending = prepare_anderson(*st, options.accelerate);
    test.previous = pending && st->deferred_accelerated
                        ? accelerated_local_step(*st, *pending, st->last_energy, pool)
                        : local_step(*st, pool);
    st->last_energy = test.previous;
    st->deferred = false;
    st->deferred_accelerated = false;
  } else {
    test.previous = st->last_energy;  // reported if this solve ends deferred after one iteration
  }
  st->timings.local_ms += ms_since(t0);

  AndersonAcceleration* aa = prepare_anderson(*st, options.accelerate);
  // SolveOptions::move_tolerance reads each iteration's moves against x_before.
  const bool by_moves = options.move_tolerance > 0;
  const std::size_t size = 3 * to_size(d.n);
  if (by_moves && st->x_before.size() != size) st->x_before.resize(size);
  report.stop_reason = StopReason::MaxIterations;
  for (int k = 1; k <= iterations; ++k) {
    if (aa || by_moves) std::copy(st->x.data(), st->x.data() + size, st->x_before.data());
    DEFORM_RETURN_IF_ERROR(global_step(*st, pool));
    if (k == iterations && options.defer_last_local_step) {
      st->deferred = true;
      st->deferred_accelerated = aa != nullptr;
      report.iterations = k;
      break;
    }
    t0 = Clock::now();
    const double energy =
        aa ? accelerated_local_step(*st, *aa, test.previous, pool) : local_step(*st, pool);
    st->last_energy = energy;
    st->timings.local_ms += ms_since(t0);
    if (!std::isfinite(energy)) {
      st->has_rotations = false;
      st->anderson_valid = false;
      return detail::non_finite_energy(k);
    }
    const double move =
        by_moves ? detail::largest_move(st->x.data(), st->x_before.data(), d.n) : -1;
    if (detail::stop_after_iteration(k, iterations, energy, options, test, report, move)) break;
  }
  for (Eigen::Index i = 0; i < d.n; ++i) {
    const Eigen::Index v = d.order[i];
    for (int k = 0; k < 3; ++k) X(v, k) = st->x[3 * i + k];
  }
  if (!X.allFinite()) {
    st->has_rotations = false;
    st->anderson_valid = false;
    return numerical_failure("the ARAP solution is not finite");
  }
  detail::finish_iterative_report(test, st->timings, start, report);
  return report;
}

double ArapDeformer::finish_deferred(SolveState& state, int threads) const {
  auto* st = detail::own_state<ArapState>(state, this);
  if (!st || !st->deferred || !st->has_rotations) return -1;
  WorkerPool* pool = st->threads(threads);
  const double energy = st->deferred_accelerated && st->anderson && st->anderson_valid
                            ? accelerated_local_step(*st, *st->anderson, st->last_energy, pool)
                            : local_step(*st, pool);
  st->deferred = false;
  st->deferred_accelerated = false;
  st->last_energy = energy;
  if (!std::isfinite(energy)) {
    st->has_rotations = false;  // the next solve starts again from its X
    return -1;
  }
  const double norm = data_->rest_total > 0 ? data_->rest_total : 1.0;
  return energy / norm;
}

// ---------------------------------------------------------------------------------------------

// The global system on the unconstrained vertices, built straight from the model's tables (no
// full Laplacian): A_uu's lower triangle in compressed columns (unconstrained-slot order) and
// A_uc. A = the (clamped) cotangent Laplacian: A_ii = sum_j w_ij, A_ij = -w_ij.
struct System {
  LargeVector<int> p, i;
  LargeVector<double> x;
  Coupling coupling;
  CscView view() const { return {static_cast<int>(p.size()) - 1, p.data(), i.data(), x.data()}; }
};

// The half cotangents of every face's corners (spokes and rims), from the rest positions in
// internal order: the same values precompute() derived the tables from.
Result<Eigen::MatrixX3d> face_half_cotangents(const SurfaceData& d) {
  const Eigen::Index nf = d.face_count();
  Eigen::MatrixX3d V(d.n, 3);
  for (Eigen::Index v = 0; v < d.n; ++v)
    for (int k = 0; k < 3; ++k) V(v, k) = d.P[3 * v + k];
  Eigen::MatrixX3i F(nf, 3);
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) F(f, k) = d.vertex(f, k);
  return cotangent_half_weights(V, F);
}

System build_system(const SurfaceData& d, const ConstraintSplit& split,
                    const Eigen::MatrixX3d& half_cot) {
  // Vertex v's neighbours and weights, merged: spokes_and_rims sums each edge's half
  // cotangents over its faces; spokes has them per edge already (clamped).
  auto neighbours = [&](int v, std::vector<std::pair<int, double>>& nbr) {
    nbr.clear();
    if (d.energy == ArapEnergy::SpokesAndRims) {
      for (int q = d.inc_ptr[v]; q < d.inc_ptr[v + 1]; ++q) {
        const int f = d.incident_face(q), c = d.incident_corner(q);
        const int a = (c + 1) % 3, b = (c + 2) % 3;
        // Edge (v, corner a) is opposite corner b, and (v, corner b) opposite corner a.
        nbr.emplace_back(d.vertex(f, a), half_cot(f, b));
        nbr.emplace_back(d.vertex(f, b), half_cot(f, a));
      }
      detail::merge_neighbours(nbr);
    } else {
      for (int q = d.adjacency.offsets[v]; q < d.adjacency.offsets[v + 1]; ++q)
        nbr.emplace_back(d.adjacency.neighbors[q], d.w[q]);
    }
  };
  System sys;
  detail::assemble_system(split, neighbours, sys.p, sys.i, sys.x, sys.coupling);
  return sys;
}

class ArapModel final : public Model {
 public:
  explicit ArapModel(std::shared_ptr<const SurfaceData> data) : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return data_->n; }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const SurfaceData& d = *data_;
    DEFORM_RETURN_IF_ERROR(check_constraints(d.components, constrained));
    // Internal ids of the constrained vertices, sorted, and where each one's target comes from.
    detail::InternalConstraints internal = detail::internal_constraints(d.rank, constrained);
    ConstraintSplit split = split_constraints(d.n, internal.ids);
    Eigen::MatrixX3d half_cot;
    if (d.energy == ArapEnergy::SpokesAndRims) {
      DEFORM_ASSIGN_OR_RETURN(half_cot, face_half_cotangents(d));
    }
    System system = build_system(d, split, half_cot);
    half_cot = Eigen::MatrixX3d();
    // The mesh's elimination order restricted to the unconstrained vertices.
    const Result<std::vector<int>>& elimination = d.elimination.get();
    if (!elimination.is_ok()) return elimination.status();
    std::vector<int> order;
    if (!elimination->empty()) {
      order.reserve(split.unconstrained.size());
      for (int v : *elimination) {  // file ids
        const int slot = split.slot[d.rank[v]];
        if (slot >= 0) order.push_back(slot);
      }
    }
    DEFORM_ASSIGN_OR_RETURN(SparseCholesky solver,
                            SparseCholesky::factorize(system.view(), d.options.solver,
                                                      order.empty() ? nullptr : &order));
    return std::unique_ptr<Deformer>(
        new ArapDeformer(data_, constrained, std::move(internal.target_row), std::move(split),
                         std::move(system.coupling), std::move(solver)));
  }

 private:
  std::shared_ptr<const SurfaceData> data_;
};

}  // namespace

Result<std::unique_ptr<Model>> make_arap_model(const TriangleMesh& mesh,
                                               const ArapOptions& options) {
  if (options.energy == ArapEnergy::Elements) return make_arap_elements_model(Mesh{mesh}, options);
  DEFORM_RETURN_IF_ERROR(detail::check_iteration_options(options));
  DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<SurfaceData> data, precompute(mesh, options));
  return std::unique_ptr<Model>(new ArapModel(std::move(data)));
}

ArapTimings arap_timings(const SolveState& state) {
  const auto* st = dynamic_cast<const detail::ArapTimedState*>(&state);
  return st ? st->timings : ArapTimings{};
}

}  // namespace deform
